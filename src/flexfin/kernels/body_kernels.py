"""Compiled kernels of the body's placement and of the generalized fluid
forces (:func:`flexfin.foil.body.body_state`, :func:`flexfin.foil.body.generalized_forces`).

Both run several times per fluid step (the predicted pose, every coupling
evaluation, the record), and their NumPy forms were ~30 small array
operations each: 0.08-0.2 ms of interpreter overhead per call at 150-700
panels.  The arithmetic is that of the NumPy forms, node by node, with
the equations in flexfin.foil.body's docstrings; sums are taken in the same
order except where noted (rounding-level differences only).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def place_body(le, le_vel, angles, rates, lengths, ref, rel, weights, shift):
    """Chain points, nodes and panels of the body for element orientations
    ``angles`` [rad] and rates [rad/s] (flexfin.foil.body's module docstring):

        P_0 = X_LE,  P_e = P_(e-1) + L_(e-1) u(theta_(e-1)),
        X_k = P_r + R(theta_r)(x_k, 0) + R(phi_k)(0, y_k),  phi_k = w_k . theta,

    velocities by the same chain rule; panel j joins nodes j, j+1, its
    collocation point shifted ``shift[j]`` [m] inside along the normal.
    Returns (pts, pvel, nodes, node_vel, mid, tangent, normal, length,
    panel_vel, colloc)."""
    n_el = angles.shape[0]
    n_nodes = rel.shape[0]
    pts = np.empty((n_el, 2))
    pvel = np.empty((n_el, 2))
    pts[0, 0] = le[0]
    pts[0, 1] = le[1]
    pvel[0, 0] = le_vel[0]
    pvel[0, 1] = le_vel[1]
    for e in range(1, n_el):
        c = math.cos(angles[e - 1])
        s = math.sin(angles[e - 1])
        pts[e, 0] = pts[e - 1, 0] + lengths[e - 1] * c
        pts[e, 1] = pts[e - 1, 1] + lengths[e - 1] * s
        pvel[e, 0] = pvel[e - 1, 0] - lengths[e - 1] * rates[e - 1] * s
        pvel[e, 1] = pvel[e - 1, 1] + lengths[e - 1] * rates[e - 1] * c
    nodes = np.empty((n_nodes, 2))
    node_vel = np.empty((n_nodes, 2))
    for k in range(n_nodes):
        r = ref[k]
        ax = math.cos(angles[r]) * rel[k, 0]
        ay = math.sin(angles[r]) * rel[k, 0]
        phi = 0.0
        phi_rate = 0.0
        for e in range(n_el):
            phi += weights[k, e] * angles[e]
            phi_rate += weights[k, e] * rates[e]
        bx = -math.sin(phi) * rel[k, 1]
        by = math.cos(phi) * rel[k, 1]
        nodes[k, 0] = pts[r, 0] + (ax + bx)
        nodes[k, 1] = pts[r, 1] + (ay + by)
        node_vel[k, 0] = pvel[r, 0] + rates[r] * (-ay) + phi_rate * (-by)
        node_vel[k, 1] = pvel[r, 1] + rates[r] * ax + phi_rate * bx
    # the trailing edge is one point
    nodes[n_nodes - 1, 0] = nodes[0, 0]
    nodes[n_nodes - 1, 1] = nodes[0, 1]
    node_vel[n_nodes - 1, 0] = node_vel[0, 0]
    node_vel[n_nodes - 1, 1] = node_vel[0, 1]
    n = n_nodes - 1
    mid = np.empty((n, 2))
    tangent = np.empty((n, 2))
    normal = np.empty((n, 2))
    length = np.empty(n)
    panel_vel = np.empty((n, 2))
    colloc = np.empty((n, 2))
    for j in range(n):
        dx = nodes[j + 1, 0] - nodes[j, 0]
        dy = nodes[j + 1, 1] - nodes[j, 1]
        ell = math.hypot(dx, dy)
        tx = dx / ell
        ty = dy / ell
        length[j] = ell
        tangent[j, 0] = tx
        tangent[j, 1] = ty
        normal[j, 0] = -ty
        normal[j, 1] = tx
        mx = 0.5 * (nodes[j + 1, 0] + nodes[j, 0])
        my = 0.5 * (nodes[j + 1, 1] + nodes[j, 1])
        mid[j, 0] = mx
        mid[j, 1] = my
        panel_vel[j, 0] = 0.5 * (node_vel[j + 1, 0] + node_vel[j, 0])
        panel_vel[j, 1] = 0.5 * (node_vel[j + 1, 1] + node_vel[j, 1])
        colloc[j, 0] = mx - shift[j] * (-ty)
        colloc[j, 1] = my - shift[j] * tx
    return pts, pvel, nodes, node_vel, mid, tangent, normal, length, panel_vel, colloc


@njit(cache=True, nogil=True, error_model="numpy")
def element_loads(nodes, chain_pts, angles, lengths, ref, rel, weights, panel_force):
    """Generalized fluid forces by virtual work (flexfin.foil.body.generalized_forces):
    each panel's force half on each end node (g_k), then per element

        F_e = sum_(r_k = e) g_k,
        M_e = sum_(r_k = e) a_k x g_k + sum_k w_ke b_k x g_k,
        Q_e = M_e + L_e u_e x sum_(j > e) F_j,

    a_k = (x_k) u(theta_r) the chord arm, b_k = X_k - P_r - a_k the
    thickness arm.  Returns (Q of the passive elements, F (n_el, 2), M (n_el,))."""
    n_nodes = nodes.shape[0]
    n_el = angles.shape[0]
    forces = np.zeros((n_el, 2))
    moments = np.zeros(n_el)
    for k in range(n_nodes):
        gx = 0.0
        gy = 0.0
        if k < n_nodes - 1:
            gx += 0.5 * panel_force[k, 0]
            gy += 0.5 * panel_force[k, 1]
        if k > 0:
            gx += 0.5 * panel_force[k - 1, 0]
            gy += 0.5 * panel_force[k - 1, 1]
        r = ref[k]
        ax = rel[k, 0] * math.cos(angles[r])
        ay = rel[k, 0] * math.sin(angles[r])
        bx = nodes[k, 0] - chain_pts[r, 0] - ax
        by = nodes[k, 1] - chain_pts[r, 1] - ay
        forces[r, 0] += gx
        forces[r, 1] += gy
        moments[r] += ax * gy - ay * gx
        b_x_g = bx * gy - by * gx
        for e in range(n_el):
            moments[e] += weights[k, e] * b_x_g
    q = np.empty(n_el - 1)
    behind_x = 0.0  # fluid force on the elements after e
    behind_y = 0.0
    for e in range(n_el - 1, -1, -1):
        if e > 0:
            q[e - 1] = moments[e] + lengths[e] * (math.cos(angles[e]) * behind_y
                                                  - math.sin(angles[e]) * behind_x)
        behind_x += forces[e, 0]
        behind_y += forces[e, 1]
    return q, forces, moments
