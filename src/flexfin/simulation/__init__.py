"""The one time loop: kinematics, coupled flow and structure, record, shed
and roll up the wake, until periodic; the record and the progress bar.

Modules: ``loop`` (Simulation, simulate), ``outcome`` (a run's Result), ``school``
(several bodies), ``body_model`` (one body of a
run: its fixed parts and placement), ``record`` (time histories of a run),
``progress`` (the step bar).
"""
