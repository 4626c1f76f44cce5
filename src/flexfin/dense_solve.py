"""Dense linear algebra of the panel system: LU factors by LAPACK (in double
or rounded to single precision, as a preconditioner) and right-preconditioned
GMRES with Givens rotations (the bent foil's solve, fluid.py)."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

def _lu_factor(a: np.ndarray):
    """LU factors of ``a`` (LAPACK getrf; scipy.linalg.lu_factor's checks
    and wrappers cost more than a 150 x 150 solve)."""
    lu, piv, info = sla.lapack.dgetrf(a)
    if info > 0:
        raise np.linalg.LinAlgError("the panel system is singular: check the foil's panels")
    return lu, piv


def _lu_solve(factors, b: np.ndarray) -> np.ndarray:
    """Solve with :func:`_lu_factor`'s factors, or those factors rounded to
    single precision (a preconditioner's: a single-precision answer, in
    double; sgetrs reads half the bytes and runs twice the lanes)."""
    lu, piv = factors
    if lu.dtype == np.float32:
        x, _ = sla.lapack.sgetrs(lu, piv, b.astype(np.float32))
        return x.astype(np.float64)
    x, _ = sla.lapack.dgetrs(lu, piv, b)
    return x


def preconditioned_gmres(apply_a, precondition, b: np.ndarray, tol: float, max_iter: int,
                         x0: np.ndarray | None = None):
    """Solve A x = b by right-preconditioned GMRES from ``x0`` (default
    M^-1 b, M the preconditioner; ``precondition(v)`` = M^-1 v).

    Krylov space of A M^-1 from the residual r0 = b - A x0, basis by
    modified Gram-Schmidt run twice (orthogonal to rounding).  The small
    least-squares problem min |beta e1 - H y| is kept triangular by Givens
    rotations applied as H grows (Saad 2003, Sec. 6.5.3): its residual
    estimate is the last entry of the rotated right-hand side, and y is one
    back-substitution when it is small enough.  Stops when the *true*
    residual |b - A x| <= tol |b| (checked whenever the estimate says so).
    That residual costs no product with A: with d_k = M^-1 v_k and the
    products w_k = A d_k kept as they come, x = x0 + sum_k y_k d_k has
    b - A x = r0 - sum_k y_k w_k exactly (in rounding, to ~1e-16 |A| |x|,
    far below the tolerance); an iterative solve of the bent foil takes one
    product fewer per solve (5.3 -> 4.3 at 700 panels, one hinge).

    Returns (x, iterations, converged)."""
    x = precondition(b) if x0 is None else x0.copy()
    r = b - apply_a(x)
    target = tol * np.linalg.norm(b)
    beta = np.linalg.norm(r)
    if beta <= target:
        return x, 0, True
    n = b.size
    basis = np.empty((max_iter + 1, n))
    directions = np.empty((max_iter, n))
    products = np.empty((max_iter, n))  # A directions[k], before orthogonalization
    tri = np.zeros((max_iter, max_iter))  # R of the rotated Hessenberg matrix
    cos, sin = np.zeros(max_iter), np.zeros(max_iter)
    g = np.zeros(max_iter + 1)  # the rotated beta e1
    g[0] = beta
    basis[0] = r / beta
    for k in range(max_iter):
        directions[k] = precondition(basis[k])
        products[k] = apply_a(directions[k])
        w = products[k].copy()
        h = np.zeros(k + 2)
        for _ in range(2):
            c = basis[:k + 1] @ w
            w -= c @ basis[:k + 1]
            h[:k + 1] += c
        h[k + 1] = np.linalg.norm(w)
        for i in range(k):  # the earlier rotations on the new column
            h[i], h[i + 1] = cos[i] * h[i] + sin[i] * h[i + 1], -sin[i] * h[i] + cos[i] * h[i + 1]
        radius = math.hypot(h[k], h[k + 1])
        cos[k], sin[k] = h[k] / radius, h[k + 1] / radius
        tri[:k, k] = h[:k]
        tri[k, k] = radius
        g[k + 1] = -sin[k] * g[k]
        g[k] = cos[k] * g[k]
        breakdown = h[k + 1] == 0.0
        if abs(g[k + 1]) <= target or breakdown or k == max_iter - 1:
            y = sla.solve_triangular(tri[:k + 1, :k + 1], g[:k + 1], check_finite=False)
            x_new = x + y @ directions[:k + 1]
            if np.linalg.norm(r - y @ products[:k + 1]) <= target:
                return x_new, k + 1, True
            if breakdown or k == max_iter - 1:
                return x_new, k + 1, False
        basis[k + 1] = w / h[k + 1]
    return x, max_iter, False
