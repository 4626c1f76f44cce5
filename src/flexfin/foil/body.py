"""The panels of the (possibly bent) foil in the lab frame.

The foil is a chain of rigid elements.  Element e starts at its leading
point P_e (P_0 is the leading edge, P_e for e >= 1 is hinge e) and has the
absolute orientation theta_e (counterclockwise).  A node owned by element e
with body coordinates (x, y) sits at

    X = P_e + R(theta_e) (x - lambda_e c, 0) + R(phi) (0, y),

phi = w . theta the angle of its thickness offset: theta_e away from the
hinges, blended between the two elements within about a thickness of a
hinge (:func:`flexfin.foil.geometry.hinge_blend_weights`; the node on the hinge
takes the bisector, (theta_h + theta_{h+1})/2), so the surface bends
smoothly over that length instead of folding at the hinge.  It moves with
V = V_{P_e} + theta_e' z x R(theta_e)(x - lambda_e c, 0) + phi' z x R(phi)(0, y).  Panel mid-points move with the mean velocity of
their end nodes (exact for a straight segment).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfin.foil.geometry import FoilGeometry
from flexfin.kernels.body_kernels import element_loads, place_body


@dataclass(frozen=True)
class BodyLayout:
    """Per-node data derived once from the geometry."""

    ref_point: np.ndarray  # (N+1,) index e of the chain point P_e each node hangs from
    rel: np.ndarray  # (N+1, 2) body-frame offset (x - x_e, y) of the node from that point [m]
    angle_weights: np.ndarray  # (N+1, n_el) thickness offset turns by weights @ theta
    element_lengths: np.ndarray  # (n_el,) [m]
    collocation_shift: np.ndarray  # (N,) inward shift of collocation points [m]


def make_layout(geometry: FoilGeometry, shift_fraction: float) -> BodyLayout:
    """Precompute how each node follows the element chain."""
    bounds = geometry.breakpoints * geometry.chord
    ref = np.where(geometry.node_element >= 0, geometry.node_element, geometry.node_hinge + 1)
    rel = geometry.nodes - np.column_stack([bounds[ref], np.zeros(ref.size)])
    return BodyLayout(ref_point=ref, rel=rel, angle_weights=geometry.thickness_weights,
                      element_lengths=np.diff(bounds),
                      collocation_shift=shift_fraction * geometry.panel_thickness)


@dataclass(frozen=True)
class BodyState:
    """Lab-frame panels of the foil at one instant (all lengths in m)."""

    nodes: np.ndarray  # (N+1, 2)
    node_vel: np.ndarray  # (N+1, 2) [m/s]
    mid: np.ndarray  # (N, 2) panel mid-points
    tangent: np.ndarray  # (N, 2) unit tangents, node j -> j+1
    normal: np.ndarray  # (N, 2) unit outward normals
    length: np.ndarray  # (N,)
    panel_vel: np.ndarray  # (N, 2) mid-point velocities [m/s]
    colloc: np.ndarray  # (N, 2) collocation points, shifted inside
    chain_points: np.ndarray  # (n_el, 2) P_e: leading edge, then hinges
    chain_vel: np.ndarray  # (n_el, 2)
    angles: np.ndarray  # (n_el,) absolute element orientations [rad]
    rates: np.ndarray  # (n_el,) [rad/s]

    @property
    def te(self) -> np.ndarray:
        return self.nodes[0]

    @property
    def te_bisector(self) -> np.ndarray:
        """Unit vector bisecting the trailing-edge wedge, pointing downstream."""
        b = self.tangent[-1] - self.tangent[0]
        return b / np.hypot(b[0], b[1])


def body_state(layout: BodyLayout, le: np.ndarray, le_vel: np.ndarray,
               angles: np.ndarray, rates: np.ndarray) -> BodyState:
    """Place the panels for element orientations ``angles`` and rates (the
    module docstring's equations; compiled, :func:`flexfin.kernels.body_kernels.place_body`)."""
    angles = np.ascontiguousarray(angles, dtype=float)
    rates = np.ascontiguousarray(rates, dtype=float)
    pts, pvel, nodes, node_vel, mid, tangent, normal, length, panel_vel, colloc = place_body(
        np.asarray(le, dtype=float), np.asarray(le_vel, dtype=float), angles, rates,
        layout.element_lengths, layout.ref_point, layout.rel, layout.angle_weights,
        layout.collocation_shift)
    return BodyState(nodes=nodes, node_vel=node_vel, mid=mid, tangent=tangent, normal=normal,
                     length=length, panel_vel=panel_vel, colloc=colloc, chain_points=pts,
                     chain_vel=pvel, angles=angles, rates=rates)


def generalized_forces(body: BodyState, layout: BodyLayout, panel_force: np.ndarray):
    """Generalized fluid forces on the element angles, by virtual work of
    the panel forces on the surface's own kinematics.

    A panel's velocity is the mean of its end nodes', so its force acts half
    on each node. With node k hanging from P_r (r its element), chord arm
    a_k = R(theta_r)(x - x_r, 0) and thickness arm b_k = R(phi_k)(0, y),
    its velocity is V_LE + sum_{j<r} L_j theta_j' z x u_j + theta_r' z x a_k
    + (w_k . theta') z x b_k, so the force g_k does the power g_k . V_k and

        Q_e = M_e + L_e u_e x sum_{j>e} F_j,
        F_e = sum_{r_k = e} g_k,
        M_e = sum_{r_k = e} a_k x g_k + sum_k w_ke b_k x g_k

    (F_e, M_e: the "force" and the "moment about P_e" of element e; with
    one-hot weights, the moment of its panels' forces).  Then
    sum_e Q_e theta_e' + (sum_e F_e) . V_LE is exactly the power of the
    panel forces on the body, blended hinge zones included.

    Returns Q for the passive elements (n_el - 1,), F (n_el, 2), M (n_el,)
    (compiled: :func:`flexfin.kernels.body_kernels.element_loads`).
    """
    return element_loads(body.nodes, body.chain_points, body.angles, layout.element_lengths,
                         layout.ref_point, layout.rel, layout.angle_weights,
                         np.ascontiguousarray(panel_force, dtype=float))
