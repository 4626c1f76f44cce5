"""The kernels' fast inner loops against the plain ones: the influence
updates by element group and by shared rows, the vectorized logarithm, the
panels across a loop, the FMM's near fields and its local series at a leaf
(the same bits, or the closed forms to rounding)."""

from __future__ import annotations

import numpy as np
import pytest

from flexfin import kernels

# Compiles FMM and tree-walk kernels that `flexfin warmup` leaves out. All
# such tests run in one xdist worker (--dist loadgroup): each kernel then
# compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-fmm")


def test_update_panel_potentials_refreshes_exactly_the_cross_group_entries():
    """Entries between different groups (or touching a group < 0) equal the
    full matrices; entries within one group are left untouched."""
    from flexfin.kernels import panel_potential_matrices, update_panel_potentials
    rng = np.random.default_rng(7)
    theta = np.linspace(0, 2 * np.pi, 41)
    nodes = np.column_stack([np.cos(theta), 0.3 * np.sin(theta)]) + 0.01 * rng.standard_normal((41, 2))
    nodes[-1] = nodes[0]
    q1, q2 = nodes[:-1], nodes[1:]
    targets = 0.5 * (q1 + q2) * 0.97
    group = np.repeat(np.array([0, 1, 2, 3]), 10).astype(np.int64)
    group[[9, 10]] = -1
    d_full, s_full = panel_potential_matrices(targets, q1, q2)
    d = np.full_like(d_full, 7.0)
    s = np.full_like(s_full, 7.0)
    update_panel_potentials(targets, q1, q2, group, d, s)
    same = (group[:, None] == group[None, :]) & (group[:, None] >= 0)
    assert np.all(d[same] == 7.0) and np.all(s[same] == 7.0)
    assert np.allclose(d[~same], d_full[~same], rtol=0, atol=1e-13)
    assert np.allclose(s[~same], s_full[~same], rtol=0, atol=1e-13)


def test_the_update_by_row_shares_from_two_threads_is_the_one_call_update():
    """update_panel_potential_rows over any split of the rows, and
    fluid.PanelMethod.update_block_rows's RowShare claimed by two threads
    at once, give the one-call update's entries bit for bit (each row the
    same loops), every row once."""
    import threading

    from flexfin.fluid.row_share import RowShare
    from flexfin.kernels import update_panel_potential_rows, update_panel_potentials
    rng = np.random.default_rng(9)
    theta = np.linspace(0, 2 * np.pi, 61)
    nodes = np.column_stack([np.cos(theta), 0.2 * np.sin(theta)]) + 0.01 * rng.standard_normal((61, 2))
    nodes[-1] = nodes[0]
    q1, q2 = nodes[:-1], nodes[1:]
    targets = 0.5 * (q1 + q2) * 0.98
    group = np.repeat(np.array([0, 1, 2]), 20).astype(np.int64)
    group[[19, 20, 39, 40]] = -1
    ref_d, ref_s = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    update_panel_potentials(targets, q1, q2, group, ref_d, ref_s)
    d, s = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    for i0, i1 in ((0, 7), (7, 8), (8, 41), (41, 60)):
        update_panel_potential_rows(targets, q1, q2, group, d, s, i0, i1)
    assert np.array_equal(d, ref_d) and np.array_equal(s, ref_s)
    share = RowShare(60, 7)
    claimed = []

    def work():
        while (rows := share.claim()) is not None:
            claimed.append(rows)
            update_panel_potential_rows(targets, q1, q2, group, d2, s2, *rows)
            share.finish(rows)

    d2, s2 = np.full((60, 60), 3.0), np.full((60, 60), 3.0)
    helpers = [threading.Thread(target=work) for _ in range(2)]
    for h in helpers:
        h.start()
    for h in helpers:
        h.join()
    assert sorted(claimed) == [(i, min(i + 7, 60)) for i in range(0, 60, 7)]
    assert np.array_equal(d2, ref_d) and np.array_equal(s2, ref_s)
    assert share.claim() is None
    share.wait()  # every row reported done: returns at once
    failed = RowShare(10, 4)
    failed.claim()
    failed.fail(ValueError("a row failed"))
    assert failed.claim() is None
    with pytest.raises(ValueError, match="a row failed"):
        failed.wait()


