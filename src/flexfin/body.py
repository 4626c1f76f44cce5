"""The panels of the (possibly bent) foil in the lab frame.

The foil is a chain of rigid elements.  Element e starts at its leading
point P_e (P_0 is the leading edge, P_e for e >= 1 is hinge e) and has the
absolute orientation theta_e (counterclockwise).  A node owned by element e
with body coordinates (x, y) sits at

    X = P_e + R(theta_e) (x - lambda_e c, 0) + R(phi) (0, y),

phi = w . theta the angle of its thickness offset: theta_e away from the
hinges, blended between the two elements within about a thickness of a
hinge (:func:`flexfin.geometry.hinge_blend_weights`; the node on the hinge
takes the bisector, (theta_h + theta_{h+1})/2), so the surface bends
smoothly over that length instead of folding at the hinge.  It moves with
V = V_{P_e} + theta_e' z x R(theta_e)(x - lambda_e c, 0) + phi' z x R(phi)(0, y).  Panel mid-points move with the mean velocity of
their end nodes (exact for a straight segment).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import FoilGeometry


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


def chain_points(le, le_vel, angles, rates, lengths):
    """Positions and velocities of the chain points P_e (LE, then hinges)."""
    n_el = angles.size
    pts = np.empty((n_el, 2))
    vel = np.empty((n_el, 2))
    pts[0] = le
    vel[0] = le_vel
    for e in range(1, n_el):
        c, s = np.cos(angles[e - 1]), np.sin(angles[e - 1])
        pts[e] = pts[e - 1] + lengths[e - 1] * np.array([c, s])
        vel[e] = vel[e - 1] + lengths[e - 1] * rates[e - 1] * np.array([-s, c])
    return pts, vel


def body_state(layout: BodyLayout, le: np.ndarray, le_vel: np.ndarray,
               angles: np.ndarray, rates: np.ndarray) -> BodyState:
    """Place the panels for element orientations ``angles`` and rates."""
    pts, pvel = chain_points(le, le_vel, angles, rates, layout.element_lengths)
    ref = layout.ref_point
    # Chord part along the node's own element, thickness part turned by the
    # (near a hinge, blended) angle of the layout's weights.
    c, s = np.cos(angles[ref]), np.sin(angles[ref])
    ax, ay = c * layout.rel[:, 0], s * layout.rel[:, 0]
    node_angle = layout.angle_weights @ angles
    node_rate = layout.angle_weights @ rates
    bx, by = -np.sin(node_angle) * layout.rel[:, 1], np.cos(node_angle) * layout.rel[:, 1]
    nodes = pts[ref] + np.column_stack([ax + bx, ay + by])
    node_vel = pvel[ref] + rates[ref][:, None] * np.column_stack([-ay, ax]) \
        + node_rate[:, None] * np.column_stack([-by, bx])
    nodes[-1] = nodes[0]  # the trailing edge is one point
    node_vel[-1] = node_vel[0]
    seg = nodes[1:] - nodes[:-1]
    length = np.hypot(seg[:, 0], seg[:, 1])
    tangent = seg / length[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    mid = 0.5 * (nodes[1:] + nodes[:-1])
    panel_vel = 0.5 * (node_vel[1:] + node_vel[:-1])
    colloc = mid - layout.collocation_shift[:, None] * normal
    return BodyState(nodes=nodes, node_vel=node_vel, mid=mid, tangent=tangent, normal=normal,
                     length=length, panel_vel=panel_vel, colloc=colloc, chain_points=pts,
                     chain_vel=pvel, angles=np.asarray(angles, float), rates=np.asarray(rates, float))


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

    Returns Q for the passive elements (n_el - 1,), F (n_el, 2), M (n_el,).
    """
    n_el = body.angles.size
    g = np.zeros((body.nodes.shape[0], 2))
    half = 0.5 * panel_force
    g[:-1] += half
    g[1:] += half
    ref = layout.ref_point
    u = np.column_stack([np.cos(body.angles), np.sin(body.angles)])
    a = layout.rel[:, 0][:, None] * u[ref]
    b = body.nodes - body.chain_points[ref] - a
    a_x_g = a[:, 0] * g[:, 1] - a[:, 1] * g[:, 0]
    b_x_g = b[:, 0] * g[:, 1] - b[:, 1] * g[:, 0]
    forces = np.column_stack([np.bincount(ref, g[:, 0], n_el), np.bincount(ref, g[:, 1], n_el)])
    moments = np.bincount(ref, a_x_g, n_el) + layout.angle_weights.T @ b_x_g
    # behind[e] = fluid force on the elements after e
    behind = np.vstack([np.cumsum(forces[::-1], axis=0)[::-1][1:], np.zeros((1, 2))])
    q = moments + layout.element_lengths * (u[:, 0] * behind[:, 1] - u[:, 1] * behind[:, 0])
    return q[1:], forces, moments
