r"""First-order harmonic flow about the base flow, for many frequencies at once.

With every quantity q = q_0 + Re(q_hat e^{i omega t}) and g_hat the complex
amplitudes of the generalized coordinates (:mod:`flexfin.linear.model`),
the time-domain equations linearize as follows (hats dropped; d_j = d/dg_j
at g = 0, sums over j implied).

Boundary condition (sigma = n . (v - U), first-order panel velocity
v = i omega d_j mid g_j and first-order rotation of the normals):

    sigma_1 = [-U . d_j n + i omega n_0 . d_j mid] g_j.

Dirichlet condition at the (moving) collocation points, the Kutta condition
closing it through the planar wake W(kappa) (:mod:`flexfin.linear.wake`):

    (D_0 + W(kappa) e^T) mu_1 = -S_0 sigma_1 - d_j[D mu_0 + S sigma_0] g_j.

D_0 is real and frequency-independent: it is factorized once, the wake
enters by a rank-one (Sherman-Morrison) update, and the right-hand side is
R_0 + i omega R_1 with R_0, R_1 fixed, so one frequency costs one
back-substitution (W) and a few vector operations.  The Kutta strength is
Delta_mu = e . mu_1 = e . y / (1 + e . z), y = D_0^{-1} rhs, z = D_0^{-1} W.

Surface velocity grad phi = (d mu/ds) t + sigma n, linearized with the
tangents, normals and the panel lengths of the surface derivative moving:

    grad phi_1 = (D_s mu_1) t_0 + d_j(D_s) mu_0 t_0 g_j + (d mu_0/ds) d_j t g_j
                 + sigma_1 n_0 + sigma_0 d_j n g_j.

Bernoulli (the time-domain form, d mu/dt following the panel):

    p_1 = -rho [u_0 . grad phi_1 + i omega mu_1 - v_1 . grad phi_0],
    u_0 = U + grad phi_0 (the Bernoulli cross term U + grad phi_0 with grad phi_1).

Panel forces f = -p l n:  f_1 = -p_1 l_0 n_0 - p_0 d_j(l n) g_j, and the loads
(generalized forces Q, element forces and moments, total force, moment about
the LE) L_1 = G f_1 + d_j[G(g)] f_0 g_j, the second term the steady panel
forces acting on the moving arms (:func:`flexfin.foil.body.generalized_forces`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from flexfin.linear.model import LinearModel

__all__ = ["FluidTransfer", "fluid_transfer"]


@dataclass(frozen=True)
class FluidTransfer:
    """First-order flow per unit generalized coordinate, for each omega.

    Leading axis: frequency; last axis: generalized coordinate g_j."""

    omega: np.ndarray  # (n_w,) [rad/s], real or complex
    mu: np.ndarray  # (n_w, N, n_g) [m^2/s per unit g]
    wake_strength: np.ndarray  # (n_w, n_g) Delta_mu [m^2/s per unit g]
    pressure: np.ndarray  # (n_w, N, n_g) [Pa per unit g]
    panel_force: np.ndarray  # (n_w, N, 2, n_g) [N/m per unit g]
    loads: np.ndarray  # (n_w, n_loads, n_g), rows as model.LoadLayout
    power_matrix: np.ndarray  # (n_w, n_g, n_g): mean power into the fluid = Re(g^H P g)/2

    def q_transfer(self, model: LinearModel) -> np.ndarray:
        """Generalized fluid forces on the passive elements (n_w, n_p, n_g)."""
        return self.loads[:, model.load_layout.q, :]


def fluid_transfer(model: LinearModel, omega) -> FluidTransfer:
    """First-order flow and loads per unit generalized coordinate at each
    angular frequency ``omega`` [rad/s] (array; complex values continue the
    transfer to decaying or growing motions e^{i omega t}).

    Cost: one back-substitution with the LU factors of D_0 per frequency
    plus O(N n_g) work; everything else is fixed (:func:`flexfin.linear.model.fixed_parts`,
    cached on the model)."""
    omega = np.atleast_1d(np.asarray(omega))
    fixed = model.fixed_parts
    body, rho = model.body, model.density
    iw = 1j * omega.astype(complex)
    w = model.wake.potential(omega)  # (n_w, N)
    both = sla.lu_solve(model.doublet_lu, np.hstack([w.real.T, w.imag.T]), check_finite=False)
    z = (both[:, :omega.size] + 1j * both[:, omega.size:]).T
    e = model.kutta
    y = fixed.y0[None] + iw[:, None, None] * fixed.y1[None]  # (n_w, N, n_g)
    ey = np.einsum("n,wng->wg", e, y)
    ez = z @ e
    wake_strength = ey / (1.0 + ez)[:, None]
    mu = y - z[:, :, None] * wake_strength[:, None, :]
    n_w, n, n_g = mu.shape
    dmu = (model.surface_operator @ mu.transpose(1, 0, 2).reshape(n, -1)).reshape(n, n_w, n_g)
    dmu = dmu.transpose(1, 0, 2)
    pressure = (-rho * (fixed.tangential[None, :, None] * dmu + iw[:, None, None] * mu)
                + fixed.p_fixed[None] + iw[:, None, None] * fixed.p_rate[None])
    panel_force = (-(pressure * body.length[None, :, None])[:, :, None, :]
                   * body.normal[None, :, :, None] + fixed.force_geometric[None])
    loads = np.einsum("lnc,wncg->wlg", model.load_matrix, panel_force) + model.sens.loads[None]
    # Mean power into the fluid: sum over panels of (p l n)_1 . conj(v_1) / 2,
    # (p l n)_1 = -f_1, v_1 = i omega d mid g.
    velocity = iw[:, None, None, None] * model.sens.mid[None]  # (n_w, N, 2, n_g)
    power = -np.einsum("wnca,wncb->wab", np.conj(velocity), panel_force)
    return FluidTransfer(omega=omega, mu=mu, wake_strength=wake_strength, pressure=pressure,
                         panel_force=panel_force, loads=loads, power_matrix=power)
