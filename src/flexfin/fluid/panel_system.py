"""Several bodies and their wakes in one flow (docs/bodies.md).

Every body b carries its own source and doublet panels and sheds its own
wake; the Dirichlet condition at each collocation point c_i of body a sums
every body's panels and every wake:

    sum_b [ sum_{j in b} D_ij mu_j + K_ib mu_K,b + sum_{j in b} S_ij sigma_j ]
        + sum_w phi_w(c_i) = 0,                                         (S)

sigma_j = n_j . (v_j - U) as for one body (panel_method.py, (BC)), K_ib the
potential at c_i of body b's Kutta panel and, one explicit Kutta condition
per body, mu_K,b = mu_last,b - mu_first,b (its own trailing-edge panels).
The unknowns of all bodies are solved together: one dense system of
N = sum_b N_b rows.  Its entries between panels of one rigid element (a
rigid body's own blocks, a hinged body's within each element) are
invariant under the element's rigid motion and computed once; the others
(between bodies, between a hinged body's elements, and the rows and
columns of the panels at its hinges) are refreshed in place at every
solve by the vectorized ``kernels.update_panel_potentials``, except those
between panels that have not moved since the last solve (a rigid body's
and a driven element's, in a coupled step's later evaluations).  The
system is solved by GMRES preconditioned by each body's own block
(:func:`flexfin.fluid.dense_solve.block_gmres`: the kept inverse of D_bb
and its own Kutta column by Sherman-Morrison), from the last solve's
solution, to 1e-14 of the right-hand side; a hinged body's kept inverse is
refreshed once the iterations grow (:data:`AGED_ITERATIONS`), and a solve
that does not converge falls back to LU.
A body's own wake's potential on it is :meth:`PanelMethod.wake_potential`
(as for one body); another body's wake's is the same panel sum with the
cut of a panel across this body moved onto rays away from the body's
centre (:func:`flexfin.fluid.fence.radial_cut_correction`: single-valued on
the body and continuous in time for wake nodes held outside it by the fence,
docs/bodies.md, "The wake encounter").

Each body's pressure and loads are those of one body
(:func:`flexfin.fluid.surface_flow.surface_loads`), from its own d mu/ds,
d mu/dt and panel velocities.

The roll-up: the velocity at every wake's free nodes is the stream, every
body's source panels and doublet end vortices
(``kernels.body_velocity_sum``), every other wake's vortices
(``kernels.vortex_velocity_sum``) and the wake's own
(``kernels.vortex_self_sum``): sum_a sum_b O(M_a N_b) + sum_a sum_w
O(M_a M_w) terms.  All the wakes' free nodes are stacked into one set of
targets and vortices: one sum of every body's terms per body, one sum of
the vortices on themselves (each pair once), taken by ``kernels.dispatch``
(direct at moderate sizes, the fast multipole method for large ones).  As
for one body (:mod:`flexfin.fluid.rollup`), the vortices fixed when a step
begins (each wake's nodes but its Kutta panel's far end) are summed on
themselves in a worker thread while the step's solve runs, once they are
many (:meth:`PanelSystem.start_rollup`, :data:`AHEAD_NODES`), and the
roll-up adds the Kutta panels'
far ends' vortices (2 B M pairs).  Likewise a wake's potential is one sum
at every body's points (``kernels.doublet_potential_sum``).

Without a wall the system's matrix A is D itself with the Kutta columns
added (:meth:`PanelSystem.matrix`): D's 2 B Kutta columns are kept aside
and put back before the next refresh, no copy of D a solve.

Where that saves wall time (:class:`WorkerTrust`) the roll-up's
worker thread (``fluid.rollup.SelfSumAhead``) takes a share of each step:
the later half of the wakes' potential, the rows of the blocks' refresh
that it claims before this thread comes for them (:class:`RowShare`),
then, once the Kutta strengths are set, the wakes' free vortices on
themselves (``kernels.vortex_self_velocity_twin``: the numbers of the
parallel ``kernels.vortex_self_velocity``, serially) and the later half
of the bodies' terms at the roll-up.  A part the worker has not begun
when this thread needs it is taken back and made here; every part is the
same bits in either thread and the parts are added in the bodies' and
wakes' order, so a run gives the same numbers with the worker, without it
and whatever the threads' timing.
"""

from __future__ import annotations

import time
from itertools import accumulate, pairwise

import numpy as np

