"""Which summation each sum of the solver takes, by its size: the exact
sums (direct, or the cluster tree summed to rounding) for small calls, the
fast multipole method (``fmm``, error bound ``FMM_TOL``) for large ones.

The switches were measured on real wakes (the rigid baseline at 800 steps
per cycle, the newest M nodes; ``benchmarks/bench_wake.py --wake``), where
the two methods cost the same; docs/kernel_timings.md, "Wake sums".
They are read at each call, so a test or a benchmark may move them.

The sums of a wake take an ``order`` of its vortices or panels (a k-d
order, ``fmm.kd_order``, made once a step by the wake:
``Wake.free_node_order``), or a function that makes it (called only when
the sum takes the FMM: a default-resolution run, whose sums stay exact,
makes none): the FMM then skips ordering them itself (a tenth of the
roll-up's call at 6400 nodes).  The exact sums ignore it.  An FMM call
that walks in one thread (``fmm.serial_fmm``: under 2,000 targets, as a
body's collocation points at every default size) takes the FMM's
``*_serial`` kernels (``fmm`` chooses by size): the same numbers, and a
cold run compiles no parallel walk.
The roll-up's two sums (the body's terms and the wake's own) come together
from ``rollup_sums``, which runs them in two shares, one per thread
(``two_threads``), once the wake takes the FMM; the frozen wake's potential and gradient from
``doublet_potential_gradient_sum``, in one FMM pass.  A run's roll-up
takes the wake's own sum from ``vortex_self_sum_serial`` instead, in a
second Python thread while the step's solve runs (``flexfin.fluid.rollup``),
and the body's terms from ``body_velocity_sum``.
"""

from __future__ import annotations

import numpy as np

from flexfin.kernels import compile_ahead, fmm, fmm_self
from flexfin.kernels.fmm_expansions import FMM_TOL
from flexfin.kernels.panels import (
    _PARALLEL_VORTEX_PAIRS,
    update_panel_potential_rows,
    update_panel_potentials,
)
from flexfin.kernels.tree import (
    _walk_tree_serial,
    body_velocity_near_tree,
    body_velocity_tree,
    doublet_potential_tree,
    doublet_potential_tree_vectorized,
    source_velocity_tree,
)
from flexfin.kernels.vortices import (
    vortex_self_velocity,
    vortex_self_velocity_serial,
    vortex_velocity_direct,
)

# The roll-up (a wake on itself) takes the FMM from this many nodes (on
# the real wake, FMM / pairs-once direct: 1.33 at M = 1000, 0.88 at 2000).
SELF_FMM_NODES = 2000
# Other vortex sums from this many (target, vortex) pairs (the body's
# doublets on the wake, the wake's gradient on the body; 700 body vortices:
# FMM / direct 0.92 at M = 500, 0.69 at 1000).
VORTEX_FMM_PAIRS = 500_000
# The wake's potential on the body from this many (target, panel) pairs
# (700 collocation points: FMM / tree 0.57 at M = 500; 150 points, the
# potential and gradient of a coupled step: FMM / exact 0.53 at M = 500,
# 0.72 at 1500).  Set above a 10-cycle run at the examples' resolution
# (150 panels, 150 steps a cycle: 225,000 pairs at its end), which thus
# stays exact and compiles no FMM: that run's last cycle costs ~0.2 ms a
# step more, where the FMM's compile is 5-11 s of a first run's CPU.
DOUBLET_FMM_PAIRS = 250_000
# The body's sources on the wake: the tree stays (its cost grows as M^0.3
# on real wakes, and the FMM's per-target ordering and evaluation made it
# the slower from ~5000 nodes: 1.11 at M = 6400).  The FMM is kept
# callable (``fmm.source_velocity_fmm``) and tested.
SOURCE_FMM_PAIRS = 10**18
# The body's terms on the wake (body_velocity_sum) truncate each cluster's
# series where its error bound falls under this fraction of the terms'
# sizes (the tree's own default, 1e-16, sums to rounding: 55 terms at the
# acceptance limit against 35 here; the 700-panel body on a 6400-node wake
# 1.48 -> 1.14 ms in two threads, largest change 4e-13 of the largest
# velocity; docs/performance.md, "Design decisions and their measured reasons").
BODY_SERIES_TOL = 1.0e-10


# Matrices of fewer entries than this refresh their blocks in the calling
# thread alone (the same numbers, row by row): measured, two bodies of 150
# panels on 2 cores at load ~5, 0.58 ms serial against 0.65 ms in two
# threads called in a loop, and 1.6 ms a call within a run, where the
# threads sleep between calls and wait for a busy core.  A run below it
# never compiles the parallel refresh (a first run's compile the shorter).
SERIAL_POTENTIAL_ENTRIES = 250_000