def test_update_panel_potentials_on_panels_that_do_not_chain():
    """Runs whose panels do not meet end to end (groups 0 and 2 here) take
    the panel-by-panel path, a chained run (group 1) the vectorized one:
    the entries between groups equal the full matrices in both, those
    within a group stay untouched."""
    from flexfin.kernels import panel_potential_matrices, update_panel_potentials
    rng = np.random.default_rng(8)
    q1 = rng.uniform(-1.0, 1.0, size=(30, 2))
    q2 = q1 + rng.normal(scale=0.2, size=(30, 2))
    q1[10:20] = np.cumsum(rng.normal(scale=0.1, size=(10, 2)), axis=0)
    q2[10:19] = q1[11:20]
    targets = 0.5 * (q1 + q2) + rng.normal(scale=0.01, size=(30, 2))
    group = np.repeat(np.array([0, 1, 2]), 10).astype(np.int64)
    ref_d, ref_s = panel_potential_matrices(targets, q1, q2)
    d, s = np.zeros((30, 30)), np.zeros((30, 30))
    update_panel_potentials(targets, q1, q2, group, d, s)
    same = group[:, None] == group[None, :]
    assert np.allclose(d[~same], ref_d[~same], rtol=0, atol=1e-13)
    assert np.allclose(s[~same], ref_s[~same], rtol=0, atol=1e-13)
    assert np.all(d[same] == 0.0) and np.all(s[same] == 0.0)


def test_the_vectorizable_logarithm_is_libms_to_rounding():
    """kernels.panels._log_inplace (the influence update's log r^2) within
    2.5e-16 of math.log (relative, absolute near x = 1) from the floor
    1e-300 to 1e300, at the mantissa's halving point sqrt 2 and at 1."""
    import math

    from flexfin.kernels.panels import _log_inplace
    rng = np.random.default_rng(3)
    x = np.concatenate([np.exp(rng.uniform(-690.0, 690.0, 20000)),
                        1.0 + rng.uniform(-1e-3, 1e-3, 2000),
                        [1e-300, 1.0, math.sqrt(2.0), np.nextafter(math.sqrt(2.0), 2.0),
                         np.nextafter(math.sqrt(2.0), 0.0), 2.0, 0.5, 1e300]])
    ref = np.array([math.log(v) for v in x])
    out = x.copy()
    _log_inplace(out, np.empty(x.size, dtype=np.int64), x.size)
    assert np.all(np.abs(out - ref) <= 2.5e-16 * np.maximum(np.abs(ref), 1.0))


def test_the_panels_across_a_polygon_are_those_of_the_vectorized_test():
    """kernels.panels_across_loop (cut_correction's search, one compiled
    pass) against near_wake's all-pairs numpy test: random segments about
    a thin ellipse, with zero strengths, horizontal segments and segments
    whose boxes miss the body's among them; the same indices."""
    from flexfin.fluid.near_wake import _cross_loop

    rng = np.random.default_rng(21)
    th = np.linspace(0.0, 2.0 * np.pi, 300, endpoint=False)
    loop = np.column_stack([np.cos(th), 0.1 * np.sin(th)])
    q1 = rng.uniform(-2.0, 2.0, size=(4000, 2)) * [1.0, 0.3]
    q2 = q1 + rng.normal(scale=0.6, size=(4000, 2))
    q2[::17, 1] = q1[::17, 1]  # horizontal: left alone
    mu = rng.normal(size=4000)
    mu[::13] = 0.0  # no strength: left alone
    lo, hi = loop.min(axis=0), loop.max(axis=0)
    boxes = (np.all(np.minimum(q1, q2) <= hi, axis=1) & np.all(np.maximum(q1, q2) >= lo, axis=1)
             & (mu != 0.0) & (q1[:, 1] != q2[:, 1]))
    near = np.flatnonzero(boxes)
    expected = near[_cross_loop(q1[near], q2[near], loop)]
    found = kernels.panels_across_loop(q1, q2, mu, loop)
    assert 100 < expected.size < near.size  # crossing, and box-overlapping but not crossing
    assert np.array_equal(found, expected)
    assert kernels.panels_across_loop(q1[:0], q2[:0], mu[:0], loop).size == 0


