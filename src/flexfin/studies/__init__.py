"""Studies: what `flexfin figures` and `flexfin validate` run (the paper's
figures, the evidence beyond it, graded plates, plate theory) and animation.

Modules: ``runner`` (study configurations and the runner), ``paper``
(Figs. 2-7), ``evidence``, ``graded``, ``plate``, ``validation`` and
``animate`` (a run as a GIF or MP4).
"""
