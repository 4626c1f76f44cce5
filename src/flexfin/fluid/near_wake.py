"""The free wake next to the body during a coupled step: the frozen wake
(its potential at the step's first pose, moved to nearby poses to first
order, the panels next to the body summed exactly) and the branch cut of a
wake panel that crosses the body (fluid.py's Dirichlet condition needs a
single-valued potential on the body; docs/coupling.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexfin import kernels
from flexfin.kernels import compile_ahead


@dataclass(frozen=True)
class FrozenWake:
    """The free wake's potential and its gradient at points ``colloc``
    (from :meth:`PanelMethod.frozen_wake`)."""

    colloc: np.ndarray  # (N, 2) the points c0 [m]
    potential: np.ndarray  # (N,) phi_w(c0) [m^2/s], the panels not in ``near``
    gradient: np.ndarray  # (N, 2) grad phi_w(c0) [m/s], the same panels
    # (wake, indices) of the free panels summed exactly at every call, as
    # they lie then (the newest one's end rides on the Kutta panel), or None.
    near: tuple | None = None

    def potential_at(self, colloc: np.ndarray) -> np.ndarray:
        """phi_w at nearby points: the far panels to first order, the near
        ones exactly (see :meth:`PanelMethod.frozen_wake`)."""
        phi = self.potential + np.einsum("ij,ij->i", self.gradient, colloc - self.colloc)
        if self.near is not None:
            wake, index = self.near
            q1, q2, mu = wake.free_panels()
            q1, q2, mu = q1[index], q2[index], mu[index]
            phi = phi + kernels.doublet_potential_matrix(colloc, q1, q2) @ mu \
                + cut_correction(colloc, q1, q2, mu)
        return phi


# Free wake panels with an end point closer than this fraction of the body's
# length to a collocation point are summed exactly in each coupling
# evaluation, not by the frozen wake's Taylor expansion
# (PanelMethod.frozen_wake): beyond it the neglected term is below
# (2e-4 / 0.05)^2 ~ 2e-5 of a panel's potential for the iterates' motions.
_EXACT_WAKE_REACH = 0.05


def _extent(points: np.ndarray) -> float:
    """The largest side of the points' bounding box [m] (the body's length)."""
    return float(np.max(np.ptp(points, axis=0)))


def _near_panels(points: np.ndarray, q1: np.ndarray, q2: np.ndarray, reach: float) -> np.ndarray:
    """(M,) True for the panels (q1, q2) with an end point within ``reach``
    [m] of one of ``points`` (``kernels.panels_near_points``: only ends
    inside the points' bounding box grown by ``reach`` are measured, so a
    long wake costs O(M), not O(M N); 0.02 ms a call at 700 panels and a
    4800-panel wake, against 0.39 ms with a k-d tree of the points and
    numpy's box test)."""
    return kernels.panels_near_points(points, q1, q2, reach)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _cross_loop(a: np.ndarray, b: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """(C,) whether each segment a[i]-b[i] (C, 2) meets the closed polygon
    ``loop`` (K, 2), all pairs at once."""
    p, s = loop[None, :, :], (np.roll(loop, -1, axis=0) - loop)[None, :, :]
    r, a = (b - a)[:, None, :], a[:, None, :]
    den = _cross(r, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(p - a, s) / den
        u = _cross(p - a, r) / den
    return np.any((den != 0.0) & (t >= 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0), axis=1)


def _crosses_loop(a: np.ndarray, b: np.ndarray, loop: np.ndarray) -> bool:
    """Whether the segment a-b meets the closed polygon ``loop`` (K, 2)."""
    return bool(_cross_loop(a[None, :], b[None, :], loop)[0])


def cut_correction(points: np.ndarray, q1: np.ndarray, q2: np.ndarray,
                   mu: np.ndarray) -> np.ndarray:
    """(N,) the change [m^2/s] that moves the branch cut of every doublet
    panel (q1, q2, mu) whose segment crosses the closed polygon of
    ``points`` (the body's collocation points) off the body.

    A constant-strength doublet panel's velocity is that of its two end
    vortices; its potential jumps by mu across the segment, a cut that may
    lie anywhere between the ends.  A free wake panel stretched between two
    rolled-up vortices can sweep across the foil (measured: a 100 mm panel
    of a heaving 32-hinge plate, its cut through the TE region; the surface
    potential then jumped by mu between neighbouring panels, 784 m/s at the
    TE).  Its cut is moved onto the segment's two ends' rays to +x (or to
    -x where those meet the body): the points between the segment and the
    rays get -mu where that side is the panel's positive (phi above -
    phi below = mu, the normal rot90(q2 - q1)) side, +mu where it is the
    other.  The velocity field is unchanged; only the potential the body's
    Dirichlet condition sees is made single-valued on the body."""
    out = np.zeros(points.shape[0])
    if q1.shape[0] == 0:
        return out
    # one compiled pass over the panels (a step's whole free wake): those
    # whose box overlaps the body's, tested against its polygon (a cold
    # run may have it compiled on the second core: wait for it there)
    compile_ahead.wait_for(kernels.panels_across_loop)
    across = kernels.panels_across_loop(q1, q2, mu, points)
    if across.size == 0:
        return out
    far = 1e3 * float(np.max(points.max(axis=0) - points.min(axis=0)))
    for k in across:  # a panel across the body: rare, one at a time
        a, b = q1[k], q2[k]
        for d in (1.0, -1.0):
            ray = np.array([d * far, 0.0])
            if not (_crosses_loop(a, a + ray, points) or _crosses_loop(b, b + ray, points)):
                break
        else:
            continue  # no cut off the body this way: left as it is
        y0, y1 = sorted((a[1], b[1]))
        x_seg = a[0] + (points[:, 1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        between = (points[:, 1] >= y0) & (points[:, 1] < y1) & (d * (points[:, 0] - x_seg) > 0.0)
        positive_side = d * (b[1] - a[1]) < 0.0
        out[between] += -mu[k] if positive_side else mu[k]
    return out