from flexfin import kernels
from flexfin.fluid.dense_solve import _inverse, block_gmres
from flexfin.fluid.fence import radial_cut_correction
from flexfin.fluid.near_wake import cut_correction
from flexfin.fluid.row_share import RowShare
from flexfin.fluid.surface_flow import FluidSolution, PotentialHistory, surface_loads
from flexfin.fluid.wake import Wake
from flexfin.foil.body import BodyState
from flexfin.kernels import dispatch
from flexfin.kernels.fmm import _PARALLEL_FMM_TARGETS

# The system's GMRES (PanelSystem.solve_system): converged when the residual
# is below this fraction of the right-hand side (2-norms; measured, 150
# panels a body, 3 cycles: the loads within 1e-12 of LU's), at most this
# many iterations (then LU).
GMRES_TOL = 1e-14
GMRES_MAX = 40
# The roll-up's fixed vortices are summed in the worker thread from this
# many (stacked over the wakes; where the sum takes the fast multipole
# method and costs milliseconds), from the step's start.  Below, that
# hand-over cost more than it saved (measured, the rigid pair of
# benchmarks/bench_school.py on 2 cores at load 5-6, 8.2 against 6.5 ms a
# step over 3 cycles with the worker from 64 nodes, 9.9 against 9.2 ms over
# 10 cycles) and changed the sum's rounding: the free vortices are summed
# whole instead, in the worker once the Kutta strengths are set
# (begin_rollup) where it shares the step, the same bits.
AHEAD_NODES = 2000
# Systems of at least this many entries refresh their blocks in the
# roll-up's worker and the calling thread together (PanelSystem.begin_matrix),
# this many rows a claim.
SHARED_ENTRIES = 10_000
ROWS_PER_CLAIM = 32
# Wakes of at least this many free panels have their potential on the
# bodies summed in the worker (the later half of the wakes), and the
# bodies' terms at the roll-up's nodes (the later half of the bodies) from
# this many nodes.
SHARED_PANELS = 64
# The worker's share of a step (WorkerTrust): probed in windows of this
# many steps (alone, sharing, alone); kept for this many steps where the
# sharing window took this many times less wall time at least, else the
# steps go alone for this many.  Measured, the rigid pair of
# benchmarks/bench_school.py in one process on 2 cores busy with other
# work (load 2-2.6), runs alternating (ms a step, wall / CPU): 2.93 / 2.09
# alone, 3.84 / 2.45 sharing every step; the CPU time over the wall time
# was 1.4 there with no wall time saved, so only the wall time decides.
TRUST_WINDOW = 12
TRUST_GAIN = 1.05
TRUST_SHARE_STEPS = 300
TRUST_PAUSE_STEPS = 1000
# A hinged body's kept inverse (the preconditioner's block) is refreshed
# once a solve takes this many iterations more than the first solve after
# the last refresh (its panels move away from the block's).
AGED_ITERATIONS = 3


class WorkerTrust:
    """Whether handing the roll-up's worker thread a share of a school's
    step (:meth:`PanelSystem.solve`, :meth:`PanelSystem.rollup_velocities`)
    saves wall time where the run is: measured, by a probe of three
    windows of :data:`TRUST_WINDOW` steps each, alone, sharing, alone (the
    two alone windows' mean against the sharing one, so that the wakes'
    growth cancels), from the first step whose wakes have
    :data:`SHARED_PANELS` panels each on average.  Where sharing took
    :data:`TRUST_GAIN` times less time at least, the steps share for
    :data:`TRUST_SHARE_STEPS` steps, else they go alone for
    :data:`TRUST_PAUSE_STEPS` (the other core busy with other work: the two
    threads take turns, and each hand-over costs more than it saves); then
    the next probe.  Only the timing depends on it: each part gives the
    same bits in either thread."""

    def __init__(self):
        self.active = False  # whether the step under way shares its work
        self._probe: list[float] | None = []  # the probe's window times, None between probes
        self._mark: float | None = None  # when the window under way began
        self._steps = 0  # steps into the window, or left until the next probe
        self._sharing = False  # the decision between probes

    def step(self, large: bool = True) -> None:
        """A step begins; ``large``: whether its shares are large enough to
        hand over (a step of short wakes shares nothing and is not
        measured)."""
        if not large:
            self.active = False
            self._mark = None
            return
        if self._probe is None:  # between probes
            self._steps -= 1
            if self._steps > 0:
                self.active = self._sharing
                return
            self._probe, self._mark = [], None
        now = time.perf_counter()
        if self._mark is None:
            self._mark, self._steps = now, 0
        elif self._steps >= TRUST_WINDOW:
            self._probe.append(now - self._mark)
            self._mark, self._steps = now, 0
            if len(self._probe) == 3:
                alone, shared = 0.5 * (self._probe[0] + self._probe[2]), self._probe[1]
                self._sharing = TRUST_GAIN * shared <= alone
                self._steps = TRUST_SHARE_STEPS if self._sharing else TRUST_PAUSE_STEPS
                self._probe, self._mark = None, None
                self.active = self._sharing
                return
        self._steps += 1
        self.active = len(self._probe) == 1  # the probe's middle window shares


