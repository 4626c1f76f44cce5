"""Physical checks of the panel singularities (flexfin.kernels): the
doublet's jump of one across a panel, a closed polygon's doublets, the
source's normal jump and flux, a doublet panel as two end vortices, the
Rankine core; tolerances stated at each assertion."""

from __future__ import annotations

import numpy as np
import pytest
from kernel_references import (  # (tests/unit is on the path)
    EXTENDED,
    TOL,
    TWO_PI,
    clockwise_body,
    distance_to_panels,
    fd_gradient,
    random_panels,
    ref_doublet_potential,
    ref_source_velocity,
    targets_around,
)

from flexfin import kernels

try:  # optional: the property tests below run only with hypothesis
    from hypothesis import given, settings
    from hypothesis import strategies as st

    HAVE_HYPOTHESIS = True
except ImportError:  # pragma: no cover
    HAVE_HYPOTHESIS = False

def _panel_frame(q1, q2):
    d = q2 - q1
    length = np.hypot(d[:, 0], d[:, 1])
    t = d / length[:, None]
    return t, np.column_stack([-t[:, 1], t[:, 0]]), length


def test_doublet_potential_jumps_by_one_across_the_panel():
    q1, q2 = random_panels(20, np.random.default_rng(30))
    t, n, length = _panel_frame(q1, q2)
    s = np.random.default_rng(31).uniform(0.05, 0.95, 20)
    on = q1 + s[:, None] * (q2 - q1)
    h = 1e-10 * length
    plus = np.diag(kernels.doublet_potential_matrix(on + h[:, None] * n, q1, q2))
    minus = np.diag(kernels.doublet_potential_matrix(on - h[:, None] * n, q1, q2))
    # the angle differs from +-pi by about 2h/(s l) + 2h/((1-s) l) <= 1e-8
    np.testing.assert_allclose(plus, 0.5, atol=1e-8)
    np.testing.assert_allclose(minus, -0.5, atol=1e-8)
    np.testing.assert_allclose(plus - minus, 1.0, atol=2e-8)


@pytest.mark.parametrize("bend", [0.0, 0.5])
def test_closed_clockwise_polygon_doublets_sum_to_minus_one_inside(bend):
    nodes = clockwise_body(150, rng=np.random.default_rng(32), jitter=0.5, bend=bend)
    q1, q2 = nodes[:-1], nodes[1:]
    inside = np.array([[0.05, 0.0], [0.02, 0.001], [0.08, -0.0005], [0.0005, 0.0]])
    if bend:
        inside = inside[[0, 1, 3]]
    outside = np.array([[0.05, 0.05], [-0.01, 0.0], [0.5, 0.3], [30.0, -2.0], [0.05, -0.0061]])
    ones = np.ones(q1.shape[0])
    # sum of signed angles: -2 pi inside (clockwise), 0 outside; rounding only
    matrix = kernels.doublet_potential_matrix
    np.testing.assert_allclose(matrix(inside, q1, q2).sum(axis=1), -1.0, atol=1e-13)
    np.testing.assert_allclose(matrix(outside, q1, q2).sum(axis=1), 0.0, atol=1e-13)
    np.testing.assert_allclose(kernels.doublet_potential_sum(inside, q1, q2, ones), -1.0, atol=1e-13)
    np.testing.assert_allclose(kernels.doublet_potential_sum(outside, q1, q2, ones), 0.0, atol=1e-13)


def test_source_velocity_normal_jump_equals_strength():
    q1, q2 = random_panels(15, np.random.default_rng(33))
    t, n, length = _panel_frame(q1, q2)
    sigma = np.random.default_rng(34).uniform(0.5, 2.0, 15)
    on = 0.5 * (q1 + q2)
    h = 1e-10 * length
    for j in range(15):
        one = (q1[j:j + 1], q2[j:j + 1], sigma[j:j + 1])
        vp = kernels.source_velocity_sum(on[j:j + 1] + h[j] * n[j], *one)[0]
        vm = kernels.source_velocity_sum(on[j:j + 1] - h[j] * n[j], *one)[0]
        # normal component: +sigma/2 above, -sigma/2 below; tangential continuous
        assert (vp - vm) @ n[j] == pytest.approx(sigma[j], rel=1e-8)
        assert vp @ n[j] == pytest.approx(0.5 * sigma[j], rel=1e-8)
        assert abs((vp - vm) @ t[j]) < 1e-8 * sigma[j]


def test_doublet_panel_velocity_equals_two_end_vortices():
    q1, q2 = random_panels(8, np.random.default_rng(35))
    rng = np.random.default_rng(36)
    for j in range(8):
        a, b = q1[j:j + 1], q2[j:j + 1]
        p = targets_around(a, b, rng, n_near=20, n_far=20)
        dist = distance_to_panels(p, a, b)
        p, dist = p[dist > 1e-3 * np.hypot(*(b - a)[0])], dist[dist > 1e-3 * np.hypot(*(b - a)[0])]
        grad = fd_gradient(lambda x: kernels.doublet_potential_matrix(x, a, b)[:, 0], p, 1e-4 * dist)
        vort = kernels.vortex_velocity_sum(p, np.vstack([b, a]), np.array([1.0, -1.0]), 0.0)
        # central differences at h = 1e-4 d: ~1e-8 relative
        np.testing.assert_allclose(grad, vort, rtol=1e-6, atol=1e-6 * np.max(np.abs(vort)))


