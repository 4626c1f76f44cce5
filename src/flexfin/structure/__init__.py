"""The structure: the chain of rigid elements on torsional springs, its
equations of motion and integrators, and EI(x) plates as chains.

Modules: ``chain`` (the chain's mass properties, Eq. 4 and the actuator's
load, building a chain from a case), ``chain_solve`` (compiled sub-step
integrators), ``beam`` (EI(x) profiles and their hinges), ``bending``
(deflection, curvature and bending energy of a chain).
"""
