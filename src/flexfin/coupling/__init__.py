"""Fluid-structure coupling: the fixed-point schemes of one time step
(Aitken, IQN-ILS) and the fluid's added mass on the passive elements.

Modules: ``schemes`` (the coupler), ``added_mass`` (M_a from the flow solve).
"""