def test_rankine_core_solid_body_inside_potential_outside_continuous():
    eps = 0.01
    gamma = 2.5
    x = np.array([[0.3, -0.2]])
    ang = np.random.default_rng(37).uniform(0, TWO_PI, 50)
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    for r in [0.1 * eps, 0.5 * eps, 0.99 * eps]:
        d = (x + r * e) - x  # the offsets as represented
        v = kernels.vortex_velocity_sum(x + r * e, x, np.array([gamma]), eps)
        expect = gamma / (TWO_PI * eps**2) * np.column_stack([-d[:, 1], d[:, 0]])
        np.testing.assert_allclose(v, expect, rtol=1e-13)  # solid-body rotation
        np.testing.assert_allclose(np.hypot(*v.T), gamma * r / (TWO_PI * eps**2), rtol=1e-11)
    for r in [1.01 * eps, 3 * eps, 100 * eps]:
        d = (x + r * e) - x
        v = kernels.vortex_velocity_sum(x + r * e, x, np.array([gamma]), eps)
        expect = gamma / (TWO_PI * np.hypot(*d.T) ** 2)[:, None] * np.column_stack([-d[:, 1], d[:, 0]])
        np.testing.assert_allclose(v, expect, rtol=1e-13)  # 1/r
        np.testing.assert_allclose(np.hypot(*v.T), gamma / (TWO_PI * r), rtol=1e-11)
    v_in = kernels.vortex_velocity_sum(x + eps * (1 - 1e-12) * e, x, np.array([gamma]), eps)
    v_out = kernels.vortex_velocity_sum(x + eps * (1 + 1e-12) * e, x, np.array([gamma]), eps)
    np.testing.assert_allclose(v_in, v_out, rtol=1e-11)  # continuous at r = eps
    np.testing.assert_allclose(np.hypot(*v_out.T), gamma / (TWO_PI * eps), rtol=1e-11)
    centre = kernels.vortex_velocity_sum(x, x, np.array([gamma]), eps)
    assert np.all(centre == 0.0)


def test_source_panel_flux_out_of_a_closed_body():
    """Unit sources on a closed loop: the outward flux through a large circle
    is the total strength sum(sigma l) (mass conservation)."""
    nodes = clockwise_body(100, rng=np.random.default_rng(38), jitter=0.5)
    q1, q2 = nodes[:-1], nodes[1:]
    sigma = np.random.default_rng(39).uniform(0.5, 1.5, 100)
    _, _, length = _panel_frame(q1, q2)
    ang = (np.arange(2000) + 0.5) * TWO_PI / 2000
    radius = 0.2
    e = np.column_stack([np.cos(ang), np.sin(ang)])
    v = kernels.source_velocity_sum(np.array([0.05, 0.0]) + radius * e, q1, q2, sigma)
    flux = np.sum(np.einsum("ij,ij->i", v, e)) * radius * TWO_PI / 2000
    # midpoint rule on a periodic analytic integrand: spectrally accurate
    assert flux == pytest.approx(np.sum(sigma * length), rel=1e-12)


if HAVE_HYPOTHESIS:
    coords = st.floats(-1.0, 1.0, allow_nan=False)

    @settings(max_examples=60, deadline=None)
    @given(ax=coords, ay=coords, bx=coords, by=coords, s=st.floats(0.05, 0.95),
           log_h=st.floats(-9, -1), sigma=st.floats(0.1, 10.0))
    def test_property_jumps_across_a_random_panel(ax, ay, bx, by, s, log_h, sigma):
        q1 = np.array([[ax, ay]])
        q2 = np.array([[bx, by]])
        if not np.hypot(bx - ax, by - ay) > 1e-3:
            return
        t, n, length = _panel_frame(q1, q2)
        on = q1 + s * (q2 - q1)
        h = 10.0**log_h * length[0]
        side = np.vstack([on + h * n, on - h * n])
        phi = kernels.doublet_potential_matrix(side, q1, q2)[:, 0]
        # potential jump 1 up to the angle the panel ends subtend
        bound = 1.01 * 2 * h / (min(s, 1 - s) * length[0]) / np.pi + 1e-14
        assert abs(phi[0] - phi[1] - 1.0) <= bound
        assert phi[0] > 0 > phi[1]
        v = kernels.source_velocity_sum(side, q1, q2, np.array([sigma]))
        assert abs((v[0] - v[1]) @ n[0] - sigma) <= sigma * bound

    @settings(max_examples=40, deadline=None)
    @given(seed=st.integers(0, 2**32 - 1), n=st.integers(20, 300),
           far=st.floats(1.5, 1e3 if EXTENDED else 2.0))
    def test_property_source_velocity_sum_random_chains(seed, n, far):
        rng = np.random.default_rng(seed)
        nodes = clockwise_body(n, rng=rng, jitter=0.8, bend=rng.uniform(-0.6, 0.6))
        q1, q2 = nodes[:-1], nodes[1:]
        p = targets_around(q1, q2, rng, n_near=20, n_far=40, far=far)
        sigma = rng.normal(size=n)
        terms = sigma[None, :, None] * ref_source_velocity(p, q1, q2)
        out = kernels.source_velocity_sum(p, q1, q2, sigma)
        scale = np.hypot(terms[..., 0], terms[..., 1]).sum(axis=1)
        assert np.max(np.hypot(*(out - terms.sum(axis=1)).T) / scale) < TOL
        mu = rng.normal(size=n)
        dterms = mu * ref_doublet_potential(p, q1, q2)
        dout = kernels.doublet_potential_sum(p, q1, q2, mu)
        assert np.max(np.abs(dout - dterms.sum(axis=1)) / np.abs(dterms).sum(axis=1)) < TOL
