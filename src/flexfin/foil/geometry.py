"""Foil sections and the panel layout of the undeformed foil.

Body coordinates: x along the chord from the leading edge (x = 0) to the
trailing edge (x = c), y normal to it.  Nodes run clockwise: node 0 is the
trailing edge, the lower surface runs forward to the leading edge (node
N/2), the upper surface back to the trailing edge (node N, the same point as
node 0).  Panel j joins node j to node j + 1, so its outward normal is its
tangent turned by +90 deg (see :mod:`flexfin.kernels`).

Sections (half thickness y_t as a function of xi = x/c, thickness ratio tau):

* ``teardrop``: a semicircular nose of radius R = tau c / 2 centred at
  x = R, then straight lines from (R, +-R) to a sharp trailing edge at x = c.
  This is the default section (t/c = 0.1), the one used by the paper's
  research group in their public BEM code.
* ``nacaXXXX`` (symmetric 4-digit, 00tt): the NACA thickness polynomial with
  the closed-trailing-edge coefficient -0.1036:
  y_t = 5 tau (0.2969 sqrt(xi) - 0.1260 xi - 0.3516 xi^2 + 0.2843 xi^3
  - 0.1036 xi^4).

Chord stations are cosine-spaced on each surface, xi_k = (1 - cos(pi k/n))/2,
which refines the leading and trailing edges; the station nearest to each
hinge is moved onto it, so that hinges always sit on panel edges (the same
station on both surfaces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def half_thickness(section: str, thickness: float, xi: np.ndarray) -> np.ndarray:
    """Half thickness y_t/c of ``section`` at chord fractions ``xi`` in [0, 1]."""
    xi = np.clip(np.asarray(xi, dtype=float), 0.0, 1.0)
    name = section.lower()
    if name == "teardrop":
        r = 0.5 * thickness
        nose = np.sqrt(np.maximum(r * r - (xi - r) ** 2, 0.0))
        taper = r * (1.0 - xi) / (1.0 - r)
        return np.where(xi < r, nose, taper)
    if name.startswith("naca") and len(name) == 8 and name[4:6] == "00":
        return 5.0 * thickness * (0.2969 * np.sqrt(xi) - 0.1260 * xi - 0.3516 * xi**2
                                  + 0.2843 * xi**3 - 0.1036 * xi**4)
    raise ValueError(f"unknown section {section!r}: use 'teardrop' or a symmetric 'naca00tt'")


def chord_stations(n_per_side: int, hinges: tuple[float, ...] = ()) -> np.ndarray:
    """Cosine-spaced chord fractions 0 = xi_0 < ... < xi_n = 1, with the
    station nearest to each hinge position moved exactly onto it."""
    xi = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_per_side + 1) / n_per_side))
    for lam in hinges:
        k = int(np.argmin(np.abs(xi - lam)))
        if lam > 0.0 and k == 0:
            k = 1
        xi[k] = lam
    if np.any(np.diff(xi) <= 0.0):
        raise ValueError("hinges too close together for this panel count")
    return xi


@dataclass(frozen=True)
class FoilGeometry:
    """The undeformed foil, split into rigid elements at the hinges.

    Attributes
    ----------
    chord : c [m].
    xi_nodes : (N+1,) chord fraction of every node.
    nodes : (N+1, 2) body-frame node coordinates [m]; nodes[0] == nodes[N].
    hinges : chord fractions lambda_1 < lambda_2 < ... of the hinges.
    node_element : (N+1,) element owning each node; ``-1`` marks a node that
        sits exactly on a hinge (it follows the bisector of both elements).
    node_hinge : (N+1,) index of the hinge a hinge node sits on, else -1.
    panel_element : (N,) element owning each panel (by its mid-chord station).
    panel_thickness : (N,) local full thickness 2 y_t [m] at each panel's
        mid-chord station, used to shift collocation points inward.
    thickness_weights : (N+1, n_el) weights of the element angles that turn
        each node's thickness offset (see :func:`hinge_blend_weights`): one-hot
        away from the hinges, blended within a thickness of each hinge.
    """

    chord: float
    section: str
    thickness: float
    xi_nodes: np.ndarray
    nodes: np.ndarray
    hinges: tuple[float, ...]
    node_element: np.ndarray
    node_hinge: np.ndarray
    panel_element: np.ndarray
    panel_thickness: np.ndarray
    thickness_weights: np.ndarray

    @property
    def n_panels(self) -> int:
        return self.nodes.shape[0] - 1

    @property
    def n_elements(self) -> int:
        return len(self.hinges) + 1

    @property
    def breakpoints(self) -> np.ndarray:
        """Chord fractions of element boundaries: [0, lambda_1, ..., 1]."""
        return np.array([0.0, *self.hinges, 1.0])


def build_foil(chord: float, section: str, thickness: float, panels: int,
               hinges: tuple[float, ...] = ()) -> FoilGeometry:
    """Panel the foil with ``panels`` (even) panels, hinges on panel edges."""
    if panels % 2 or panels < 4:
        raise ValueError("panels must be an even number >= 4")
    n = panels // 2
    xi = chord_stations(n, tuple(hinges))
    yt = half_thickness(section, thickness, xi)
    # Clockwise: lower surface TE -> LE, then upper surface LE -> TE.
    xi_nodes = np.concatenate([xi[::-1], xi[1:]])
    y_nodes = np.concatenate([-yt[::-1], yt[1:]]) * chord
    y_nodes[0] = y_nodes[-1] = 0.0  # exactly closed, sharp trailing edge
    nodes = np.column_stack([xi_nodes * chord, y_nodes])

    bounds = np.array([0.0, *hinges, 1.0])
    node_hinge = np.full(xi_nodes.shape, -1, dtype=np.int64)
    for h, lam in enumerate(hinges):
        node_hinge[xi_nodes == lam] = h
    # Element e spans [bounds[e], bounds[e+1]); the TE belongs to the last one.
    node_element = np.clip(np.searchsorted(bounds, xi_nodes, side="right") - 1,
                           0, len(hinges))
    node_element[node_hinge >= 0] = -1
    xi_mid = 0.5 * (xi_nodes[:-1] + xi_nodes[1:])
    panel_element = np.clip(np.searchsorted(bounds, xi_mid, side="right") - 1, 0, len(hinges))
    panel_thickness = 2.0 * chord * half_thickness(section, thickness, xi_mid)
    weights = hinge_blend_weights(xi_nodes, node_element, node_hinge, tuple(hinges),
                                  half_thickness(section, thickness, np.array(hinges)))
    return FoilGeometry(chord=chord, section=section, thickness=thickness,
                        xi_nodes=xi_nodes, nodes=nodes, hinges=tuple(hinges),
                        node_element=node_element, node_hinge=node_hinge,
                        panel_element=panel_element, panel_thickness=panel_thickness,
                        thickness_weights=weights)


def hinge_blend_weights(xi_nodes, node_element, node_hinge, hinges, half_width):
    """Weights w (N+1, n_el) of the element angles by which each node's
    thickness offset turns: the node sits at P_e + R(theta_e) (x - x_e, 0)
    + R(w . theta) (0, y), its chord point on its own element e.

    Within a half-width l_h of hinge h (``half_width``, in chords: the local
    half thickness y_t/c there, at most 0.45 of the distance to the next
    hinge or end), the offset turns with w_own = 1/2 + |xi - lambda_h| / (2 l_h)
    of its own element's angle and the rest of the neighbour's: the bend is
    spread over one thickness, as a real fin's surface would be, instead of
    a kink at the hinge node, whose inner-side panels cross as soon as the
    panels are shorter than half the thickness times tan(bend / 2) (700
    panels on the paper's Fig. 2 foil folded at a 0.5 rad bend).  With the
    blend the inner surface would fold only beyond a 2 rad bend.  Away from hinges, and at a
    hinge at the leading edge (nothing ahead to blend with), w is one-hot;
    the hinge node itself takes 1/2 of each.  Mass, inertia and the chord
    line stay piecewise rigid.
    """
    n_el = len(hinges) + 1
    weights = np.zeros((xi_nodes.size, n_el))
    own = np.where(node_element >= 0, node_element, 0)
    weights[np.arange(xi_nodes.size), own] = 1.0
    bounds = np.array([0.0, *hinges, 1.0])
    for h, lam in enumerate(hinges):
        at = node_hinge == h
        weights[at] = 0.0
        weights[at, h] = weights[at, h + 1] = 0.5
        if lam <= 0.0:
            continue
        room = 0.45 * min(lam - bounds[h], bounds[h + 2] - lam)
        width = min(float(half_width[h]), room)
        near = (~at) & (np.abs(xi_nodes - lam) < width)
        for k in np.flatnonzero(near):
            e = node_element[k]
            other = h + 1 if e == h else h
            w_own = 0.5 + 0.5 * abs(xi_nodes[k] - lam) / width
            weights[k] = 0.0
            weights[k, e] = w_own
            weights[k, other] = 1.0 - w_own
    return weights


def section_area_properties(geometry: FoilGeometry) -> list[tuple[float, float, float]]:
    """Area A_e [m^2], first moment S_e [m^3] and second moment J_e [m^4] of
    each element's cross-section about its own leading hinge, along the chord
    (the section is symmetric, so the centroid lies on the chord line).

    Computed by Gauss quadrature of the half-thickness profile; multiply by
    the structure density for mass, static moment and moment of inertia.
    """
    bounds = geometry.breakpoints * geometry.chord
    xg, wg = np.polynomial.legendre.leggauss(64)
    props = []
    for e in range(geometry.n_elements):
        a, b = bounds[e], bounds[e + 1]
        if b - a <= 0.0:
            props.append((0.0, 0.0, 0.0))
            continue
        # Split at the teardrop's nose/taper junction so quadrature sees a smooth integrand.
        cuts = [a, b]
        r = 0.5 * geometry.thickness * geometry.chord
        if geometry.section.lower() == "teardrop" and a < r < b:
            cuts = [a, r, b]
        area = first = second = 0.0
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            x = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
            w = 0.5 * (hi - lo) * wg
            yt = geometry.chord * half_thickness(geometry.section, geometry.thickness, x / geometry.chord)
            thick = 2.0 * yt
            d = x - a
            area += np.sum(w * thick)
            first += np.sum(w * thick * d)
            # Rotational inertia of a thin strip of height 2 y_t at distance d.
            second += np.sum(w * thick * (d * d + thick * thick / 12.0))
        props.append((float(area), float(first), float(second)))
    return props