def test_the_fmm_near_field_of_doublet_panels_is_the_exact_angle_sum():
    """near._near_doublets and _near_doublets_gradient (targets innermost,
    the series angle where a panel is far, atan2 where not) against the
    panel-by-panel atan2 sums and end-vortex velocities: targets far from,
    next to, behind and on the line of short and long panels."""
    import math

    from flexfin.kernels import near
    rng = np.random.default_rng(12)
    q1 = rng.uniform(-1.0, 1.0, size=(40, 2))
    q2 = q1 + rng.normal(scale=0.05, size=(40, 2))
    q2[:5] = q1[:5] + rng.normal(scale=1.0, size=(5, 2))  # long panels: near angles
    mu = rng.normal(size=40)
    targets = np.vstack([rng.uniform(-1.5, 1.5, size=(40, 2)),
                         0.5 * (q1[:4] + q2[:4]),  # on a panel's line, between its ends
                         2.0 * q2[4:8] - q1[4:8]])  # on the line, beyond an end
    ref = np.zeros(targets.shape[0])
    ref_grad = np.zeros(targets.shape[0], dtype=complex)
    for i, (px, py) in enumerate(targets):
        for j in range(40):
            r1 = q1[j] - (px, py)
            r2 = q2[j] - (px, py)
            ref[i] += mu[j] * math.atan2(r1[0] * r2[1] - r1[1] * r2[0], r1 @ r2)
            z = complex(px, py)
            ref_grad[i] += -mu[j] / (2 * math.pi) * (1 / (z - complex(*q1[j])) - 1 / (z - complex(*q2[j])))
    ref /= 2 * math.pi
    for lo, hi in ((0, 44), (44, 48)):
        out = np.zeros(targets.shape[0], dtype=complex)
        dout = np.zeros(targets.shape[0], dtype=complex)
        near._near_doublets(targets, lo, hi, q1, q2, mu, 0, 40, np.empty((6, 48)), out)
        assert np.allclose(out.imag[lo:hi], ref[lo:hi], rtol=0, atol=1e-14)
        out[:] = 0.0
        near._near_doublets_gradient(targets, lo, hi, q1, q2, mu, 0, 40, np.empty((6, 48)), out,
                                    dout)
        assert np.allclose(out.imag[lo:hi], ref[lo:hi], rtol=0, atol=1e-14)
        assert np.allclose(dout[lo:hi], ref_grad[lo:hi], rtol=1e-12, atol=1e-12)


