"""Sections and the panel layout."""

import numpy as np
import pytest

from flexfin.foil.geometry import build_foil, chord_stations, half_thickness


def test_teardrop_profile():
    xi = np.array([0.0, 0.05, 0.5, 1.0])
    yt = half_thickness("teardrop", 0.1, xi)
    assert yt[0] == 0.0 and yt[-1] == 0.0
    assert yt[1] == pytest.approx(0.05)  # top of the semicircular nose
    assert yt[2] == pytest.approx(0.05 * 0.5 / 0.95)  # straight taper


def test_naca_maximum_thickness():
    xi = np.linspace(0, 1, 20001)
    yt = half_thickness("naca0012", 0.12, xi)
    assert 2 * yt.max() == pytest.approx(0.12, rel=2e-3)
    assert xi[np.argmax(yt)] == pytest.approx(0.30, abs=0.01)
    assert yt[-1] == pytest.approx(0.0, abs=1e-12)  # closed trailing edge


def test_unknown_section_refused():
    with pytest.raises(ValueError):
        half_thickness("naca2412", 0.12, np.array([0.5]))


@pytest.mark.parametrize("hinges", [(), (0.4,), (0.2, 0.7), (0.0,)])
def test_layout_closed_clockwise_with_hinges_on_nodes(hinges):
    g = build_foil(0.1, "teardrop", 0.1, 150, hinges)
    assert g.n_panels == 150
    assert np.array_equal(g.nodes[0], g.nodes[-1])
    # clockwise: the shoelace area is negative
    x, y = g.nodes[:, 0], g.nodes[:, 1]
    assert 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) < 0
    for h, lam in enumerate(hinges):
        on = np.flatnonzero(g.node_hinge == h)
        assert on.size == (1 if lam == 0.0 else 2)  # upper and lower surface
        assert np.all(g.xi_nodes[on] == lam)
    # every panel belongs to the element its mid-chord station lies in
    bounds = g.breakpoints
    xi_mid = 0.5 * (g.xi_nodes[:-1] + g.xi_nodes[1:])
    assert np.all(bounds[g.panel_element] <= xi_mid)
    assert np.all(xi_mid <= bounds[g.panel_element + 1])


def test_cosine_spacing_refines_both_edges():
    xi = chord_stations(75)
    d = np.diff(xi)
    assert d[0] < 0.05 * d[37] and d[-1] < 0.05 * d[37]


def _segments_cross(nodes, near):
    """Whether any two non-adjacent panels among ``near`` intersect."""
    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]
    for i in near:
        for j in near:
            if j <= i + 1:
                continue
            p, r = nodes[i], nodes[i + 1] - nodes[i]
            q, s = nodes[j], nodes[j + 1] - nodes[j]
            d = cross(r, s)
            if abs(d) > 1e-18:
                t, u = cross(q - p, s) / d, cross(q - p, r) / d
                if 0 < t < 1 and 0 < u < 1:
                    return True
    return False


def test_thickness_offsets_blend_over_a_thickness_near_hinges():
    g = build_foil(0.1, "teardrop", 0.1, 300, (0.0, 0.5))
    w = g.thickness_weights
    assert np.allclose(w.sum(axis=1), 1.0)
    # the node on the hinge at 0.5 takes the bisector; nodes a thickness away are one-hot
    on = g.node_hinge == 1
    assert np.allclose(w[on][:, 1:], 0.5)
    local_t = half_thickness("teardrop", 0.1, np.array([0.5]))[0]  # the blend's half-width
    far = (np.abs(g.xi_nodes - 0.5) >= local_t) & (g.node_hinge < 0)
    assert np.all(np.count_nonzero(w[far], axis=1) == 1)
    near = (np.abs(g.xi_nodes - 0.5) < local_t) & ~on
    assert near.sum() >= 4 and np.all(np.count_nonzero(w[near], axis=1) == 2)
    # no blending across a hinge at the leading edge (nothing ahead of it)
    assert np.all(w[g.xi_nodes > 0, 0] == 0)


@pytest.mark.parametrize("panels", [150, 700])
def test_bent_body_does_not_fold_at_the_hinge(panels):
    """A 0.9 rad bend at x/c 0.8 (the paper's Fig. 2 foil bends that far in
    its start-up): with a kink at the hinge node only, the inner-side panels
    of 700 panels crossed from 0.7 rad on."""
    from flexfin.foil.body import body_state, make_layout
    g = build_foil(0.1, "teardrop", 0.1, panels, (0.8,))
    body = body_state(make_layout(g, 0.01), np.zeros(2), np.zeros(2), np.array([0.0, 0.9]),
                      np.zeros(2))
    hinge_nodes = np.flatnonzero(g.node_hinge >= 0)
    near = sorted({k for h in hinge_nodes for k in range(max(0, h - 15), min(panels, h + 15))})
    assert not _segments_cross(body.nodes, near)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", body.tangent[1:], body.tangent[:-1]), -1, 1))
    assert turn.max() < np.radians(90)