def refresh_panel_potentials(targets, q1, q2, group, doublet, source):
    """Refresh, in place, the entries of the (n, n) matrices ``doublet``
    and ``source`` between targets and panels of different rigid groups
    (:func:`panels.update_panel_potentials`, whose rows are the same bits):
    in the calling thread below ``SERIAL_POTENTIAL_ENTRIES`` entries, in
    numba's threads from there on."""
    n = targets.shape[0]
    if n * q1.shape[0] < SERIAL_POTENTIAL_ENTRIES:
        update_panel_potential_rows(targets, q1, q2, group, doublet, source, 0, n)
    else:
        update_panel_potentials(targets, q1, q2, group, doublet, source)


def _order_of(order):
    """The k-d order an FMM call takes: ``order`` itself, or what it makes
    when it is a function (the wake's, made at the step's first FMM sum)."""
    return order() if callable(order) else order


def _panel_order_of(q1, q2, order):
    """The k-d order of panels an FMM call takes: :func:`_order_of` where
    one is given, else the panels' own (:func:`fmm.panel_order`, as the
    FMM's entry points without an order make it)."""
    return fmm.panel_order(q1, q2) if order is None else _order_of(order)


def vortex_velocity_sum(targets, positions, gamma, core_radius, order=None):
    """(P, 2) velocity [m/s] induced at each target by point vortices of
    circulation ``gamma`` [m^2/s] at ``positions``, each with a Rankine core
    of radius ``core_radius`` [m] (solid-body rotation inside the core):
    :func:`vortex_velocity_direct` up to ``VORTEX_FMM_PAIRS`` (target,
    vortex) pairs, the FMM (:func:`fmm.vortex_velocity_fmm`) beyond, with
    the vortices in ``order`` where one is given."""
    if targets.shape[0] * positions.shape[0] >= VORTEX_FMM_PAIRS:
        order = fmm.kd_order(positions) if order is None else _order_of(order)
        return fmm.vortex_velocity_fmm_in_order(targets, positions, gamma, core_radius,
                                                FMM_TOL, order)
    compile_ahead.wait_for(vortex_velocity_direct)
    return vortex_velocity_direct(targets, positions, gamma, core_radius)


def vortex_self_sum(positions, gamma, core_radius, order=None):
    """(M, 2) velocity [m/s] at each of M vortices (Rankine core of radius
    ``core_radius`` [m]) induced by all of them: a wake's roll-up.
    :func:`vortex_self_velocity` (each pair once) below ``SELF_FMM_NODES``
    vortices, the FMM (:func:`fmm_self.vortex_self_fmm`) from there on, with
    the vortices in ``order`` where one is given."""
    n = positions.shape[0]
    if n >= SELF_FMM_NODES:
        if order is None:
            return fmm_self.vortex_self_fmm(positions, gamma, core_radius, FMM_TOL)
        return fmm_self.vortex_self_fmm_in_order(positions, gamma, core_radius, FMM_TOL,
                                            _order_of(order))
    if n * n < 2 * _PARALLEL_VORTEX_PAIRS:
        # what the parallel kernel does below this size (the same bits), so
        # that a run of short wakes never compiles it
        return vortex_self_velocity_serial(positions, gamma, core_radius)
    return vortex_self_velocity(positions, gamma, core_radius)


def vortex_self_sum_serial(positions, gamma, core_radius):
    """:func:`vortex_self_sum` in the calling thread alone, the kernels
    without the GIL: the pairs-once direct sum below ``SELF_FMM_NODES``
    vortices, the FMM (its own k-d order) from there on, neither with a
    parallel region.  For the roll-up's sum that a second Python thread
    runs while the solver works (``flexfin.fluid.rollup``)."""
    if positions.shape[0] >= SELF_FMM_NODES:
        return fmm_self.vortex_self_fmm_serial(positions, gamma, core_radius, FMM_TOL)
    return vortex_self_velocity_serial(positions, gamma, core_radius)


def doublet_potential_sum(targets, q1, q2, mu, order=None, vectorized=False):
    """(P,) potential at each target of doublet panels of strengths ``mu``
    [m^2/s]: the wake-on-body term of the Dirichlet condition, once per
    step.  The cluster tree (:func:`tree.doublet_potential_tree`, summed
    to rounding; with ``vectorized`` :func:`tree.doublet_potential_tree_vectorized`,
    its leaves' angles by the branchless arctangent, within rounding of
    it) below ``DOUBLET_FMM_PAIRS`` pairs, the FMM beyond (the panels in
    ``order`` where one is given)."""
    if targets.shape[0] * q1.shape[0] >= DOUBLET_FMM_PAIRS:
        compile_ahead.wait_for(fmm.doublet_potential_fmm_in_order_serial)
        return fmm.doublet_potential_fmm_in_order(targets, q1, q2, mu, FMM_TOL,
                                                  _panel_order_of(q1, q2, order))
    if vectorized:
        return doublet_potential_tree_vectorized(targets, q1, q2, mu)
    compile_ahead.wait_for(doublet_potential_tree)
    return doublet_potential_tree(targets, q1, q2, mu)