def _rankine_pairs(pos, gamma, eps):
    """Reference: (n, 2) velocity times 2 pi of Rankine vortices on each
    other, pair by pair in NumPy (a vortex on itself: nothing)."""
    d = pos[:, None, :] - pos[None, :, :]
    r2 = np.einsum("ijk,ijk->ij", d, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(r2 > 0.0, gamma[None, :] / np.maximum(r2, eps * eps), 0.0)
    return np.column_stack([-(w * d[:, :, 1]).sum(axis=1), (w * d[:, :, 0]).sum(axis=1)])


@pytest.mark.parametrize("eps", [0.0, 0.02])
def test_the_rollup_near_field_leaves_on_themselves_and_on_each_other(eps):
    """near._leaf_pairs (every vortex on the whole leaf, padded to
    near._LANES with far points of no strength) and _cross_pairs (each pair
    once, both ways) against pair-by-pair sums, for leaves of every size
    up to the FMM's 48 (padded or not), cores that cover neighbours, and a
    core of zero (no 0 / 0 at a vortex itself)."""
    from flexfin.kernels import near
    from flexfin.kernels.fmm_expansions import _FMM_LEAF

    rng = np.random.default_rng(3)
    pos = rng.uniform(-0.1, 0.1, size=(96, 2))
    gamma = rng.normal(size=96)
    for n in (1, 3, 4, 37, 38, _FMM_LEAF):
        leaf = slice(48, 48 + n)
        ref = _rankine_pairs(pos[leaf], gamma[leaf], eps)
        acc = np.zeros((96, 2))
        near._leaf_pairs(pos, gamma, 48, 48 + n, eps * eps, np.empty((5, _FMM_LEAF)), acc)
        scale = np.abs(ref).max()
        assert np.all(np.isfinite(acc))
        assert np.allclose(acc[leaf], ref, rtol=0, atol=1e-13 * scale)
        assert not acc[:48].any() and not acc[48 + n:].any()
        for m in (1, 5, 48):  # a second leaf before it
            both = np.r_[0:m, 48:48 + n]
            ref = _rankine_pairs(pos[both], gamma[both], eps)
            ref -= np.vstack([_rankine_pairs(pos[:m], gamma[:m], eps),
                              _rankine_pairs(pos[leaf], gamma[leaf], eps)])
            acc = np.zeros((96, 2))
            near._cross_pairs(pos, gamma, 48, 48 + n, 0, m, eps * eps,
                              np.full((5, _FMM_LEAF), np.nan), acc)
            assert np.allclose(acc[both], ref, rtol=0, atol=1e-13 * np.abs(ref).max())
            assert not acc[m:48].any() and not acc[48 + n:].any()


def test_the_local_series_at_a_leaf_by_horner_across_the_targets():
    """fmm_expansions._evaluate_local (Horner's rule, the loop over the targets
    innermost) gives the polynomial sum_l b_l u^l and its derivative at
    each target to rounding, added to what was there."""
    from flexfin.kernels.fmm_expansions import _evaluate_local

    rng = np.random.default_rng(8)
    targets = rng.uniform(-0.2, 0.2, size=(45, 2))
    b = rng.normal(size=24) + 1j * rng.normal(size=24)
    u = targets[:, 0] - 0.03 + 1j * (targets[:, 1] + 0.01)
    for p in (1, 2, 24):
        ref = np.polyval(b[:p][::-1], u)
        dref = np.polyval(np.polyder(b[:p][::-1]), u) if p > 1 else 0 * u
        out = np.ones(45, dtype=complex)
        dout = np.ones(45, dtype=complex)
        _evaluate_local(targets, 2, 45, 0.03, -0.01, b, p, np.empty((6, 48)), out, dout)
        assert np.allclose(out[2:], 1 + ref[2:], rtol=1e-14, atol=1e-14 * np.abs(ref).max())
        assert np.allclose(dout[2:], 1 + dref[2:], rtol=1e-14, atol=1e-13 * np.abs(dref).max() + 1e-14)
        assert np.all(out[:2] == 1) and np.all(dout[:2] == 1)
        # without the derivative: the same values, bit for bit
        alone = np.zeros(45, dtype=complex)
        with_derivative = np.zeros(45, dtype=complex)
        _evaluate_local(targets, 0, 45, 0.03, -0.01, b, p, np.empty((6, 48)), alone,
                            np.empty(0, dtype=complex))
        _evaluate_local(targets, 0, 45, 0.03, -0.01, b, p, np.empty((6, 48)),
                            with_derivative, np.zeros(45, dtype=complex))
        assert np.array_equal(alone, with_derivative)
