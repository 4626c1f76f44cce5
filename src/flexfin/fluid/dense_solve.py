"""Dense linear algebra of the panel system: LU factors by LAPACK (in double
or rounded to single precision, as a preconditioner) and right-preconditioned
GMRES with Givens rotations (the bent foil's solve, fluid.py), compiled:
the products with the matrix by BLAS, the triangular solves by LAPACK's
sgetrs (scipy's Cython LAPACK, called from the compiled loop)."""

from __future__ import annotations

import math

import llvmlite.binding
import numpy as np
import scipy.linalg as sla
from numba import njit, types
from numba.extending import get_cython_function_address

from flexfin.kernels import jit_cache  # noqa: F401  (a stale numba cache dropped before any kernel loads)

# LAPACK sgetrs(trans, n, nrhs, a, lda, ipiv, b, ldb, info), every argument
# by reference (Fortran), from scipy's Cython LAPACK: a symbol by name (not
# a ctypes pointer), so that the kernels calling it can be cached.
llvmlite.binding.add_symbol("flexfin_sgetrs", get_cython_function_address(
    "scipy.linalg.cython_lapack", "sgetrs"))
_SGETRS = types.ExternalFunction("flexfin_sgetrs", types.void(*([types.voidptr] * 9)))

def _lu_factor(a: np.ndarray):
    """LU factors of ``a`` (LAPACK getrf; scipy.linalg.lu_factor's checks
    and wrappers cost more than a 150 x 150 solve)."""
    lu, piv, info = sla.lapack.dgetrf(a)
    if info > 0:
        raise np.linalg.LinAlgError("the panel system is singular: check the foil's panels")
    return lu, piv


def _inverse(a: np.ndarray) -> np.ndarray:
    """Explicit inverse of ``a`` (LAPACK getrf and getri), C-contiguous: a
    rigid foil's constant matrix, inverted once, so that each step's solves
    are products with it (BLAS gemv).  At 700 panels a step's two solves
    (the right-hand side and the Kutta column) take 0.09 ms so against
    0.56 ms by getrs with the LU factors (whose two triangular sweeps do
    not stream the factors as a product does); the inversion, ~3x a
    factorization, is paid once.  The forward error is of the same order
    as the LU solve's (kappa times rounding: the panel matrix's condition
    number is 60-180)."""
    lu, piv = _lu_factor(a)
    inverse, info = sla.lapack.dgetri(lu, piv)
    if info > 0:
        raise np.linalg.LinAlgError("the panel system is singular: check the foil's panels")
    return np.ascontiguousarray(inverse)


def _lu_solve(factors, b: np.ndarray) -> np.ndarray:
    """Solve with :func:`_lu_factor`'s factors (LAPACK getrs)."""
    lu, piv = factors
    x, _ = sla.lapack.dgetrs(lu, piv, b)
    return x


def _single_factors(matrix: np.ndarray):
    """LU factors of ``matrix`` rounded to single precision, factorized in
    single precision (LAPACK sgetrf: half the bytes and about half the time
    of dgetrf, and as good a preconditioner, :data:`fluid._GMRES_TOL`), in
    the form of :func:`single_precision`."""
    lu, piv, info = sla.lapack.sgetrf(np.asfortranarray(matrix, dtype=np.float32),
                                      overwrite_a=True)
    if info > 0:
        raise np.linalg.LinAlgError("the panel system is singular: check the foil's panels")
    return np.asfortranarray(lu), (piv + 1).astype(np.int32)


def single_precision(factors):
    """:func:`_lu_factor`'s factors rounded to single precision for
    :func:`preconditioned_gmres`: (LU column-major float32, 1-based int32
    pivots, as LAPACK's sgetrs takes them)."""
    lu, piv = factors
    return np.asfortranarray(lu, dtype=np.float32), (piv + 1).astype(np.int32)


@njit(cache=True, nogil=True, error_model="numpy")
def _solve_single(lu, piv1, b, work, out):
    """out = (P L U)^-1 b in single precision (sgetrs), b and out in double;
    ``work``: (n,) float32 scratch."""
    n = b.shape[0]
    for i in range(n):
        work[i] = np.float32(b[i])
    trans = np.array([78], dtype=np.uint8)  # "N"
    ints = np.array([n, 1, n, n, 0], dtype=np.int32)  # n, nrhs, lda, ldb, info
    _SGETRS(trans.ctypes, ints[0:].ctypes, ints[1:].ctypes, lu.ctypes, ints[2:].ctypes,
            piv1.ctypes, work.ctypes, ints[3:].ctypes, ints[4:].ctypes)
    for i in range(n):
        out[i] = np.float64(work[i])


@njit(cache=True, nogil=True, error_model="numpy")
def _copy_into(out, values):
    """out[:] = values, element by element: an array assigned to a slice or
    a row compiles numba's shape-mismatch message with its string
    formatting (seconds of a first run's compiling)."""
    for i in range(values.shape[0]):
        out[i] = values[i]


