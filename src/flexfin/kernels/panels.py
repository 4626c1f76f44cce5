"""Single constant-strength panels and the influence matrices of the body
(conventions and formulas: the package docstring)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

TWO_PI = 2.0 * math.pi
# Multiplying by 1 / (2 pi) instead of dividing: a division is several
# times slower than a product, and the two differ by at most one rounding.
_INV_TWO_PI = 1.0 / TWO_PI
# A panel subtending an angle with |tan| <= this is "far" from the target:
# its angle by the arctangent's series (_far_angle), not atan2.
_FAR_TAN = 1.0 / 16.0
# Squared distance under which a target is taken to sit on a panel end point:
# the logarithm there is integrable but infinite, so it is floored.
_TINY_R2 = 1e-300

# Calls with fewer (target, panel) pairs than this run serially: waking the
# threads costs more than the work (and far more on a loaded machine).
_PARALLEL_PAIRS = 4096
# The same for (target, vortex) pairs, each some 20 times cheaper.
_PARALLEL_VORTEX_PAIRS = 65536


@njit(cache=True, inline="always", error_model="numpy")
def _panel_angle(cross, dot):
    """The angle subtended by a panel, atan2(cross, dot), with r1, r2 its
    end points seen from the target, cross = r1 x r2, dot = r1 . r2.

    Most panels of an influence matrix are far from the target (|tan| <=
    1/16, a distance over ~16 panel lengths): there

        atan t = t (1 - t^2/3 + t^4/5 - ... + t^12/13) + O(t^15),

    whose remainder t^15/15 is below 2e-19 |t| at |t| = 1/16 (under the
    rounding of the result): the same value to rounding (measured 3.5e-16
    relative at most), a third of the cost of atan2 (a library call the
    loop cannot keep in registers)."""
    if _is_far(cross, dot):
        return _far_angle(cross / dot)
    return math.atan2(cross, dot)


@njit(cache=True, inline="always", error_model="numpy")
def _is_far(cross, dot):
    """Whether a panel with these cross and dot products of its end points'
    offsets subtends |tan| <= _FAR_TAN (the series' range)."""
    return dot > 0.0 and abs(cross) <= _FAR_TAN * dot


@njit(cache=True, inline="always", error_model="numpy")
def _far_angle(t):
    """atan t by its series to t^13 (:func:`_panel_angle`), for |t| <= _FAR_TAN."""
    z = -t * t
    p = 1.0 / 11.0 + z * (1.0 / 13.0)
    p = 1.0 / 9.0 + z * p
    p = 1.0 / 7.0 + z * p
    p = 1.0 / 5.0 + z * p
    p = 1.0 / 3.0 + z * p
    return t + t * z * p


# _atan2: atan(t) = t P(t^2) on |t| <= tan(pi/8), P the Chebyshev series
# of atan(sqrt z) / sqrt z on [0, tan^2(pi/8)] cut after z^11 (the terms
# left out below 1.3e-18 of it), in powers of z.
_ATAN_P = (1.0, -0.33333333333333126, 0.19999999999942342, -0.14285714279381564,
           0.11111110751018727, -0.09090896974391927, 0.07692048125814824,
           -0.06662982166188505, 0.05847090096609891, -0.05036020352571325,
           0.03798774160996722, -0.017829184144146377)
_TAN_PI_8 = 0.41421356237309503


@njit(cache=True, inline="always", error_model="numpy")
def _atan2(y, x):
    """atan2(y, x) in [-pi, pi] to within a few units in the last place,
    without branches (the loops that call it vectorize, where the
    library's atan2 is a call a loop cannot keep in registers): the ratio
    t = min / max of |x|, |y| taken to |t| <= tan(pi/8) by
    atan t = pi/4 + atan((t - 1) / (t + 1)), the polynomial _ATAN_P
    there, and the octant's reflections."""
    ax = abs(x)
    ay = abs(y)
    lo = min(ax, ay)
    hi = max(ax, ay)
    big = lo > _TAN_PI_8 * hi
    top = lo - hi if big else lo
    bottom = lo + hi if big else hi
    t = top / bottom if bottom > 0.0 else 0.0
    z = t * t
    c = _ATAN_P
    poly = c[11]
    poly = poly * z + c[10]
    poly = poly * z + c[9]
    poly = poly * z + c[8]
    poly = poly * z + c[7]
    poly = poly * z + c[6]
    poly = poly * z + c[5]
    poly = poly * z + c[4]
    poly = poly * z + c[3]
    poly = poly * z + c[2]
    poly = poly * z + c[1]
    poly = poly * z + c[0]
    r = t * poly
    r = 0.25 * math.pi + r if big else r
    r = 0.5 * math.pi - r if ay > ax else r
    r = math.pi - r if x < 0.0 else r
    return math.copysign(r, y)


@njit(cache=True, inline="always", error_model="numpy")
def _subtended_angle(px, py, ax, ay, bx, by):
    """The angle the panel from (ax, ay) to (bx, by) subtends at (px, py),
    atan2(r1 x r2, r1 . r2) (:func:`_panel_angle`: the series where the
    panel is far)."""
    r1x = ax - px
    r1y = ay - py
    r2x = bx - px
    r2y = by - py
    return _panel_angle(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)


@njit(cache=True, inline="always", error_model="numpy")
def _source_terms(px, py, ax, ay, bx, by):
    """(u_t, u_n) of a unit source panel from (ax, ay) to (bx, by) at (px,
    py), times 2 pi, in the panel's frame: ln(r1 / r2) and the subtended
    angle (the velocity is u_t t + u_n n)."""
    r1sq = max((ax - px) ** 2 + (ay - py) ** 2, _TINY_R2)
    r2sq = max((bx - px) ** 2 + (by - py) ** 2, _TINY_R2)
    return 0.5 * math.log(r1sq / r2sq), _subtended_angle(px, py, ax, ay, bx, by)


@njit(cache=True, nogil=True, error_model="numpy")
def _panel_frames(q1, q2):
    """Length and unit tangent of each panel: (K,), (K,), (K,)."""
    n_p = q1.shape[0]
    length = np.empty(n_p)
    tx = np.empty(n_p)
    ty = np.empty(n_p)
    for j in range(n_p):
        dx = q2[j, 0] - q1[j, 0]
        dy = q2[j, 1] - q1[j, 1]
        length[j] = math.sqrt(dx * dx + dy * dy)
        tx[j] = dx / length[j]
        ty[j] = dy / length[j]
    return length, tx, ty


@njit(cache=True, nogil=True, error_model="numpy")
def _potential_row(px, py, q1, q2, length, tx, ty, chained, group, own_group, doublet, source):
    """Row of panel_potential_matrices for the target (px, py).  Panels with
    ``group[j] == own_group >= 0`` are skipped (their entries are kept)."""
    log_r2sq = 0.0
    previous_done = False
    for j in range(q1.shape[0]):
        if own_group >= 0 and group[j] == own_group:
            previous_done = False
            continue
        ax = q1[j, 0]
        ay = q1[j, 1]
        bx = q2[j, 0]
        by = q2[j, 1]
        r1x = ax - px
        r1y = ay - py
        r2x = bx - px
        r2y = by - py
        theta = _panel_angle(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)
        if chained[j] and previous_done:
            log_r1sq = log_r2sq  # the same node as panel j - 1's second end
        else:
            log_r1sq = math.log(max(r1x * r1x + r1y * r1y, _TINY_R2))
        log_r2sq = math.log(max(r2x * r2x + r2y * r2y, _TINY_R2))
        previous_done = True
        u1 = tx[j] * r1x + ty[j] * r1y
        u2 = tx[j] * r2x + ty[j] * r2y
        y = -ty[j] * (px - ax) + tx[j] * (py - ay)
        doublet[j] = theta * _INV_TWO_PI
        source[j] = (0.5 * u2 * log_r2sq - 0.5 * u1 * log_r1sq - length[j] + y * theta) * _INV_TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _chained(q1, q2):
    """True where panel j starts at the end point of panel j - 1."""
    n_p = q1.shape[0]
    chained = np.empty(n_p, dtype=np.bool_)
    for j in range(n_p):
        chained[j] = j > 0 and q1[j, 0] == q2[j - 1, 0] and q1[j, 1] == q2[j - 1, 1]
    return chained


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def panel_potential_matrices(targets, q1, q2):
    """Doublet and source potential influence of every panel on every target.

    Parameters
    ----------
    targets : (P, 2) points [m]; q1, q2 : (K, 2) panel end points [m].

    Returns
    -------
    doublet, source : (P, K) arrays; ``doublet[i, j]`` is the potential at
    target i of panel j with unit doublet strength [-], ``source[i, j]`` with
    unit source strength [m].
    """
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    doublet = np.empty((n_t, n_p))
    source = np.empty((n_t, n_p))
    length, tx, ty = _panel_frames(q1, q2)
    chained = _chained(q1, q2)
    no_group = np.full(n_p, -1, dtype=np.int64)
    if n_t * n_p < _PARALLEL_PAIRS:
        for i in range(n_t):
            _potential_row(targets[i, 0], targets[i, 1], q1, q2, length, tx, ty, chained,
                           no_group, -1, doublet[i], source[i])
    else:
        for i in prange(n_t):
            _potential_row(targets[i, 0], targets[i, 1], q1, q2, length, tx, ty, chained,
                           no_group, -1, doublet[i], source[i])
    return doublet, source


@njit(cache=True, parallel=True, nogil=True, error_model="numpy")
def update_panel_potentials(targets, q1, q2, group, doublet, source):
    """Refresh, in place, the entries of :func:`panel_potential_matrices`
    between targets and panels of *different* rigid groups; ``group[i] < 0``
    marks a panel (and its collocation point) whose entries are always
    refreshed.  Entries within one group are invariant under that group's
    rigid motion and are left as they are.

    The panels are taken as runs of one group (contiguous indices); a run
    whose panels chain end to end (a body's) is summed by
    :func:`_potential_run`, in loops without branches or library calls
    that the compiler turns into vector instructions (the same formulas;
    the logarithm :func:`_log_inplace` within 2.2e-16 of libm's), any other
    run panel by panel as :func:`panel_potential_matrices` does."""
    length, tx, ty = _panel_frames(q1, q2)
    starts, stops, run_group, run_chained = _group_runs(group, _chained(q1, q2))
    n_t = targets.shape[0]
    n_chunks = min(_UPDATE_CHUNKS, n_t)
    for c in prange(n_chunks):
        _update_rows(targets, q1, q2, length, tx, ty, starts, stops, run_group, run_chained,
                     group, doublet, source, c * n_t // n_chunks, (c + 1) * n_t // n_chunks)


@njit(cache=True, nogil=True, error_model="numpy")
def update_panel_potential_rows(targets, q1, q2, group, doublet, source, i0, i1):
    """:func:`update_panel_potentials` for the rows (targets) i0 <= i < i1
    alone, in the calling thread: each row's entries the same bits as
    there (the same per-row loops), so that two threads may share the rows
    in any way (``fluid.PanelMethod.update_block_rows``)."""
    length, tx, ty = _panel_frames(q1, q2)
    starts, stops, run_group, run_chained = _group_runs(group, _chained(q1, q2))
    _update_rows(targets, q1, q2, length, tx, ty, starts, stops, run_group, run_chained,
                 group, doublet, source, i0, i1)


@njit(cache=True, nogil=True, error_model="numpy")
def _update_rows(targets, q1, q2, length, tx, ty, starts, stops, run_group, run_chained, group,
                 doublet, source, i0, i1):
    """Rows i0 <= i < i1 of :func:`update_panel_potentials` (its runs of
    panels given), with work arrays of their own."""
    n_p = q1.shape[0]
    nx, ny = _run_nodes(q1, q2, starts, stops)
    lg = np.empty(n_p + 1)
    work = np.empty(n_p + 1, dtype=np.int64)
    for i in range(i0, i1):
        own = group[i]
        px = targets[i, 0]
        py = targets[i, 1]
        for r in range(starts.shape[0]):
            if own >= 0 and run_group[r] == own:
                continue
            if run_chained[r]:
                _potential_run(px, py, nx, ny, starts[r] + r, length, tx, ty, starts[r],
                               stops[r], lg, work, doublet[i], source[i])
            else:
                _potential_span(px, py, q1, q2, length, tx, ty, starts[r], stops[r],
                                doublet[i], source[i])


# update_panel_potentials' rows in this many chunks (each a thread's share,
# with its own work arrays).
_UPDATE_CHUNKS = 8


@njit(cache=True, nogil=True, error_model="numpy")
def mark_unmoved_panels(q1, q2, old1, old2, group, still):
    """Set ``group[j] = still`` for every panel j whose end points (q1, q2)
    equal (old1, old2) (a panel that has not moved), in place; whether
    any entry between targets and panels of different groups is left to
    refresh (:func:`update_panel_potential_rows`): a group below zero, or
    two groups."""
    n_p = group.shape[0]
    for j in range(n_p):
        if q1[j, 0] == old1[j, 0] and q1[j, 1] == old1[j, 1] and \
                q2[j, 0] == old2[j, 0] and q2[j, 1] == old2[j, 1]:
            group[j] = still
    for j in range(n_p):
        if group[j] < 0 or group[j] != group[0]:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def _group_runs(group, chained):
    """(starts, stops, group, chained) of the maximal runs of panels of one
    group value; a run is chained when each of its panels starts at the
    end point of the one before."""
    n_p = group.shape[0]
    starts = np.empty(n_p, dtype=np.int64)
    stops = np.empty(n_p, dtype=np.int64)
    groups = np.empty(n_p, dtype=np.int64)
    linked = np.empty(n_p, dtype=np.bool_)
    n = 0
    for j in range(n_p):
        if j == 0 or group[j] != group[j - 1]:
            starts[n] = j
            groups[n] = group[j]
            linked[n] = True
            n += 1
        elif not chained[j]:
            linked[n - 1] = False
        stops[n - 1] = j + 1
    return starts[:n], stops[:n], groups[:n], linked[:n]


@njit(cache=True, nogil=True, error_model="numpy")
def _potential_span(px, py, q1, q2, length, tx, ty, j0, j1, doublet, source):
    """Entries of panels j0 .. j1 - 1 for the target (px, py), panel by
    panel (each end's logarithm of its own): :func:`_potential_row`'s sums."""
    for j in range(j0, j1):
        r1x = q1[j, 0] - px
        r1y = q1[j, 1] - py
        r2x = q2[j, 0] - px
        r2y = q2[j, 1] - py
        theta = _panel_angle(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y)
        log_r1sq = math.log(max(r1x * r1x + r1y * r1y, _TINY_R2))
        log_r2sq = math.log(max(r2x * r2x + r2y * r2y, _TINY_R2))
        u1 = tx[j] * r1x + ty[j] * r1y
        u2 = tx[j] * r2x + ty[j] * r2y
        y = ty[j] * r1x - tx[j] * r1y
        doublet[j] = theta * _INV_TWO_PI
        source[j] = (0.5 * u2 * log_r2sq - 0.5 * u1 * log_r1sq - length[j] + y * theta) * _INV_TWO_PI


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _potential_run(px, py, nx, ny, o, length, tx, ty, j0, j1, lg, work, doublet, source):
    """Entries of the chained panels j0 .. j1 - 1 (panel j from node j to
    node j + 1 of the run) for the target (px, py), the formulas of
    :func:`_potential_row` in passes that vectorize: the nodes' log r^2
    (one per node, shared by the two panels that meet there), every
    panel's entries with the angle from the arctangent's series
    (:func:`_panel_angle`'s far branch), counting the panels that are not
    far, then atan2 for those few, where there are any.  The run's nodes
    are (nx, ny)[o .. o + j1 - j0], contiguous (:func:`_run_nodes`).  The
    loops index views of the run from 0: an index the compiler cannot
    prove non-negative takes numpy's wrap-around of negative indices, a
    select at every access that keeps the loop from vectorizing (twice
    the time).  ``lg``, ``work``: work arrays of at least j1 - j0 + 1
    entries."""
    n = j1 - j0
    xs = nx[o:o + n + 1]
    ys = ny[o:o + n + 1]
    lt = length[j0:j1]
    ux = tx[j0:j1]
    uy = ty[j0:j1]
    dj = doublet[j0:j1]
    sj = source[j0:j1]
    for k in range(n + 1):
        rx = xs[k] - px
        ry = ys[k] - py
        lg[k] = max(rx * rx + ry * ry, _TINY_R2)
    _log_inplace(lg, work, n + 1)
    near = 0
    for k in range(n):
        r1x = xs[k] - px
        r1y = ys[k] - py
        r2x = xs[k + 1] - px
        r2y = ys[k + 1] - py
        cross = r1x * r2y - r1y * r2x
        dot = r1x * r2x + r1y * r2y
        theta = _far_angle(cross / dot)
        near += 0 if _is_far(cross, dot) else 1
        u1 = ux[k] * r1x + uy[k] * r1y
        u2 = ux[k] * r2x + uy[k] * r2y
        y = uy[k] * r1x - ux[k] * r1y
        dj[k] = theta * _INV_TWO_PI
        sj[k] = (0.5 * u2 * lg[k + 1] - 0.5 * u1 * lg[k] - lt[k] + y * theta) * _INV_TWO_PI
    if near == 0:
        return
    for k in range(n):
        r1x = xs[k] - px
        r1y = ys[k] - py
        r2x = xs[k + 1] - px
        r2y = ys[k + 1] - py
        cross = r1x * r2y - r1y * r2x
        dot = r1x * r2x + r1y * r2y
        if not _is_far(cross, dot):
            theta = math.atan2(cross, dot)
            u1 = ux[k] * r1x + uy[k] * r1y
            u2 = ux[k] * r2x + uy[k] * r2y
            y = uy[k] * r1x - ux[k] * r1y
            dj[k] = theta * _INV_TWO_PI
            sj[k] = (0.5 * u2 * lg[k + 1] - 0.5 * u1 * lg[k] - lt[k] + y * theta) * _INV_TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def _run_nodes(q1, q2, starts, stops):
    """(nx, ny) every run's nodes, contiguous: run r's panels' first ends
    and its last panel's second end at starts[r] + r .. stops[r] + r."""
    n_p = q1.shape[0]
    nx = np.empty(n_p + starts.shape[0])
    ny = np.empty(n_p + starts.shape[0])
    for r in range(starts.shape[0]):
        for j in range(starts[r], stops[r]):
            nx[j + r] = q1[j, 0]
            ny[j + r] = q1[j, 1]
        nx[stops[r] + r] = q2[stops[r] - 1, 0]
        ny[stops[r] + r] = q2[stops[r] - 1, 1]
    return nx, ny


# ln 2 in two parts (the first with trailing zero bits, so that e * _LN2_HI
# is exact for every binary exponent e of a double).
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_SQRT2 = 1.4142135623730951


@njit(cache=True, nogil=True, error_model="numpy")
def _log_inplace(x, work, n):
    """x[:n] = ln x[:n] for positive, normal doubles (the callers floor at
    _TINY_R2), in loops of arithmetic alone (no library call: they become
    vector instructions).  x = 2^e m, m in [1, 2) from the bits; with m
    halved (e + 1) above sqrt 2, s = (m - 1)/(m + 1), |s| <= 0.172, and

        ln m = 2 atanh s = 2 (s + s^3/3 + ... + s^19/19) + O(s^21),

    the remainder under 1e-17 |ln m|; ln x = e ln 2 + ln m with ln 2 in
    two parts.  Within 2.2e-16 relative of libm's log (tests/unit/test_kernels_loops.py)."""
    bits = x[:n].view(np.int64)
    mant = x[:n]
    for k in range(n):
        b = bits[k]
        work[k] = (b >> 52) - 1023
        bits[k] = (b & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000
    for k in range(n):
        m = mant[k]
        big = m > _SQRT2
        m = 0.5 * m if big else m
        e = work[k] + (1.0 if big else 0.0)
        s = (m - 1.0) / (m + 1.0)
        z = s * s
        p = 2.0 / 19.0
        p = 2.0 / 17.0 + z * p
        p = 2.0 / 15.0 + z * p
        p = 2.0 / 13.0 + z * p
        p = 2.0 / 11.0 + z * p
        p = 2.0 / 9.0 + z * p
        p = 2.0 / 7.0 + z * p
        p = 2.0 / 5.0 + z * p
        p = 2.0 / 3.0 + z * p
        mant[k] = e * _LN2_HI + (2.0 * s + (s * z * p + e * _LN2_LO))


@njit(cache=True, nogil=True, error_model="numpy")
def _doublet_row(px, py, q1, q2, out):
    """One row of doublet influences, the same bits as the doublet half of
    :func:`_potential_row`."""
    for j in range(q1.shape[0]):
        r1x = q1[j, 0] - px
        r1y = q1[j, 1] - py
        r2x = q2[j, 0] - px
        r2y = q2[j, 1] - py
        out[j] = _panel_angle(r1x * r2y - r1y * r2x, r1x * r2x + r1y * r2y) * _INV_TWO_PI


@njit(cache=True, nogil=True, error_model="numpy")
def doublet_potential_matrix(targets, q1, q2):
    """(P, K) potential at each target of each unit-strength doublet panel.

    Serial: the solver calls it for the Kutta panel alone (P x 1), where
    threads cost more than they save (and a parallel kernel costs extra
    seconds of JIT on a fresh install)."""
    n_t = targets.shape[0]
    n_p = q1.shape[0]
    out = np.empty((n_t, n_p))
    for i in range(n_t):
        _doublet_row(targets[i, 0], targets[i, 1], q1, q2, out[i])
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def panels_across_loop(q1, q2, mu, loop):
    """(C,) indices of the panels (q1, q2) (M, 2) of nonzero strength ``mu``
    and not parallel to x whose segment meets the closed polygon ``loop``
    (K, 2) (:func:`_panels_meeting`; the one-body cut's search)."""
    return _panels_meeting(q1, q2, mu, loop, True)


@njit(cache=True, nogil=True, error_model="numpy")
def panels_meeting_loop(q1, q2, mu, loop):
    """(C,) indices of the panels (q1, q2) (M, 2) of nonzero strength ``mu``
    whose segment meets the closed polygon ``loop`` (K, 2), of any
    direction (:func:`_panels_meeting`; the radial cut's search,
    ``fluid.fence.radial_cut_correction``)."""
    return _panels_meeting(q1, q2, mu, loop, False)


@njit(cache=True, nogil=True, error_model="numpy")
def _panels_meeting(q1, q2, mu, loop, skip_level):
    """(C,) indices of the panels (q1, q2) (M, 2) of nonzero strength ``mu``
    (and, with ``skip_level``, not parallel to x) whose segment meets the
    closed polygon ``loop`` (K, 2): those whose bounding box overlaps the
    loop's, then tested edge by edge (segments a + t r and p + u s meet
    for 0 <= t, u <= 1, with den = r x s nonzero) in the arithmetic of
    ``near_wake._cross_loop``.  One pass over the panels: O(M + C K)."""
    n_k = loop.shape[0]
    lo_x = hi_x = loop[0, 0]
    lo_y = hi_y = loop[0, 1]
    for j in range(1, n_k):
        lo_x = min(lo_x, loop[j, 0])
        hi_x = max(hi_x, loop[j, 0])
        lo_y = min(lo_y, loop[j, 1])
        hi_y = max(hi_y, loop[j, 1])
    found = np.empty(q1.shape[0], dtype=np.int64)
    count = 0
    for k in range(q1.shape[0]):
        ax, ay, bx, by = q1[k, 0], q1[k, 1], q2[k, 0], q2[k, 1]
        if (mu[k] == 0.0 or (skip_level and ay == by) or min(ax, bx) > hi_x
                or max(ax, bx) < lo_x or min(ay, by) > hi_y or max(ay, by) < lo_y):
            continue
        if _segment_meets_loop(ax, ay, bx, by, loop):
            found[count] = k
            count += 1
    return found[:count].copy()


@njit(cache=True, nogil=True, error_model="numpy")
def _segment_meets_loop(ax, ay, bx, by, loop):
    """Whether the segment from (ax, ay) to (bx, by) meets an edge of the
    closed polygon ``loop`` (K, 2): a + t r = p + u s, 0 <= t, u <= 1."""
    n_k = loop.shape[0]
    rx = bx - ax
    ry = by - ay
    for j in range(n_k):
        px = loop[j, 0]
        py = loop[j, 1]
        nxt = j + 1 if j + 1 < n_k else 0
        sx = loop[nxt, 0] - px
        sy = loop[nxt, 1] - py
        den = rx * sy - ry * sx
        if den == 0.0:
            continue
        dx = px - ax
        dy = py - ay
        t = (dx * sy - dy * sx) / den
        u = (dx * ry - dy * rx) / den
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def points_in_box(points, outline, grow):
    """(C,) indices of the ``points`` (M, 2) inside the bounding box of
    ``outline`` (K, 2) grown by ``grow`` [m] on every side (its edges
    included): low <= p <= high in both coordinates, low = min(outline) -
    grow, high = max(outline) + grow.  One pass over the points, no array
    but the result (the fence's and the wake encounter's first test)."""
    lo_x = hi_x = outline[0, 0]
    lo_y = hi_y = outline[0, 1]
    for j in range(1, outline.shape[0]):
        lo_x = min(lo_x, outline[j, 0])
        hi_x = max(hi_x, outline[j, 0])
        lo_y = min(lo_y, outline[j, 1])
        hi_y = max(hi_y, outline[j, 1])
    lo_x -= grow
    hi_x += grow
    lo_y -= grow
    hi_y += grow
    found = np.empty(points.shape[0], dtype=np.int64)
    count = 0
    for i in range(points.shape[0]):
        x = points[i, 0]
        y = points[i, 1]
        if lo_x <= x <= hi_x and lo_y <= y <= hi_y:
            found[count] = i
            count += 1
    return found[:count].copy()


@njit(cache=True, nogil=True, error_model="numpy")
def fence_points(points, near, outline, normals, delta):
    """The fence of ``fluid.fence.fence_in_place`` on the points ``near``
    (indices into ``points`` (M, 2), moved in place): each one inside the
    closed polygon ``outline`` (K, 2) or within ``delta`` [m] of it goes
    to q + delta d (q the nearest point of the outline, on segment j of
    unit outward normal ``normals[j]``; d away from the outline, into the
    fluid, or n_j where the point is on it).  The arithmetic of
    ``fence.nearest_on_outline`` and ``fence.inside_outline``, point by
    point (the same bits); returns the indices moved."""
    n_k = outline.shape[0]
    moved = np.empty(near.shape[0], dtype=np.int64)
    count = 0
    for m in range(near.shape[0]):
        i = near[m]
        px = points[i, 0]
        py = points[i, 1]
        best = np.inf
        j_best = 0
        qx = qy = 0.0
        crossings = 0
        for j in range(n_k):
            ax = outline[j, 0]
            ay = outline[j, 1]
            nxt = j + 1 if j + 1 < n_k else 0
            sx = outline[nxt, 0] - ax
            sy = outline[nxt, 1] - ay
            length2 = sx * sx + sy * sy
            t = ((px - ax) * sx + (py - ay) * sy) / (length2 if length2 > 0 else 1.0)
            t = min(max(t, 0.0), 1.0)
            fx = ax + t * sx
            fy = ay + t * sy
            dx = px - fx
            dy = py - fy
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                j_best = j
                qx = fx
                qy = fy
            if (ay > py) != (ay + sy > py) and ax + (py - ay) * sx / sy > px:
                crossings += 1
        dist = math.sqrt(best)
        inside = crossings % 2 == 1
        if not (inside or dist < delta):
            continue
        if dist > 0.0:
            ux = (px - qx) / dist
            uy = (py - qy) / dist
            if inside:
                ux = -ux
                uy = -uy
        else:
            ux = normals[j_best, 0]
            uy = normals[j_best, 1]
        points[i, 0] = qx + delta * ux
        points[i, 1] = qy + delta * uy
        moved[count] = i
        count += 1
    return moved[:count].copy()


@njit(cache=True, nogil=True, error_model="numpy")
def radial_cut_sum(points, center, q1, q2, mu, across):
    """(N,) ``fluid.fence.radial_cut_correction`` at the ``points`` (N, 2)
    of the panels ``across`` (indices into q1, q2, mu) about ``center``:
    -mu_k or +mu_k at the points between panel k and the rays from its
    ends away from ``center``, in that function's arithmetic (the same
    bits), the panels in their order."""
    n = points.shape[0]
    out = np.zeros(n)
    for m in range(across.shape[0]):
        k = across[m]
        ax = q1[k, 0]
        ay = q1[k, 1]
        bx = q2[k, 0]
        by = q2[k, 1]
        rax = ax - center[0]
        ray = ay - center[1]
        rbx = bx - center[0]
        rby = by - center[1]
        abx = bx - ax
        aby = by - ay
        turn = np.sign(rax * rby - ray * rbx)
        side = abx * (center[1] - ay) - aby * (center[0] - ax)
        opposite = -np.sign(side)
        value = -mu[k] if side < 0.0 else mu[k]
        for i in range(n):
            relx = points[i, 0] - center[0]
            rely = points[i, 1] - center[1]
            if (np.sign(rax * rely - ray * relx) == turn
                    and np.sign(relx * rby - rely * rbx) == turn
                    and np.sign(abx * (points[i, 1] - ay) - aby * (points[i, 0] - ax)) == opposite):
                out[i] += value
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def panels_near_points(points, q1, q2, reach):
    """(M,) True for the panels (q1, q2) (M, 2) with an end point within
    ``reach`` [m] of one of ``points`` (N, 2): only ends inside the
    points' bounding box grown by ``reach`` are measured (a long wake costs
    O(M)), each against the points until one is near (O(N) at most; next
    to a body a few dozen ends are inside its box)."""
    n_p = points.shape[0]
    near = np.zeros(q1.shape[0], dtype=np.bool_)
    if n_p == 0:
        return near
    x_lo = points[0, 0]
    x_hi = points[0, 0]
    y_lo = points[0, 1]
    y_hi = points[0, 1]
    for i in range(n_p):
        x_lo = min(x_lo, points[i, 0])
        x_hi = max(x_hi, points[i, 0])
        y_lo = min(y_lo, points[i, 1])
        y_hi = max(y_hi, points[i, 1])
    x_lo -= reach
    x_hi += reach
    y_lo -= reach
    y_hi += reach
    reach2 = reach * reach
    for k in range(q1.shape[0]):
        for end in range(2):
            ex = q1[k, 0] if end == 0 else q2[k, 0]
            ey = q1[k, 1] if end == 0 else q2[k, 1]
            if near[k] or not (x_lo <= ex <= x_hi and y_lo <= ey <= y_hi):
                continue
            for i in range(n_p):
                if (points[i, 0] - ex) ** 2 + (points[i, 1] - ey) ** 2 < reach2:
                    near[k] = True
                    break
    return near
