"""One fluid solve: boundary condition, linear system, surface velocity,
pressure and loads (Katz & Plotkin 2001, ch. 11 and 13; the paper's Sec. 3).

Formulation
-----------
Frame: the foil's mean position is fixed, the stream U flows in +x.  The
perturbation potential phi is carried by constant-strength sources sigma_j
and doublets mu_j on the body panels and doublets on the wake panels.  With
the inner perturbation potential set to zero (Dirichlet condition), the
doublet strength is the outer surface potential, mu_j = phi_j, and the
source strength is the normal velocity the body imposes,

    sigma_j = n_j . (v_j - U),                                      (BC)

with v_j the panel's own velocity.  At every collocation point c_i (panel
mid-point moved inward by a fraction of the local thickness)

    sum_j D_ij mu_j + K_i mu_K + sum_j S_ij sigma_j + phi_wake(c_i) = 0,

where K_i is the influence of the Kutta panel and the explicit Kutta
condition mu_K = mu_{N-1} - mu_0 (upper minus lower trailing-edge panel)
closes the system (or, as an option, the pressure condition of kutta.py:
equal pressures on the two trailing-edge panels).  For one rigid element D and S do not change with the
pose, so D is factorized once and the Kutta panel (which moves) enters as a
rank-one update (Sherman-Morrison).

The surface flow and pressure of a solution (d mu/ds, d mu/dt, unsteady
Bernoulli) are in :mod:`flexfin.fluid.surface_flow`.
"""

from __future__ import annotations

import numpy as np

from flexfin import kernels
from flexfin.fluid import kutta, rollup
from flexfin.fluid.dense_solve import (
    _lu_factor,
    _lu_solve,
    _single_factors,
    preconditioned_gmres,
    single_precision,
)
from flexfin.fluid.near_wake import (
    _EXACT_WAKE_REACH,
    FrozenWake,
    _extent,
    _near_panels,
    cut_correction,
)
from flexfin.fluid.rigid_solve import RigidSolve
from flexfin.fluid.row_share import RowShare
from flexfin.fluid.surface_flow import FluidSolution, PotentialHistory, surface_loads
from flexfin.foil.body import BodyState
from flexfin.kernels import compile_ahead


def rigid_groups(geometry):
    """Panels grouped by the rigid element that carries them, and the panels
    that touch a node off the chord line whose offset follows two elements
    (at and near a hinge: they deform as the foil bends)."""
    blended = np.count_nonzero(geometry.thickness_weights, axis=1) > 1
    bent_nodes = blended & (geometry.nodes[:, 1] != 0.0)
    touches = bent_nodes[:-1] | bent_nodes[1:]
    deforming = np.flatnonzero(touches)
    groups = []
    for e in range(geometry.n_elements):
        members = np.flatnonzero((geometry.panel_element == e) & ~touches)
        if members.size:
            groups.append(members)
    return groups, deforming


# The bent foil's solve (PanelMethod._solve_bending): GMRES preconditioned by
# the LU factors of an earlier, nearby matrix, in single precision
# (a preconditioner's own error, ~1e-7 relative, is far below its aging,
# ~1e-2 per iteration, and the iteration counts are those of the double
# factors: 2820 against 2799 in 400 steps at 700 panels, double factors
# rounded; factorized in single precision, sgetrf, 10822 against 10782 in
# 1600 steps, one hinge, one thread; the products and
# residuals stay in double; the triangular solves take 0.05 instead of
# 0.14 ms at 700 panels).  Converged when the residual is below _GMRES_TOL
# of the right-hand side (2-norms; a direct solve's own backward error is
# ~1e-15 here).  A factorization costs about N /
# _PANELS_PER_ITERATION GMRES iterations (O(N^3) against one triangular
# solve and one product, O(N^2), plus ~40 us of Python: measured 8 ms
# (double; 5.3 ms since the factors are computed in single precision, left
# at 35 so that the refactorizations stay as they were measured) against
# 0.35 ms at 700 panels, 0.12 ms against 0.05 ms at 150); the next
# call refactorizes once an iteration count exceeds the mean cost per solve
# since the last factorization, the factorization included (the
# preconditioner ages as the hinges move, and that is when a fresh one
# pays).  A solve that has not converged in _GMRES_MAX iterations falls
# back to a fresh factorization at once.
# Below _GMRES_FROM_PANELS panels a factorization is as cheap as the
# iterations (0.20 against 0.25 ms per evaluation at 150 panels): every
# evaluation factorizes afresh.
_GMRES_TOL = 1e-13
_PANELS_PER_ITERATION = 35.0
_GMRES_MAX = 30
_GMRES_FROM_PANELS = 250
# The influence blocks between elements are reused while no element has
# turned (relative to the driven one) by more than this since they were
# computed [rad] (PanelMethod.body_influence); set per solver as
# PanelMethod.reuse_angle (0: recompute at every pose).
REUSE_ANGLE = 1e-6
# A refactorization of the bent foil's matrix started in a second thread
# (PanelMethod._factor_behind) serves from this many steps on (8.7 ms at
# 700 panels: about a coupled step, with the roll-up's worker and the
# solver's threads sharing the cores).
FACTOR_AHEAD_STEPS = 2