@njit(cache=True, nogil=True, error_model="numpy")
def _kutta_product(a, column, x, out):
    """out = (A + K e^T) x, e = e_(N-1) - e_0 (the explicit Kutta row)."""
    ax = a @ x
    ex = x[-1] - x[0]
    for i in range(out.shape[0]):
        out[i] = ax[i] + column[i] * ex


def preconditioned_gmres(a: np.ndarray, column: np.ndarray, pre, b: np.ndarray, tol: float,
                         max_iter: int, x0: np.ndarray | None = None):
    """Solve (A + K e^T) x = b (A (N, N), K = ``column``, e = e_(N-1) - e_0:
    the panel system with the explicit Kutta condition; ``column`` zero for
    a plain A x = b) by right-preconditioned GMRES from ``x0`` (default
    M^-1 b), M the LU factors ``pre`` of a nearby matrix in single
    precision (:func:`single_precision`).

    Krylov space of A M^-1 from the residual r0 = b - A x0, basis by
    classical Gram-Schmidt run twice (orthogonal to rounding).  The small
    least-squares problem min |beta e1 - H y| is kept triangular by Givens
    rotations applied as H grows (Saad 2003, Sec. 6.5.3): its residual
    estimate is the last entry of the rotated right-hand side, and y is one
    back-substitution when it is small enough.  Stops when the *true*
    residual |b - A x| <= tol |b| (checked whenever the estimate says so).
    That residual costs no product with A: with d_k = M^-1 v_k and the
    products w_k = A d_k kept as they come, x = x0 + sum_k y_k d_k has
    b - A x = r0 - sum_k y_k w_k exactly (in rounding, to ~1e-16 |A| |x|,
    far below the tolerance); an iterative solve of the bent foil takes one
    product fewer per solve (5.3 -> 4.3 at 700 panels, one hinge).  The
    whole iteration is one compiled call (:func:`_gmres`): in Python its
    small array operations cost ~0.05 ms an iteration and ~0.1 ms a solve
    at 700 panels, a fifth of the solve.

    Returns (x, iterations, converged)."""
    a = np.ascontiguousarray(a)
    column = np.ascontiguousarray(column, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if x0 is None:
        x0 = np.empty(b.size)
        _solve_single(pre[0], pre[1], b, np.empty(b.size, dtype=np.float32), x0)
    return _gmres(a, column, pre[0], pre[1], b, tol, max_iter, np.ascontiguousarray(x0))


@njit(cache=True, nogil=True, error_model="numpy")
def _rotated_column(basis, w, k, cos, sin, tri, g):
    """One Arnoldi step of GMRES: ``w`` orthogonalized against basis[:k+1]
    (twice, classical Gram-Schmidt), the new Hessenberg column h (k + 2,)
    rotated by the earlier Givens rotations and a new one (cos[k], sin[k]),
    stored in the triangle ``tri`` and applied to the rotated beta e1 ``g``;
    returns h (h[k + 1]: the norm of the new basis vector, before rotation)."""
    h = np.zeros(k + 2)
    for _ in range(2):
        c = basis[:k + 1] @ w
        w -= c @ basis[:k + 1]
        h[:k + 1] += c
    h[k + 1] = np.sqrt(np.dot(w, w))
    for i in range(k):  # the earlier rotations on the new column
        hi = cos[i] * h[i] + sin[i] * h[i + 1]
        h[i + 1] = -sin[i] * h[i] + cos[i] * h[i + 1]
        h[i] = hi
    radius = math.hypot(h[k], h[k + 1])
    cos[k] = h[k] / radius
    sin[k] = h[k + 1] / radius
    for i in range(k):
        tri[i, k] = h[i]
    tri[k, k] = radius
    g[k + 1] = -sin[k] * g[k]
    g[k] = cos[k] * g[k]
    return h


@njit(cache=True, nogil=True, error_model="numpy")
def _triangle_solve(tri, g, m):
    """y (m,) with tri[:m, :m] y = g[:m] (back-substitution)."""
    y = np.empty(m)
    for i in range(m - 1, -1, -1):
        acc = g[i]
        for j in range(i + 1, m):
            acc -= tri[i, j] * y[j]
        y[i] = acc / tri[i, i]
    return y


@njit(cache=True, nogil=True, error_model="numpy")
def _gmres(a, column, lu, piv1, b, tol, max_iter, x0):
    """:func:`preconditioned_gmres`' iteration."""
    n = b.shape[0]
    work = np.empty(n, dtype=np.float32)
    x = x0.copy()
    r = np.empty(n)
    _kutta_product(a, column, x, r)
    for i in range(n):
        r[i] = b[i] - r[i]
    target = tol * np.sqrt(np.dot(b, b))
    beta = np.sqrt(np.dot(r, r))
    if beta <= target:
        return x, 0, True
    basis = np.empty((max_iter + 1, n))
    directions = np.empty((max_iter, n))
    products = np.empty((max_iter, n))  # A directions[k], before orthogonalization
    tri = np.zeros((max_iter, max_iter))  # R of the rotated Hessenberg matrix
    cos = np.zeros(max_iter)
    sin = np.zeros(max_iter)
    g = np.zeros(max_iter + 1)  # the rotated beta e1
    g[0] = beta
    _copy_into(basis[0], r / beta)
    w = np.empty(n)
    for k in range(max_iter):
        _solve_single(lu, piv1, basis[k], work, directions[k])
        _kutta_product(a, column, directions[k], products[k])
        _copy_into(w, products[k])
        h = _rotated_column(basis, w, k, cos, sin, tri, g)
        breakdown = h[k + 1] == 0.0
        if abs(g[k + 1]) <= target or breakdown or k == max_iter - 1:
            m = k + 1
            y = _triangle_solve(tri, g, m)
            x_new = x + y @ directions[:m]
            residual = r - y @ products[:m]
            if np.sqrt(np.dot(residual, residual)) <= target:
                return x_new, m, True
            if breakdown or k == max_iter - 1:
                return x_new, m, False
        _copy_into(basis[k + 1], w / h[k + 1])
    return x, max_iter, False


@njit(cache=True, nogil=True, error_model="numpy")
def _apply_blocks(inverses, starts, offsets, z, scale, v, out):
    """out = M^-1 v for the block-diagonal M of a school's system
    (:func:`block_gmres`): block b (rows offsets[b] .. offsets[b + 1]) is
    its kept inverse D_bb^-1 (row-major at ``inverses[starts[b]:]``) with
    its own Kutta column by Sherman-Morrison,
    y - z_b (y_last - y_first) scale_b, y = D_bb^-1 v_b, z_b = D_bb^-1 K_b,
    scale_b = 1 / (1 + z_b,last - z_b,first)."""
    for b in range(offsets.shape[0] - 1):
        o = offsets[b]
        n = offsets[b + 1] - o
        block = inverses[starts[b]:starts[b] + n * n].reshape((n, n))
        y = block @ v[o:o + n]
        s = (y[n - 1] - y[0]) * scale[b]
        for i in range(n):
            out[o + i] = y[i] - z[o + i] * s


def block_gmres(a: np.ndarray, inverses: np.ndarray, starts: np.ndarray, offsets: np.ndarray,
                z: np.ndarray, scale: np.ndarray, b: np.ndarray, tol: float, max_iter: int,
                x0: np.ndarray | None = None):
    """Solve A x = b (A (N, N) a school's whole system, the Kutta columns
    in it) by GMRES right-preconditioned by the block-diagonal M of each
    body's own block (:func:`_apply_blocks`: its kept D_bb^-1 and its own
    Kutta column), from ``x0`` (default M^-1 b).  The iteration of
    :func:`preconditioned_gmres` (classical Gram-Schmidt twice, Givens
    rotations, the true residual |b - A x| <= tol |b| checked from the kept
    products).  M^-1 A - I holds the blocks between bodies and the other
    bodies' Kutta columns: smooth, of low numerical rank (measured, 150
    panels a body, from the last step's solution: 5.6 iterations a solve
    to 1e-14 for a side-by-side pair 1 chord apart, 6.0 for a tandem, 6.4
    for a hinged pair).  Returns (x, iterations, converged)."""
    a = np.ascontiguousarray(a)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if x0 is None:
        x0 = np.empty(b.size)
        _apply_blocks(inverses, starts, offsets, z, scale, b, x0)
    return _block_gmres(a, inverses, starts, offsets, z, scale, b, tol, max_iter,
                        np.ascontiguousarray(x0, dtype=np.float64))


@njit(cache=True, nogil=True, error_model="numpy")
def _block_gmres(a, inverses, starts, offsets, z, scale, b, tol, max_iter, x0):
    """:func:`block_gmres`' iteration (that of :func:`_gmres`, another
    preconditioner and no separate Kutta column)."""
    n = b.shape[0]
    x = x0.copy()
    r = b - a @ x
    target = tol * np.sqrt(np.dot(b, b))
    beta = np.sqrt(np.dot(r, r))
    if beta <= target:
        return x, 0, True
    basis = np.empty((max_iter + 1, n))
    directions = np.empty((max_iter, n))
    products = np.empty((max_iter, n))
    tri = np.zeros((max_iter, max_iter))
    cos = np.zeros(max_iter)
    sin = np.zeros(max_iter)
    g = np.zeros(max_iter + 1)
    g[0] = beta
    _copy_into(basis[0], r / beta)
    w = np.empty(n)
    for k in range(max_iter):
        _apply_blocks(inverses, starts, offsets, z, scale, basis[k], directions[k])
        _copy_into(products[k], a @ directions[k])
        _copy_into(w, products[k])
        h = _rotated_column(basis, w, k, cos, sin, tri, g)
        breakdown = h[k + 1] == 0.0
        if abs(g[k + 1]) <= target or breakdown or k == max_iter - 1:
            m = k + 1
            y = _triangle_solve(tri, g, m)
            x_new = x + y @ directions[:m]
            residual = r - y @ products[:m]
            if np.sqrt(np.dot(residual, residual)) <= target:
                return x_new, m, True
            if breakdown or k == max_iter - 1:
                return x_new, m, False
        _copy_into(basis[k + 1], w / h[k + 1])
    return x, max_iter, False
