"""One flow solve and the wake: the source-doublet panel method, its Kutta
conditions, the free wake, its near field and roll-up.

Modules: ``panel_method`` (influence, the solve, the roll-up's field
velocity), ``surface_flow`` (the solved surface's velocity, pressure and
loads, d mu/dt from the potential history), ``rigid_solve`` and
``dense_solve`` (the rigid and bent foil's linear algebra), ``row_share``
(influence rows shared between threads), ``kutta`` (the Kutta panel's
direction), ``wake`` (the shed panels and vortices), ``near_wake`` (wake
panels next to the body), ``rollup`` (the wake's self-induced velocity,
summed in a worker thread), ``discretization`` (the panel count that meets
an accuracy target).
"""
