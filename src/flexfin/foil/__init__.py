"""The foil: its section and panels, its prescribed motion, and the state of
its panels at an instant (positions, velocities, the generalized forces).

Modules: ``geometry`` (sections, panel layout, the elements' mass
properties), ``kinematics`` (the driven leading edge's pitch and heave),
``body`` (the panels placed on a pose of the chain; loads on the elements).
"""