def doublet_potential_gradient_sum(targets, q1, q2, mu, order=None):
    """((P,) potential, (P, 2) its gradient [m/s]) at each target of doublet
    panels of strengths ``mu`` [m^2/s] (the gradient: the panels' end
    vortices, +mu_j at q2_j and -mu_j at q1_j, no core): the frozen wake of
    a coupled step.  Below ``DOUBLET_FMM_PAIRS`` pairs the cluster tree and
    the direct vortex sum (exact), beyond one FMM pass for both
    (:func:`fmm.doublet_potential_gradient_fmm`, the panels in ``order``
    where one is given)."""
    if targets.shape[0] * q1.shape[0] >= DOUBLET_FMM_PAIRS:
        compile_ahead.wait_for(fmm.doublet_potential_gradient_fmm_in_order_serial)
        return fmm.doublet_potential_gradient_fmm_in_order(targets, q1, q2, mu, FMM_TOL,
                                                           _panel_order_of(q1, q2, order))
    ends = np.concatenate([q2, q1])
    compile_ahead.wait_for(doublet_potential_tree)
    compile_ahead.wait_for(vortex_velocity_direct)
    return (doublet_potential_tree(targets, q1, q2, mu),
            vortex_velocity_direct(targets, ends, np.concatenate([mu, -mu]), 0.0))


def source_velocity_sum(targets, q1, q2, sigma):
    """(P, 2) velocity [m/s] induced at each target by source panels of
    strengths ``sigma`` [m/s]: the cluster tree
    (:func:`tree.source_velocity_tree`, summed to rounding) below
    ``SOURCE_FMM_PAIRS`` pairs, the FMM beyond."""
    if targets.shape[0] * q1.shape[0] >= SOURCE_FMM_PAIRS:
        return fmm.source_velocity_fmm(targets, q1, q2, sigma, FMM_TOL)
    return source_velocity_tree(targets, q1, q2, sigma)


def rollup_sums(positions, gamma, core_radius, order, q1, q2, sigma, body_gamma):
    """((M, 2) the body's velocity, (M, 2) the wake's own velocity) [m/s]
    at the wake's M vortices ``positions`` (circulation ``gamma``, Rankine
    core ``core_radius``, k-d ``order``): :func:`body_velocity_sum` of the
    body's source panels (q1, q2, ``sigma``) and end vortices
    ``body_gamma``, and :func:`vortex_self_sum`.  From ``SELF_FMM_NODES``
    both in two shares (:func:`fmm_self.rollup_velocity_fmm_in_order`,
    the same numbers, two threads shared by the two sums), else apart."""
    if positions.shape[0] >= SELF_FMM_NODES and q1.shape[0] > 0:
        wake, body = fmm_self.rollup_velocity_fmm_in_order(positions, gamma, core_radius,
                                                           FMM_TOL,
                                                      _order_of(order), q1, q2, sigma,
                                                      body_gamma, BODY_SERIES_TOL)
        return body, wake
    return (body_velocity_sum(positions, q1, q2, sigma, body_gamma),
            vortex_self_sum(positions, gamma, core_radius, order))


def body_velocity_sum(targets, q1, q2, sigma, gamma, threads=2):
    """(P, 2) velocity [m/s] at each target of a body's source panels
    (strengths ``sigma`` [m/s]) and its doublet panels' end vortices
    (``gamma`` [m^2/s] at ``q1``, no core): the roll-up's body terms, in
    one walk of the body's cluster tree (:func:`tree.body_velocity_tree`,
    its series truncated at ``BODY_SERIES_TOL``) at every size.  It
    replaced the source tree plus a separate vortex sum (from 500,000
    pairs the FMM, whose target ordering and tree were a second pass over
    the wake): the body is compact, its tree small, and the vortices ride
    on the source series for nothing (docs/performance.md, "Design
    decisions and their measured reasons").  ``threads`` < 2 keeps it in the calling
    thread (the same numbers)."""
    compile_ahead.wait_for(_walk_tree_serial)
    return body_velocity_tree(targets, q1, q2, sigma, gamma, BODY_SERIES_TOL, threads)


def body_velocity_near_sum(targets, q1, q2, sigma, gamma, threads=2):
    """:func:`body_velocity_sum` for targets that crowd the body (the
    leading-edge and trailing-edge vortices of a foil that sheds from its
    leading edge, ``simulation.lesp_step.convect``): the tree's leaves are
    taken by their series too where a target is far from them, and each
    far cluster by the terms ``BODY_SERIES_TOL`` needs at that target
    (:func:`tree.body_velocity_near_tree`; the sum within that bound of
    :func:`body_velocity_sum`'s).  Measured on the ramp-hold's wakes (200
    panels, one thread): 0.11 against 0.25 ms at 109 leading-edge and 283
    trailing-edge vortices, 0.19 against 0.49 ms at 139 and 461, the
    largest change 2e-12 of the largest velocity."""
    return body_velocity_near_tree(targets, q1, q2, sigma, gamma, BODY_SERIES_TOL, threads)
