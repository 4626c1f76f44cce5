"""The fluid's added mass on the passive hinge angles, from the panel method.

In the pressure p = rho (U^2/2 - |v|^2/2 - d phi/dt) the surface potential's
time derivative is a backward difference, d mu/dt = w mu_n + (older terms),
w = 1/dt (first step) or 3/(2 dt) (BDF2).  The potential mu is linear in the
body's surface speed, which is linear in the rates Theta' of the elements,
so the generalized loads Q respond to the newest rates as

    dQ/dTheta' = -w M_a + O(1),

with M_a [kg m per unit span] the added mass of the discrete flow (Kutta
panel included): column j is minus the generalized force of the pressure
rho dmu_j on the surface, dmu_j the potential of a unit rate of element j
with the body frozen.  The O(1) rest (the velocity terms of Bernoulli's
equation) is dt times smaller and left out.  docs/coupling.md,
"Added mass in the structure".
"""

from __future__ import annotations

import numpy as np

from flexfin import kernels
from flexfin.foil.body import BodyState


def added_mass(fluid, layout, body: BodyState, wake) -> np.ndarray:
    """M_a (n_passive, n_passive) [kg m] of the body ``body`` in the flow
    solver ``fluid`` (a :class:`flexfin.fluid.panel_method.PanelMethod`), its Kutta panel
    from ``wake``: one factorization of the Dirichlet system with the
    explicit Kutta condition and one right-hand side per passive element.

    The generalized force of panel forces F_p is sum_p F_p . V_p^(i), V^(i)
    the panel velocities of a unit rate of element i (virtual work,
    :func:`flexfin.foil.body.generalized_forces`), so with F_p = rho dmu_j L_p n_p

        M_a[i, j] = -rho sum_p sigma_i[p] L_p dmu_j[p],

    sigma_i = n . V^(i): the discrete rho * integral of phi_j dphi_i/dn."""
    doublet, source, _ = fluid.body_influence(body)
    kq1, kq2 = wake.kutta_panel()
    kutta_col = kernels.doublet_potential_matrix(body.colloc, kq1, kq2)[:, 0]
    e = np.zeros(body.length.size)
    e[-1], e[0] = 1.0, -1.0  # mu_Kutta = mu_{N-1} - mu_0
    system = doublet + np.outer(kutta_col, e)
    sigma = unit_rate_normal_speeds(layout, body)
    import scipy.linalg as sla  # here: a rigid run never needs scipy (fluid._lapack)

    dmu = sla.solve(system, -(source @ sigma), check_finite=False)
    return symmetric_positive(-fluid.density * sigma.T @ (body.length[:, None] * dmu))


def unit_rate_normal_speeds(layout, body: BodyState) -> np.ndarray:
    """(N, n_passive): the normal speed n . V of every panel for a unit rate
    of each passive element, the others still (as :func:`body_state` moves
    the nodes: a node hanging from chain point P_r moves with
    L_j w_j for an element j ahead of P_r, with z x a for j = r (a the
    chord arm) and with its thickness weight times z x b (b the thickness
    arm); the TE is one point)."""
    ref = layout.ref_point
    n_el = body.angles.size
    u = np.column_stack([np.cos(body.angles), np.sin(body.angles)])
    w = np.column_stack([-u[:, 1], u[:, 0]])
    a = layout.rel[:, 0][:, None] * u[ref]
    b = body.nodes - body.chain_points[ref] - a
    element = np.arange(n_el)
    ahead = (element[None, :] < ref[:, None]).astype(float)
    own = (element[None, :] == ref[:, None]).astype(float)
    vel = (ahead[:, :, None] * (layout.element_lengths[:, None] * w)[None, :, :]
           + own[:, :, None] * np.column_stack([-a[:, 1], a[:, 0]])[:, None, :]
           + layout.angle_weights[:, :, None] * np.column_stack([-b[:, 1], b[:, 0]])[:, None, :])
    vel[-1] = vel[0]
    panel = 0.5 * (vel[1:] + vel[:-1])
    return np.einsum("pk,pjk->pj", body.normal, panel)[:, 1:]


def symmetric_positive(m: np.ndarray) -> np.ndarray:
    """The symmetric part of ``m`` with its negative eigenvalues set to zero
    (an added mass is symmetric positive semi-definite; the discrete one,
    with its Kutta panel, is so only nearly)."""
    w, v = np.linalg.eigh(0.5 * (m + m.T))
    return (v * np.maximum(w, 0.0)) @ v.T