# Rows of the influence blocks per claim of a RowShare: 35 at 700 panels
# (20 claims of ~0.1 ms for one hinge, each claim ~10 us of Python).
_ROWS_PER_CLAIM = 35


class PanelMethod:
    """Source-doublet panel solver for one foil and its wake."""

    def __init__(self, geometry, density: float, speed: float, kutta_condition: str = "explicit"):
        n_panels = geometry.n_panels
        # "explicit" (mu_K = mu_{N-1} - mu_0) or "pressure" (equal TE pressures, kutta.py)
        self.kutta_condition = kutta_condition
        self.n = n_panels
        self.density = density
        self.freestream = np.array([speed, 0.0])
        self._kutta_vector = np.zeros(n_panels)
        self._kutta_vector[-1] = 1.0
        self._kutta_vector[0] = -1.0
        self._groups, self._deforming = rigid_groups(geometry)
        self._group_of_panel = np.full(n_panels, -1, dtype=np.int64)
        for g, members in enumerate(self._groups):
            self._group_of_panel[members] = g
        # A foil whose panels all ride on one element (no hinge, or a hinge
        # at the leading edge) has a constant influence matrix: factorize once.
        self.rigid = len(self._groups) == 1 and self._deforming.size == 0
        self._doublet = self._source = None
        self._rigid: RigidSolve | None = None  # a rigid foil's kept inverse (rigid_solve)
        # (body, RowShare) of a begun block update (begin_block_update),
        # finished by the next body_influence.
        self._pending = None
        self._block_shape = None  # relative element angles of the current blocks [rad]
        self.reuse_angle = REUSE_ANGLE
        self._last_mu = None  # the last solve's surface potential (GMRES's start)
        self._guess_step = -1  # history.steps at the last solve
        self._bent_lu = None  # factors of a recent bent-foil matrix (the preconditioner)
        self._refactor = False  # the last GMRES solve took many iterations
        self._since_factor = [0, 0]  # solves and GMRES iterations since the factorization
        # Bent-foil solves: [GMRES solves, GMRES iterations, factorizations].
        self.solve_stats = [0, 0, 0]
        # A factorization under way in a second thread (_factor_behind), the
        # step from which it serves, and that thread.
        self._fresh = None
        self._fresh_step = -1
        self._factor_pool = None
        # The last solve's (doublet, inverse, Kutta column) and its double LU
        # factors where it factorized, for solve_again.
        self._last_system = None
        self._last_factors = None

    # ---- influence -------------------------------------------------------
    def body_influence(self, body: BodyState):
        """Doublet and source influence of the body on its collocation points.

        Panels riding on one rigid element keep their mutual influence as the
        chain bends (it is invariant under a rigid motion), so after the first
        call only the blocks between different elements, and the rows and
        columns of the few panels that touch a hinge node (they stretch
        slightly), are recomputed, and only once the chain's shape has
        moved by more than ``reuse_angle`` (:data:`REUSE_ANGLE`, 1e-6 rad)
        since they were: a time step's coupling iterates share the blocks
        of its first (their shapes differ by ~1e-7 rad; the entries' change
        is first order in that, measured 1e-9 .. 2e-8 in Ct, Cp, eta), while
        their boundary conditions and panels stay exact.  A rigid foil's
        matrix is built and inverted once (:func:`dense_solve._inverse`:
        its solves are then products).  Returns (doublet, source, the
        rigid foil's inverse or None)."""
        self._finish_pending_rows()
        q1 = body.nodes[:-1]
        q2 = body.nodes[1:]
        if self._doublet is None:
            self._doublet, self._source = kernels.panel_potential_matrices(body.colloc, q1, q2)
            if self.rigid:
                self._rigid = RigidSolve(self._doublet, self._source, body.normal, body.mid,
                                         float(np.hypot(*self.freestream)))
            self._block_shape = body.angles[1:] - body.angles[0]
        elif not self.rigid and self._blocks_moved(body):
            self._update_blocks(body.colloc, q1, q2)
        inverse = None if self._rigid is None else self._rigid.inverse
        return self._doublet, self._source, inverse

    def begin_block_update(self, body: BodyState) -> "RowShare | None":
        """Where ``body``'s shape needs new blocks (:meth:`_blocks_moved`,
        which notes the shape), their rows as a :class:`RowShare` for
        :meth:`update_block_rows` (called by one thread or two; the matrices
        are stale until every row is done), else None (a rigid foil, the
        first call, which builds the whole matrices, or blocks still fit).
        The next :meth:`body_influence` takes the rows left and waits for
        all of them, so that no caller sees the matrices half done."""
        if self._doublet is None or self.rigid or not self._blocks_moved(body):
            return None
        self._pending = (body, RowShare(self.n, _ROWS_PER_CLAIM))
        return self._pending[1]

    def update_block_rows(self, body: BodyState, share: "RowShare") -> None:
        """Update the rows of the blocks that ``share`` still holds, a claim
        at a time (``kernels.update_panel_potential_rows``: each row the same
        bits whichever thread does it), until none is left."""
        q1 = body.nodes[:-1]
        q2 = body.nodes[1:]
        while (rows := share.claim()) is not None:
            try:
                kernels.update_panel_potential_rows(body.colloc, q1, q2, self._group_of_panel,
                                                    self._doublet, self._source, *rows)
            except BaseException as error:
                share.fail(error)
                raise
            share.finish(rows)

    def _finish_pending_rows(self) -> None:
        """Take the rows of a begun update that are left and wait for all
        (another thread's claims included): the matrices are whole after."""
        if self._pending is not None:
            body, share = self._pending
            self._pending = None
            self.update_block_rows(body, share)
            share.wait()

    def _blocks_moved(self, body: BodyState) -> bool:
        """True (and the blocks' pose noted) when an element has turned,
        relative to the driven one, by more than ``reuse_angle`` [rad] since
        the blocks were last computed; the entries depend on the chain's
        shape only (they are invariant under a rigid motion of the whole
        foil), and the relative angles are that shape."""
        shape = body.angles[1:] - body.angles[0]
        if self._block_shape is not None and \
                np.max(np.abs(shape - self._block_shape)) <= self.reuse_angle:
            return False
        self._block_shape = shape.copy()
        return True

    def _update_blocks(self, colloc, q1, q2) -> None:
        kernels.refresh_panel_potentials(colloc, q1, q2, self._group_of_panel,
                                         self._doublet, self._source)

    @staticmethod
    def wake_potential(colloc: np.ndarray, wake) -> np.ndarray:
        """Potential of the free wake panels at the collocation points (the
        cut of a panel across the body moved off it, :func:`cut_correction`);
        the panels in the wake's kept order (:meth:`Wake.free_panel_order`)."""
        q1, q2, mu = wake.free_panels()
        if mu.size == 0:
            return np.zeros(colloc.shape[0])
        return (kernels.doublet_potential_sum(colloc, q1, q2, mu, wake.free_panel_order)
                + cut_correction(colloc, q1, q2, mu))

    @staticmethod
    def wake_gradient(colloc: np.ndarray, wake) -> np.ndarray:
        """Gradient of :meth:`wake_potential` at ``colloc`` (the velocity of
        the free panels' end vortices, exact: no core; the nodes in the
        wake's kept order)."""
        positions, gamma = wake.free_node_vortices()
        if gamma.size == 0:
            return np.zeros_like(colloc)
        return kernels.vortex_velocity_sum(colloc, positions, gamma, 0.0, wake.free_node_order)

    def frozen_wake(self, colloc: np.ndarray, wake, panels=None) -> "FrozenWake":
        """The free wake's potential near the points ``colloc``, frozen for a
        time step: its value and gradient there, for the Taylor expansion

            phi_w(c) = phi_w(c0) + grad phi_w(c0) . (c - c0) + O(|c - c0|^2)

        at points c near c0 = ``colloc``.  Within a coupled step the free
        wake does not move, and the collocation points of the coupling
        iterations differ from those of the predicted pose by O(dt^3) (the
        predictor's error): the neglected term is of second order in that
        difference, and no iteration needs a wake sum of its own.

        Except next to the body: a free panel's end vortex at distance r
        from a collocation point makes the neglected term ~ (|c - c0| / r)^2
        of its potential, and the newest shed node can lie 1e-4 c behind
        the trailing edge (a short Kutta panel when the TE slip speed
        nearly vanishes) while a light, fast tail moves the iterates' TE by
        ~2e-4 c: the expansion then missed the wake's potential at the TE
        panels by 10-50 % of mu, and the coupling of a 4-hinge plate of the
        section's own mass (80 panels, 60 steps per cycle) did not converge
        (docs/coupling.md).  The free panels with an end point within
        ``_EXACT_WAKE_REACH`` of the body's length of a collocation point,
        and always the newest one (its first end is the Kutta panel's far
        end, which :meth:`Wake.attach` lays afresh from each iterate's TE),
        are therefore summed exactly at each call, as they lie then (a few
        panels: O(N) each).  The other panels' potential and gradient are
        summed in one pass (``kernels.doublet_potential_gradient_sum``: by
        the FMM, the gradient within 4 ``FMM_TOL`` sum_j |mu_j| l_j /
        (2 pi |c - z_j|^2) of the end vortices' direct sum).

        ``panels``: copies of ``wake.free_panels()`` (q1, q2, mu) to sum
        instead of the wake's own arrays, for a second thread (flexfin.fluid.rollup,
        ``SelfSumAhead.run_ahead``) while the main thread goes on; their k-d
        order is then made from them (the same as the wake's)."""
        q1, q2, mu = wake.free_panels() if panels is None else panels
        near = _near_panels(colloc, q1, q2, _EXACT_WAKE_REACH * _extent(colloc))
        if near.size:
            near[-1] = True
        if not near.any():  # no free panel yet
            return FrozenWake(colloc=colloc, potential=np.zeros(colloc.shape[0]),
                              gradient=np.zeros_like(colloc))
        far_mu = np.where(near, 0.0, mu)
        # The potential and its gradient (the far panels' end vortices) in
        # one pass: the gradient's far field is the derivative of the
        # potential's local series (kernels.fmm_expansions, "The
        # gradient").
        order = wake.free_panel_order if panels is None else None
        potential, gradient = kernels.doublet_potential_gradient_sum(colloc, q1, q2, far_mu, order)
        potential = potential + cut_correction(colloc, q1, q2, far_mu)
        return FrozenWake(colloc=colloc, potential=potential, gradient=gradient,
                          near=(wake, np.flatnonzero(near)))

    # ---- solve -----------------------------------------------------------
    def solve(self, body: BodyState, wake, wake_phi: np.ndarray,
              history: PotentialHistory) -> FluidSolution:
        """Surface potential, pressure and loads for the current body and wake."""
        mu, sigma = self.solve_potential(body, wake, wake_phi, history)
        if self.kutta_condition != "pressure":
            return self._loads(body, mu, sigma, float(mu[-1] - mu[0]), history.rate(mu))
        doublet, inverse, kutta_col = self._last_system
        return self._pressure_kutta(body, doublet, inverse, kutta_col, mu, sigma, history)

    def solve_potential(self, body: BodyState, wake, wake_phi: np.ndarray,
                        history: PotentialHistory):
        """(mu, sigma): the surface potential [m^2/s] of the explicit Kutta
        condition's system and the source strengths [m/s], without the
        loads (:meth:`solve` adds them; the leading-edge step forms its
        loads once, from a combination of two solutions)."""
        doublet, source, inverse = self.body_influence(body)
        sigma = np.einsum("ij,ij->i", body.normal, body.panel_vel - self.freestream)
        kq1, kq2 = wake.kutta_panel()
        kutta_col = kernels.doublet_potential_matrix(body.colloc, kq1, kq2)[:, 0]
        self._last_system = (doublet, inverse, kutta_col)
        if inverse is not None:  # no product with S: sigma in the rigid span (rigid_solve)
            mu = self._rigid.solve(sigma, wake_phi, kutta_col, self._kutta_vector)
        else:
            rhs = -(source @ sigma) - wake_phi
            mu = self._solve_dirichlet(doublet, inverse, kutta_col, rhs, self._guess(history))
        self._last_mu = mu
        return mu, sigma

    def _guess(self, history: PotentialHistory):
        """A nearby surface potential to start an iterative solve from: the
        last solve's within a time step (a coupling iterate close to the
        last), at a step's first solve the last two steps' extrapolated."""
        if history.steps != self._guess_step:
            self._guess_step = history.steps
            return history.extrapolated()
        return self._last_mu

    def _pressure_kutta(self, body, doublet, inverse, kutta_col, mu, sigma, history):
        """The flow whose Kutta strength mu_K = mu_{N-1} - mu_0 + delta
        equalizes the two trailing-edge pressures (kutta.py, equation PK):
        mu(delta) = mu - delta z with A z = K (A the explicit system's
        matrix, already inverted or factorized), delta by a quadratic fit and
        Newton steps."""
        z = self._solve_dirichlet(doublet, inverse, kutta_col, kutta_col)

        def flow(delta):
            m = mu - delta * z
            return self._loads(body, m, sigma, float(m[-1] - m[0]) + delta, history.rate(m))

        q = 0.5 * self.density * float(self.freestream @ self.freestream)
        delta, _, _ = kutta.solve_pressure_kutta(
            lambda d: kutta.te_pressure_jump(flow(d).pressure),
            scale=float(np.max(np.abs(mu))), dynamic_pressure=q)
        return flow(delta)

    def solve_again(self, rhs: np.ndarray) -> np.ndarray:
        """z of (D + K e^T) z = ``rhs``, the system of the last :meth:`solve`
        (its body and Kutta panel), from that solve's factors: a rigid foil's
        kept inverse, a bent foil's LU factors where it factorized, else
        GMRES with its preconditioner.  For a response that is linear in a
        second right-hand side (the leading-edge vortex's strength,
        fluid/leading_edge.py): one factorization, two right-hand sides."""
        doublet, inverse, kutta_col = self._last_system
        if inverse is not None or self._last_factors is None:
            return self._solve_dirichlet(doublet, inverse, kutta_col, rhs, None, fresh=False)
        return _lu_solve(self._last_factors, rhs)

    def _solve_dirichlet(self, doublet, inverse, kutta_col, rhs, guess=None, fresh=True):
        """Solve (D + K e^T) mu = rhs, e = e_{N-1} - e_0 (explicit Kutta);
        ``guess``: a nearby solution, where an iterative solve can use it."""
        if inverse is not None:  # a rigid foil: D^-1 kept (Sherman-Morrison for K e^T)
            return self._rigid.solve_rhs(rhs, kutta_col, self._kutta_vector)
        if not fresh:  # the last solve's system, GMRES with its preconditioner
            mu, _, converged = preconditioned_gmres(doublet, kutta_col, self._bent_lu, rhs,
                                                    _GMRES_TOL, _GMRES_MAX, guess)
            if converged:
                return mu
            return _lu_solve(_lu_factor(doublet + np.outer(kutta_col, self._kutta_vector)), rhs)
        return self._solve_bending(doublet, kutta_col, rhs, guess)

    def _solve_bending(self, doublet, kutta_col, rhs, guess=None):
        """Solve the bent foil's system (D + K e^T) mu = rhs by GMRES from
        ``guess`` (the last evaluation's surface potential), preconditioned
        with the LU factors of an earlier, nearby matrix
        (:func:`preconditioned_gmres`), refactorizing when that matrix has
        aged so far that the iterations cost more than a fresh one: in a
        second thread where the process has a core to spare, the new
        factors serving from the step after next (:meth:`_factor_behind`).

        As the hinges bend only the blocks between elements (and the
        deforming panels' rows and columns) change, by the hinges' motion
        since the factorization: a factorization (O(N^3), 5.3 ms at 700
        panels) serves many steps instead of one, each solve a few O(N^2)
        iterations."""
        e = self._kutta_vector
        self._last_factors = None
        if self._fresh is not None and self._guess_step >= self._fresh_step:
            self._take_fresh_factors()
        if self._bent_lu is not None and not self._refactor and self.n >= _GMRES_FROM_PANELS:
            mu, iterations, converged = self._gmres(doublet, kutta_col, rhs, guess)
            if converged:
                if self._aged(iterations):
                    self._refactor = not self._factor_behind(doublet + np.outer(kutta_col, e))
                return mu
        self._drop_fresh_factors()
        matrix = doublet + np.outer(kutta_col, e)
        self._refactor = False
        self._since_factor = [1, 0]
        self.solve_stats[2] += 1
        if self.n >= _GMRES_FROM_PANELS:
            # Factorized in single precision (5.3 against 7.0 ms at 700
            # panels) and solved by GMRES with those fresh factors, as every
            # later solve until the next factorization: a sweep worker of
            # one thread, which factorizes here, 3 % faster (one hinge).
            self._bent_lu = _single_factors(matrix)
            mu, _, converged = self._gmres(doublet, kutta_col, rhs, guess)
            if converged:
                return mu
        factors = _lu_factor(matrix)
        self._last_factors = factors
        # The next solves' preconditioner: these factors, rounded to single
        # precision where GMRES will use them.
        self._bent_lu = single_precision(factors) if self.n >= _GMRES_FROM_PANELS else factors
        return _lu_solve(factors, rhs)

    def _gmres(self, doublet, kutta_col, rhs, guess):
        """(mu, iterations, converged): GMRES preconditioned by the current factors,
        counted in ``solve_stats`` and in the solves since the factorization."""
        mu, iterations, converged = preconditioned_gmres(
            doublet, kutta_col, self._bent_lu, rhs, _GMRES_TOL, _GMRES_MAX, guess)
        self.solve_stats[0] += 1
        self.solve_stats[1] += iterations
        if converged:
            self._since_factor[0] += 1
            self._since_factor[1] += iterations
        return mu, iterations, converged

    def _aged(self, iterations: int) -> bool:
        """Whether the preconditioner has aged so far that a fresh one pays:
        the last solve's ``iterations`` exceed the mean cost per solve since
        the factorization, the factorization included (N /
        _PANELS_PER_ITERATION iterations, also where a second thread
        factorizes: refactorizing there whenever the iterations rise, 190
        instead of 69 factorizations in 1600 steps, saved 10 % of the
        iterations and no time)."""
        solves, spent = self._since_factor
        return iterations * solves > self.n / _PANELS_PER_ITERATION + spent

    def _factor_behind(self, matrix: np.ndarray) -> bool:
        """Start factorizing ``matrix`` (this evaluation's) in a second
        thread for the solves from two steps on (LAPACK's getrf releases
        the GIL), where the process has a core to spare; True if started
        (or one is already under way).  The factors serve from a fixed
        step, whatever the threads' timing, so a run gives the same
        numbers each time; until then GMRES goes on with the older ones."""
        if self._guess_step < 0 or not rollup._spare_core():
            return False  # no run's steps to serve from, or no core to spare
        if self._fresh is None:
            if self._factor_pool is None:
                from concurrent.futures import ThreadPoolExecutor
                self._factor_pool = ThreadPoolExecutor(max_workers=1,
                                                       thread_name_prefix="flexfin-factor")
            self._fresh = self._factor_pool.submit(_single_factors, matrix)
            self._fresh_step = self._guess_step + FACTOR_AHEAD_STEPS
        return True

    def _take_fresh_factors(self) -> None:
        """The factors started by :meth:`_factor_behind` become the
        preconditioner (waiting for them if they are not done)."""
        self._bent_lu = self._fresh.result()
        self._fresh = None
        self._refactor = False
        self._since_factor = [0, 0]
        self.solve_stats[2] += 1

    def _drop_fresh_factors(self) -> None:
        """Forget factors under way (a factorization here supersedes them)."""
        if self._fresh is not None:
            self._fresh.result()
            self._fresh = None

    def close(self) -> None:
        """End the factorizing thread (a run's end)."""
        self._drop_fresh_factors()
        if self._factor_pool is not None:
            self._factor_pool.shutdown(wait=True)
            self._factor_pool = None

    def _loads(self, body, mu, sigma, mu_kutta, dmu_dt) -> FluidSolution:
        return surface_loads(body, mu, sigma, mu_kutta, dmu_dt, self.freestream, self.density)

    # ---- wake roll-up ----------------------------------------------------
    def field_velocity(self, points: np.ndarray, body: BodyState, sol: FluidSolution,
                       wake, core_radius: float) -> np.ndarray:
        """Fluid velocity [m/s] at ``points``: the stream, the body's source and
        doublet panels (exact; a doublet panel's velocity is that of its two
        end vortices, no core; both in one walk of the body's tree) and the
        wake panels' end vortices, each with a Rankine core of radius
        ``core_radius`` [m] (the nodes in the wake's order of the step,
        :meth:`Wake.free_node_order`).  At the wake's own nodes (the
        roll-up) the body's and the wake's sums share two threads
        (``kernels.rollup_sums``).  A run's roll-up comes from
        :meth:`rollup_velocity` instead wherever the wake's sum was started
        ahead in a second thread (:mod:`flexfin.fluid.rollup`); this is the
        roll-up of a one-thread process and of a run's first steps."""
        vel = np.broadcast_to(self.freestream, points.shape).copy()
        # body_vortices puts node k's vortex at panel k's first end, q1_k
        positions, body_gamma = self.body_vortices(body, sol, wake)
        m = wake.n_nodes
        nodes, gamma = wake.nodes[: m - 1], wake.node_vortices()[: m - 1]
        if core_radius > 0.0 and points.shape == nodes.shape and np.array_equal(points, nodes):
            # the roll-up: the wake's own nodes, each (target, vortex) pair
            # once, and the body's terms, the two sums sharing two threads
            from_body, from_wake = kernels.rollup_sums(nodes, gamma, core_radius,
                                                       wake.free_node_order, positions,
                                                       body.nodes[1:], sol.sigma, body_gamma)
            vel += from_body
            vel += from_wake
            return vel
        vel += kernels.body_velocity_sum(points, positions, body.nodes[1:], sol.sigma, body_gamma)
        vel += kernels.vortex_velocity_sum(points, nodes, gamma, core_radius,
                                           wake.free_node_order)
        return vel

    def rollup_velocity(self, body: BodyState, sol: FluidSolution, wake, core_radius: float,
                        fixed: np.ndarray, from_body: np.ndarray | None = None) -> np.ndarray:
        """Fluid velocity [m/s] at the wake's free nodes 0 .. m - 2 (the
        roll-up, as :meth:`field_velocity` there) from ``fixed`` (m - 2, 2),
        the velocity at nodes 0 .. m - 3 of their own vortices (S of
        :mod:`flexfin.fluid.rollup`, summed ahead): adds the stream, the body's
        terms (``from_body``, :meth:`rollup_body_terms`, where they were
        summed already), node m - 2's vortex at the others and theirs at
        node m - 2."""
        m = wake.n_nodes
        k = m - 2
        nodes, gamma = wake.nodes[: m - 1], wake.node_vortices()[: m - 1]
        vel = self.rollup_body_terms(body, sol, wake) if from_body is None else from_body.copy()
        vel += self.freestream
        vel[:k] += fixed
        compile_ahead.wait_for(kernels.vortex_velocity_direct)
        vel[:k] += kernels.vortex_velocity_direct(nodes[:k], nodes[k:], gamma[k:], core_radius)
        vel[k:] += kernels.vortex_velocity_direct(nodes[k:], nodes[:k], gamma[:k], core_radius)
        return vel

    def rollup_body_terms(self, body: BodyState, sol: FluidSolution, wake,
                          threads: int = 2) -> np.ndarray:
        """(m - 1, 2) the velocity [m/s] at the wake's free nodes of the
        body's source panels and its doublet panels' end vortices
        (``kernels.body_velocity_sum``; ``threads`` < 2: in this thread
        alone, while a worker thread sums the wake's vortices)."""
        positions, body_gamma = self.body_vortices(body, sol, wake)
        nodes = wake.nodes[: wake.n_nodes - 1]
        return kernels.body_velocity_sum(nodes, positions, body.nodes[1:], sol.sigma, body_gamma,
                                         threads)

    @staticmethod
    def body_vortices(body: BodyState, sol: FluidSolution, wake):
        """Vortices equivalent to the body's doublet panels: node k carries
        mu_{k-1} - mu_k; the trailing-edge node's share is merged with the
        Kutta panel's vortex there (they cancel under the explicit Kutta
        condition; the pressure condition leaves a vortex mu_{N-1} - mu_0 - mu_K)."""
        mu = sol.mu
        gamma = np.empty(mu.size)
        gamma[0] = mu[-1] - mu[0] + wake.node_vortices()[wake.n_nodes - 1]
        gamma[1:] = mu[:-1] - mu[1:]
        return body.nodes[:-1], gamma
