"""The paper's power against the actuator's.

For a foil pitched about its fixed leading edge, the actuator's torque tau
and the fluid's moment M about the LE change the chain's angular momentum
about the LE, dH/dt = tau + M (joint forces and springs are internal), so at
every instant

    P_actuator - P_paper = theta_0' dH/dt,     P_paper = -M theta_0'.

The paper's power leaves out the power the actuator spends through the
passive elements' inertia. H is computed here from the recorded element
angles alone (independently of the solver's actuator load):

    H = sum_e [ J_e theta_e' + m_e P_e x v_e + s_e (P_e x w_e theta_e' + u_e x v_e) ],

P_e the element's leading joint, v_e its velocity, u_e, w_e its axis and
normal, m_e, s_e, J_e its mass, static moment and inertia about P_e.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexfin.case import case_from_dict
from flexfin.foil.geometry import build_foil
from flexfin.simulation.loop import simulate
from flexfin.structure.chain import make_chain

# The heavy structure's run (a module-scoped fixture) is made once: the module
# runs in one xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("power-definition")

SPC = 150


def one_hinge(density_ratio: float):
    return case_from_dict({
        "foil": {"panels": 100, "density": 1000.0 * density_ratio},
        "hinge": [{"position": 0.0, "pi_k": 1.0}],
        "solver": {"steps_per_cycle": SPC, "max_cycles": 4, "min_cycles": 4, "coupling": "iqn"}})


def angular_momentum_about_le(theta, dt, chain):
    """H(t) of the chain about its fixed LE, from the element angles
    (rates by second-order central differences)."""
    rate = np.gradient(theta, dt, axis=0, edge_order=2)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)        # (T, E, 2)
    w = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    seg = chain.lengths[None, :, None] * u
    p = np.concatenate([np.zeros_like(seg[:, :1]), np.cumsum(seg, axis=1)[:, :-1]], axis=1)
    dseg = chain.lengths[None, :, None] * rate[..., None] * w
    v = np.concatenate([np.zeros_like(dseg[:, :1]), np.cumsum(dseg, axis=1)[:, :-1]], axis=1)
    cross = lambda a, b: a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]  # noqa: E731
    h = (chain.inertia * rate + chain.mass * cross(p, v)
         + chain.static * (cross(p, w) * rate + cross(u, v)))
    return h.sum(axis=1)


@pytest.fixture(scope="module")
def heavy():
    case = one_hinge(1.0)
    return case, simulate(case, progress=False)


def test_the_actuator_spends_the_power_of_the_passive_inertia(heavy):
    case, result = heavy
    ds = result.dataset
    dt = case.dt
    geometry = build_foil(case.foil.chord, case.foil.section, case.foil.thickness,
                          case.foil.panels, tuple(h.position for h in case.hinges))
    chain = make_chain(case, geometry)
    theta = ds["theta"].values
    h = angular_momentum_about_le(theta, dt, chain)
    inertial = np.gradient(theta[:, 0], dt, edge_order=2) * np.gradient(h, dt, edge_order=2)
    last = slice(-SPC, None)
    difference = np.mean(ds["power_actuator"].values[last] - ds["power"].values[last])
    # A sizeable effect here: the actuator's mean power is well above the paper's.
    assert difference > 0.2 * np.mean(ds["power"].values[last])
    # ... and it is the inertial term (finite differences: O(dt^2) ~ 0.2 %).
    assert np.mean(inertial[last]) == pytest.approx(difference, rel=0.02)


def test_the_two_powers_agree_as_the_structure_loses_its_mass(heavy):
    _, result = heavy
    light = simulate(one_hinge(0.01), progress=False).metrics
    heavy_gap = result.metrics["Cp_actuator"] / result.metrics["Cp"] - 1.0
    light_gap = light["Cp_actuator"] / light["Cp"] - 1.0
    assert heavy_gap > 0.2          # measured 0.23 (rho_s = rho)
    assert abs(light_gap) < 0.01    # measured 0.002 (rho_s = rho / 100)