class PanelSystem:
    """The flow solve of several bodies and their wakes ((S) above).

    density [kg/m^3]; speed U [m/s] of the stream in +x (``freestream``);
    ``groups``: for each body, (N_b,) the rigid element carrying each panel
    (-1: a panel that deforms, at a hinge; ``panel_method.rigid_groups``),
    None for a rigid body (one group)."""

    def __init__(self, n_panels: tuple[int, ...], density: float, speed: float,
                 wall: float | None = None, rigid: tuple[bool, ...] | None = None,
                 groups=None):
        self.sizes = tuple(int(n) for n in n_panels)
        # Whether each body is rigid (its own inverse kept for good); a
        # hinged body's panels move relative to each other as it deflects.
        self.rigid = tuple(rigid) if rigid is not None else (True,) * len(self.sizes)
        self.offsets = np.concatenate([[0], np.cumsum(self.sizes)]).astype(np.int64)
        self.density = density
        self.freestream = np.array([speed, 0.0])
        self._group = self._global_groups(groups)
        # An id no element has: the panels that have not moved since the
        # last solve (their mutual entries are kept).
        self._still = int(self._group.max()) + 1
        # D and S of the whole system, kept between solves and refreshed in
        # place (module docstring), and the panels they were made for.
        self._doublet: np.ndarray | None = None
        self._source: np.ndarray | None = None
        self._q1 = self._q2 = None
        # A refresh of the blocks begun in the roll-up's worker
        # (begin_matrix): (bodies, colloc, q1, q2, group, RowShare), else None.
        self._pending = None
        # The fixed vortices' sum noted by start_rollup: (wakes, ahead), else None.
        self._rollup_request = None
        # The free vortices' sum begun by begin_rollup: (future, nodes,
        # gamma, core_radius), else None.
        self._full_sum = None
        # Whether a step shares its work with the worker (WorkerTrust).
        self._trust = WorkerTrust()
        # The array that matrix() writes A into, made once (with a wall; with
        # none, A is D itself with the Kutta columns added, and
        # _clean_kutta keeps those columns of D: _restore_kutta).
        self._system: np.ndarray | None = None
        self._kutta_cols = np.array([c for b in range(len(self.sizes))
                                     for c in (self.offsets[b + 1] - 1, self.offsets[b])],
                                    dtype=np.int64)
        self._clean_kutta: np.ndarray | None = None
        # The preconditioner: each body's kept D_bb^-1, row-major, stacked.
        self._inverses = np.empty(sum(n * n for n in self.sizes))
        self._starts = np.concatenate([[0], np.cumsum([n * n for n in self.sizes])[:-1]]
                                      ).astype(np.int64)
        self._made = False  # the inverses made (a rigid body's once)
        self._refresh = True  # the flexible bodies' inverses are remade at the next build
        self._fresh_iterations: int | None = None
        self._last_mu: np.ndarray | None = None
        # [solves, GMRES iterations, LU fallbacks, refreshes of the inverses]
        self.solve_stats = [0, 0, 0, 0]
        # A plane wall y = wall [m] (None: none), by images: every panel and
        # vortex has its mirror image across the wall, a doublet or source
        # panel of the same strength on the mirrored panel (its ends
        # swapped, so that its normal is the mirror of the body's), a
        # vortex of the opposite circulation; the normal velocity on the
        # wall is then zero (the images are in the kernels' sums below).
        self.wall = wall

    def _global_groups(self, groups) -> np.ndarray:
        """(N,) every panel's element id, unique over the bodies (-1 kept)."""
        out, base = [], 0
        for b, n in enumerate(self.sizes):
            local = (np.zeros(n, dtype=np.int64) if groups is None or groups[b] is None
                     else np.asarray(groups[b], dtype=np.int64))
            out.append(np.where(local >= 0, local + base, -1))
            base += int(local.max(initial=0)) + 1
        return np.concatenate(out).astype(np.int64)

    @property
    def n(self) -> int:
        """Unknowns of the whole system (every body's panels)."""
        return int(self.offsets[-1])

    def _block(self, b: int) -> slice:
        return slice(int(self.offsets[b]), int(self.offsets[b + 1]))

    @staticmethod
    def _stacked(bodies: list[BodyState]):
        """(colloc, q1, q2) of every body's panels, in the bodies' order."""
        return (np.concatenate([b.colloc for b in bodies]),
                np.concatenate([b.nodes[:-1] for b in bodies]),
                np.concatenate([b.nodes[1:] for b in bodies]))

    def _moved_groups(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray | None:
        """(N,) the element of each panel for a refresh of the blocks to
        the panels (q1, q2), those that have not moved since the last
        refresh counted as one element (their entries are those of the
        same positions); None where no entry changes (every panel in one
        element: a rigid body alone, or nothing moved)."""
        group = self._group.copy()
        if kernels.mark_unmoved_panels(q1, q2, self._q1, self._q2, group, self._still):
            return group
        return None

    def _restore_kutta(self) -> None:
        """D's Kutta columns back where :meth:`matrix` added the Kutta
        panels' columns to them in D itself (no wall): D whole again, for
        a refresh of its blocks and the body's inverses."""
        if self._clean_kutta is not None:
            self._doublet[:, self._kutta_cols] = self._clean_kutta
            self._clean_kutta = None

    def begin_matrix(self, bodies: list[BodyState], ahead) -> None:
        """Begin the refresh of the blocks for ``bodies`` (as :meth:`matrix`
        makes it) in the worker thread of ``ahead`` (a
        :class:`flexfin.fluid.rollup.SelfSumAhead`), its rows claimed a
        chunk at a time (:class:`RowShare`): the next :meth:`matrix` for
        the same bodies claims the rows left in the calling thread and
        waits for the rest, so that the caller can sum the wakes'
        potential (:meth:`wake_potential`) meanwhile.  Each row is the same
        bits whichever thread makes it (``kernels.update_panel_potential_rows``).
        Nothing where there is no worker, before the first build, or for
        fewer than :data:`SHARED_ENTRIES` entries."""
        ahead = self._sharing(ahead)
        if ahead is None or self._doublet is None or self.n * self.n < SHARED_ENTRIES:
            return
        self._finish_pending()
        colloc, q1, q2 = self._stacked(bodies)
        group = self._moved_groups(q1, q2)
        if group is None:
            return
        self._restore_kutta()  # before any row is written
        share = RowShare(self.n, ROWS_PER_CLAIM)
        self._pending = (list(bodies), colloc, q1, q2, group, share)
        ahead.run_ahead(_refresh_rows, colloc, q1, q2, group, self._doublet, self._source,
                        share)

    def _finish_pending(self):
        """The rows of a begun refresh left, claimed here, and the wait for
        the worker's (the blocks are whole after); its (bodies, colloc,
        q1, q2), or None where none was begun."""
        if self._pending is None:
            return None
        bodies, colloc, q1, q2, group, share = self._pending
        self._pending = None
        _refresh_rows(colloc, q1, q2, group, self._doublet, self._source, share)
        share.wait()
        self._q1, self._q2 = q1, q2
        return bodies, colloc, q1, q2

    def _influence(self, bodies: list[BodyState]):
        """(colloc, q1, q2) of ``bodies`` stacked, and D and S for their
        panels now: built whole at the first call, then refreshed in place
        between panels of different elements
        (``kernels.update_panel_potentials``), the panels that have not
        moved since the last call counted as one element
        (:meth:`_moved_groups`); a refresh begun by :meth:`begin_matrix`
        for these bodies finished."""
        begun = self._finish_pending()
        if begun is not None and len(begun[0]) == len(bodies) and all(
                a is b for a, b in zip(begun[0], bodies)):
            colloc, q1, q2 = begun[1:]
        else:
            colloc, q1, q2 = self._stacked(bodies)
            self._restore_kutta()
            if self._doublet is None:
                self._doublet, self._source = kernels.panel_potential_matrices(colloc, q1, q2)
            else:
                group = self._moved_groups(q1, q2)
                if group is not None:
                    kernels.refresh_panel_potentials(colloc, q1, q2, group, self._doublet,
                                                     self._source)
            self._q1, self._q2 = q1, q2
        self._restore_kutta()
        if self._refresh:
            self._remake_inverses()
        return colloc, q1, q2

    def _remake_inverses(self) -> None:
        """Each body's D_bb^-1 into the preconditioner (a rigid body's at
        the first build only: its block never changes)."""
        for b, n in enumerate(self.sizes):
            if not self._made or not self.rigid[b]:
                rows = self._block(b)
                start = int(self._starts[b])
                self._inverses[start:start + n * n] = _inverse(self._doublet[rows, rows]).ravel()
        self._made, self._refresh = True, False
        self._fresh_iterations = None
        self.solve_stats[3] += 1

    def matrix(self, bodies: list[BodyState], wakes: list[Wake]):
        """(A, S, kutta): the system's matrix A = D + sum_b K_b e_b^T (the
        explicit Kutta conditions, e_b = e_last,b - e_first,b), the source
        influence S, both (N, N), for the bodies where they are now, and
        the Kutta columns K_b (B, N).  A is written into one array kept
        for the run (no fresh N x N array a solve), which the next call
        overwrites: without a wall D itself, its 2 B Kutta columns kept
        aside and put back before D is next refreshed (:meth:`_restore_kutta`),
        with one a copy of D, the images added."""
        colloc, q1, q2 = self._influence(bodies)
        source = self._source
        if self.wall is None:
            doublet = self._doublet
            self._clean_kutta = doublet[:, self._kutta_cols]
        else:
            if self._system is None:
                self._system = np.empty_like(self._doublet)
            doublet = self._system
            np.copyto(doublet, self._doublet)
            d, s = kernels.panel_potential_matrices(colloc, self.mirrored(q2), self.mirrored(q1))
            doublet += d
            source = source + s
        kutta = self._kutta_columns(colloc, wakes)
        for b, column in enumerate(kutta):
            doublet[:, self.offsets[b + 1] - 1] += column
            doublet[:, self.offsets[b]] -= column
        return doublet, source, kutta

    def _kutta_columns(self, colloc: np.ndarray, wakes: list[Wake]) -> np.ndarray:
        """(B, N) the potential at every collocation point of each wake's
        Kutta panel of unit strength (and of its image): one kernel call
        for all the panels (each entry the bits of its own call)."""
        ends = [w.kutta_panel() for w in wakes]
        kq1 = np.concatenate([e[0] for e in ends])
        kq2 = np.concatenate([e[1] for e in ends])
        kutta = kernels.doublet_potential_matrix(colloc, kq1, kq2).T.copy()
        if self.wall is not None:
            kutta += kernels.doublet_potential_matrix(colloc, self.mirrored(kq2),
                                                      self.mirrored(kq1)).T
        return kutta

    def solve_system(self, matrix: np.ndarray, rhs: np.ndarray, kutta: np.ndarray) -> np.ndarray:
        """mu of A mu = rhs (:meth:`matrix`'s A and Kutta columns) by
        :func:`block_gmres` from the last solve's mu, LU where it does not
        converge (module docstring)."""
        z = np.empty(self.n)
        scale = np.empty(len(self.sizes))
        for b, n in enumerate(self.sizes):
            rows = self._block(b)
            start = int(self._starts[b])
            z[rows] = self._inverses[start:start + n * n].reshape(n, n) @ kutta[b, rows]
            scale[b] = 1.0 / (1.0 + z[rows][-1] - z[rows][0])
        guess = self._last_mu if self._last_mu is not None else None
        mu, iterations, converged = block_gmres(matrix, self._inverses, self._starts,
                                                self.offsets, z, scale, rhs, GMRES_TOL,
                                                GMRES_MAX, guess)
        self.solve_stats[0] += 1
        self.solve_stats[1] += iterations
        if not converged:
            self.solve_stats[2] += 1
            mu = np.linalg.solve(matrix, rhs)
        if self._fresh_iterations is None:
            self._fresh_iterations = iterations
        elif not all(self.rigid) and iterations > self._fresh_iterations + AGED_ITERATIONS:
            self._refresh = True
        self._last_mu = mu
        return mu

    def mirrored(self, points: np.ndarray) -> np.ndarray:
        """``points`` (..., 2) [m] mirrored across the wall y = wall."""
        out = np.array(points, dtype=float, copy=True)
        out[..., 1] = 2.0 * self.wall - out[..., 1]
        return out

    def wake_potential(self, bodies: list[BodyState], wakes: list[Wake],
                       ahead=None) -> np.ndarray:
        """(N,) every wake's free panels' potential at every body's points
        (one sum a wake, ``kernels.doublet_potential_sum``, and its
        images'): a body's own wake with the one-body branch cut
        (:func:`cut_correction`), another's with its cuts moved off the
        body radially (:func:`radial_cut_correction`, module docstring).
        The later half of the wakes summed in the worker of ``ahead``
        while this thread sums the first (:meth:`_begin_wake_potential`),
        where given; the wakes' terms added in their order either way."""
        return self._finish_wake_potential(self._begin_wake_potential(bodies, wakes, ahead))

    def _begin_wake_potential(self, bodies: list[BodyState], wakes: list[Wake], ahead):
        """(colloc, bodies, wakes, futures) for :meth:`_finish_wake_potential`:
        the later half of the wakes' terms (:meth:`_one_wake_potential`)
        started in the worker of ``ahead`` (a wake of at least
        :data:`SHARED_PANELS` panels; not where the points are so many that
        the sum would open a parallel region), futures[w] None for the
        others."""
        colloc = np.concatenate([body.colloc for body in bodies])
        futures = [None] * len(wakes)
        ahead = self._sharing(ahead)
        if ahead is not None and len(wakes) > 1 and colloc.shape[0] < _PARALLEL_FMM_TARGETS:
            for w in range(len(wakes) // 2, len(wakes)):
                if wakes[w].n_nodes - 2 >= SHARED_PANELS:
                    futures[w] = ahead.run_ahead(self._one_wake_potential, colloc, bodies, w,
                                                 wakes[w])
        return colloc, bodies, wakes, futures

    def _finish_wake_potential(self, begun) -> np.ndarray:
        """The sum begun by :meth:`_begin_wake_potential`: the wakes not
        started in the worker summed here, those started taken from it
        (or summed here where it has not begun them)."""
        colloc, bodies, wakes, futures = begun
        out = np.zeros(self.n)
        for w, wake in enumerate(wakes):
            if futures[w] is None:
                phi = self._one_wake_potential(colloc, bodies, w, wake)
            else:
                phi = self._taken(futures[w], self._one_wake_potential, colloc, bodies, w,
                                  wake)
            if phi is not None:
                out += phi
        return out

    def _one_wake_potential(self, colloc: np.ndarray, bodies: list[BodyState], w: int,
                            wake: Wake) -> np.ndarray | None:
        """(N,) wake w's free panels' potential at ``colloc`` (every body's
        points), its cuts moved (:meth:`wake_potential`); None where it
        has no free panel."""
        q1, q2, mu = wake.free_panels()
        if mu.size == 0:
            return None
        school = len(self.sizes) > 1  # one body: the one-body loop's sums, bit for bit
        phi = kernels.doublet_potential_sum(colloc, q1, q2, mu, wake.free_panel_order, school)
        if self.wall is not None:  # the images, below the wall: no cut to move
            phi += kernels.doublet_potential_sum(colloc, self.mirrored(q2),
                                                 self.mirrored(q1), mu,
                                                 wake.free_panel_order, school)
        for b, body in enumerate(bodies):
            correct = cut_correction if w == b else radial_cut_correction
            phi[self._block(b)] += correct(body.colloc, q1, q2, mu)
        return phi

    def solve(self, bodies: list[BodyState], wakes: list[Wake],
              histories: list[PotentialHistory], ahead=None) -> list[FluidSolution]:
        """Each body's surface potential, pressure and loads ((S)), the
        wakes attached to their bodies' trailing edges (``Wake.attach``).
        With ``ahead`` (the run's :class:`flexfin.fluid.rollup.SelfSumAhead`)
        its worker thread sums the later half of the wakes' potential
        (:meth:`wake_potential`) and shares the refresh of the blocks
        (:meth:`begin_matrix`), then the step's fixed vortices on
        themselves (:meth:`start_rollup`), while this thread sums the
        first half and takes the blocks' rows left."""
        begun = self._begin_wake_potential(bodies, wakes, ahead)
        self.begin_matrix(bodies, ahead)
        self._submit_rollup()
        sigma = np.concatenate([np.einsum("ij,ij->i", body.normal,
                                          body.panel_vel - self.freestream) for body in bodies])
        wake_phi = self._finish_wake_potential(begun)
        matrix, source, kutta = self.matrix(bodies, wakes)
        rhs = -(source @ sigma) - wake_phi
        mu = self.solve_system(matrix, rhs, kutta)
        out = []
        for b, body in enumerate(bodies):
            mu_b, sigma_b = mu[self._block(b)].copy(), sigma[self._block(b)].copy()
            out.append(surface_loads(body, mu_b, sigma_b, float(mu_b[-1] - mu_b[0]),
                                     histories[b].rate(mu_b), self.freestream, self.density))
        return out

    # ---- the roll-up -----------------------------------------------------
    @staticmethod
    def _fixed_vortices(wakes: list[Wake]):
        """(nodes, gamma) of every wake's vortices fixed when a step begins
        (nodes 0 .. m - 3, stacked in the wakes' order)."""
        return (np.concatenate([w.nodes[: w.n_nodes - 2] for w in wakes]),
                np.concatenate([w.node_vortices()[: w.n_nodes - 2] for w in wakes]))

    def start_rollup(self, wakes: list[Wake], ahead) -> None:
        """Have the fixed vortices' sum on themselves made in ``ahead``'s
        worker (a :class:`flexfin.fluid.rollup.SelfSumAhead`), where they
        are at least :data:`AHEAD_NODES`: noted as a step begins and
        started by the step's first :meth:`solve`, after the work it hands
        the worker (which the solve needs sooner), or at the roll-up.  The
        vortices are taken when it starts: the step's placement moves
        only each wake's last two nodes, which are not among them."""
        self._rollup_request = None
        self._trust.step(sum(w.n_nodes - 2 for w in wakes) >= SHARED_PANELS * len(wakes))
        if ahead is None or not ahead.enabled:
            return
        if sum(w.n_nodes - 2 for w in wakes) >= AHEAD_NODES:
            self._rollup_request = (wakes, ahead)

    def _submit_rollup(self) -> None:
        """Start the sum noted by :meth:`start_rollup`, if any."""
        request, self._rollup_request = self._rollup_request, None
        if request is not None:
            wakes, ahead = request
            ahead.start_sum(*self._fixed_vortices(wakes))

    def begin_rollup(self, wakes: list[Wake], ahead, core_radius: float) -> None:
        """Once the step's Kutta strengths are set (``Wake.set_kutta_strength``):
        start the sum of every wake's free nodes' vortices on themselves
        (Rankine core ``core_radius`` [m]) in the worker of ``ahead``, for
        :meth:`rollup_velocities`, where no sum of the fixed vortices was
        noted for the step (:meth:`start_rollup`: long wakes) and the
        one-pass sum is direct: ``kernels.vortex_self_velocity_twin``, the
        numbers of the main thread's ``kernels.vortex_self_sum`` bit for
        bit, while this thread records the step and sums the bodies'
        terms."""
        self._full_sum = None
        ahead = self._sharing(ahead)
        if ahead is None or sum(w.n_nodes - 2 for w in wakes) >= AHEAD_NODES:
            return
        nodes, gamma = self._free_vortices(wakes)
        if not SHARED_PANELS <= nodes.shape[0] < dispatch.SELF_FMM_NODES:
            return
        future = ahead.run_ahead(kernels.vortex_self_velocity_twin, nodes, gamma, core_radius)
        self._full_sum = (future, nodes, gamma, core_radius)

    @staticmethod
    def _free_vortices(wakes: list[Wake]):
        """(nodes, gamma) of every wake's free nodes 0 .. m - 2 and their
        vortices (``Wake.node_vortices``), stacked in the wakes' order."""
        return (np.concatenate([w.nodes[: w.n_nodes - 1] for w in wakes]),
                np.concatenate([w.node_vortices()[: w.n_nodes - 1] for w in wakes]))

    def rollup_velocities(self, bodies: list[BodyState], solutions: list[FluidSolution],
                          wakes: list[Wake], core_radius: float, ahead=None) -> list[np.ndarray]:
        """The fluid velocity [m/s] at each wake's free nodes 0 .. m - 2: the
        stream, every body's panels (exact, no core), every wake's
        vortices (Rankine core ``core_radius`` [m], each pair once), all
        wakes' nodes stacked (module docstring); the fixed vortices' sum
        on themselves from ``ahead`` where :meth:`start_rollup` started it."""
        self._submit_rollup()
        counts = [w.n_nodes - 1 for w in wakes]
        vortices = [w.node_vortices() for w in wakes]
        nodes = np.concatenate([w.nodes[:c] for w, c in zip(wakes, counts)])
        gamma = np.concatenate([v[:c] for v, c in zip(vortices, counts)])
        # the later half of the bodies' terms in the worker (after the fixed
        # vortices' sum), the first half here
        shared = (self._sharing(ahead) is not None and len(bodies) > 1
                  and nodes.shape[0] >= SHARED_PANELS)
        terms = [None] * len(bodies)
        for b in range(len(bodies) // 2 if shared else len(bodies), len(bodies)):
            terms[b] = ahead.run_ahead(self._body_terms, nodes, bodies[b], solutions[b],
                                       vortices[b][-1], 1)
        # while the worker still sums, the bodies' terms run in this thread alone
        threads = 1 if ahead is not None and (ahead.busy() or shared or (
            self._full_sum is not None and not self._full_sum[0].done())) else 2
        vel = np.empty_like(nodes)
        vel[:] = self.freestream
        for b, (body, sol, v) in enumerate(zip(bodies, solutions, vortices)):
            if terms[b] is None:
                one = self._body_terms(nodes, body, sol, v[-1], threads)
            else:
                one = self._taken(terms[b], self._body_terms, nodes, body, sol, v[-1], threads)
            for part in one:
                vel += part
        # each wake's last free node, the Kutta panel's far end (its vortex
        # from this step's solve), and the fixed ones before it
        summed = (ahead.take_sum(nodes.shape[0] - len(wakes)) if ahead is not None
                  else None)
        full, self._full_sum = self._full_sum, None
        if summed is None and full is not None and full[1].shape == nodes.shape \
                and full[3] == core_radius:
            vel += self._taken(full[0], kernels.vortex_self_velocity_twin, *full[1:])
        elif summed is None and ahead is not None and ahead.enabled and \
                self._sharing(ahead) is None and nodes.shape[0] < dispatch.SELF_FMM_NODES:
            # a step alone (WorkerTrust): the same sum in this thread alone,
            # without a parallel region whose second thread would wait
            vel += kernels.vortex_self_velocity_twin(nodes, gamma, core_radius)
        elif summed is None:
            vel += kernels.vortex_self_sum(nodes, gamma, core_radius)
        else:
            last = np.cumsum(counts) - 1
            fixed = np.ones(nodes.shape[0], dtype=bool)
            fixed[last] = False
            kept, new = nodes[fixed], nodes[last]
            vel[fixed] += summed + kernels.vortex_velocity_direct(kept, new, gamma[last],
                                                                  core_radius)
            vel[last] += (kernels.vortex_velocity_direct(new, kept, gamma[fixed], core_radius)
                          + kernels.vortex_velocity_direct(new, new, gamma[last], core_radius))
        if self.wall is not None:
            vel += kernels.vortex_velocity_sum(nodes, self.mirrored(nodes), -gamma, core_radius)
        return [vel[a:b] for a, b in pairwise(accumulate(counts, initial=0))]


    def _sharing(self, ahead):
        """``ahead`` where its worker takes a share of this step's work (it
        runs, and :attr:`_trust` has the step share), else None."""
        if ahead is None or not ahead.enabled or not self._trust.active:
            return None
        return ahead

    def _taken(self, future, fn, *args):
        """The result of ``future`` (``fn(*args)`` started in the worker),
        or ``fn(*args)`` here where the worker has not begun it (taken
        back): the same numbers, whichever thread makes them."""
        if future.cancel():
            return fn(*args)
        return future.result()

    def _body_terms(self, nodes: np.ndarray, body: BodyState, sol: FluidSolution,
                    te_vortex: float, threads: int) -> tuple[np.ndarray, ...]:
        """The velocity [m/s] at ``nodes`` of a body's source panels and its
        doublet panels' end vortices (``kernels.body_velocity_sum``, its
        trailing-edge vortex with ``te_vortex``, :func:`_body_vortices`)
        and, with a wall, of their images: one array, or two."""
        positions, body_gamma = body.nodes[:-1], _body_vortices(sol.mu, te_vortex)
        own = kernels.body_velocity_sum(nodes, positions, body.nodes[1:], sol.sigma, body_gamma,
                                        threads)
        if self.wall is None:
            return (own,)
        # the sources' images, the vortices' opposite
        return own, kernels.body_velocity_sum(nodes, self.mirrored(positions),
                                              self.mirrored(body.nodes[1:]), sol.sigma,
                                              -body_gamma, threads)


def _refresh_rows(colloc, q1, q2, group, doublet, source, share: RowShare) -> None:
    """The rows of a refresh of the blocks (:meth:`PanelSystem.begin_matrix`)
    that ``share`` still holds, a claim at a time, until none is left; the
    count made here."""
    made = 0
    while (rows := share.claim()) is not None:
        try:
            kernels.update_panel_potential_rows(colloc, q1, q2, group, doublet, source, *rows)
        except BaseException as error:
            share.fail(error)
            raise
        share.finish(rows)
        made += rows[1] - rows[0]
    return made


def _body_vortices(mu: np.ndarray, te_vortex: float) -> np.ndarray:
    """The vortices equivalent to a body's doublet panels
    (:meth:`PanelMethod.body_vortices`, the same arithmetic): node k
    carries mu_(k-1) - mu_k, the trailing-edge node mu_(N-1) - mu_0 plus
    ``te_vortex``, the Kutta panel's vortex there (its wake's last
    node's, ``Wake.node_vortices``)."""
    gamma = np.empty(mu.size)
    gamma[0] = mu[-1] - mu[0] + te_vortex
    gamma[1:] = mu[:-1] - mu[1:]
    return gamma
