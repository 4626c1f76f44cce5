"""The chain's trapezoidal sub-steps: the implicit equations of one sub-step
solved for all passive angles at once (docs/theory.md Sec. 4, "Time
integration").

Each sub-step of length h solves R(theta) = 0, R the left-hand side of
Eq. (4') minus the load, with the rates and accelerations from the Newmark
(average acceleration) relations, Eqs. (8)-(9),

    theta'' = (2/h)^2 (theta - theta_old) - (4/h) theta_old' - theta_old'',
    theta'  = (2/h) (theta - theta_old) - theta_old'.

``integrate`` (the default) takes Newton steps with the matrix

    A = (2/h)^2 I(theta_pred) + (2/h) C + K,

I the chain's inertia matrix at the predicted orientation (dense, symmetric
positive definite), factored once per sub-step (LDL^T); what A leaves out
(the change of I with the angles, the centripetal and Coriolis terms) is
O(h^2 theta'^2) of it, so a sub-step converges in two or three steps
however many elements there are, however stiff and light they are.

*Added mass in the sub-steps* (docs/coupling.md, "Added mass in the
structure").  Given an added-mass matrix M_a (n-1, n-1; zero size: none)
and reference accelerations a_ref at the step's two ends (linear between),
each sub-step solves instead

    R(theta) + M_a (theta'' - a_ref(t)) = 0,

the fluid's reaction to the part of the acceleration that the load,
known only at the fluid steps, cannot yet carry.  The Newton matrix gains
(2/h)^2 M_a.  Where theta'' = a_ref (at the coupled fixed point for one
sub-step) the term vanishes.  The time loop does not use these trapezoidal
sub-steps with added mass any more (only the Gauss-Seidel variant keeps
them): ``step_bdf_added`` takes one BDF2 step per fluid step instead, whose
numerical damping keeps the unresolved tail modes from growing
(docs/coupling.md, "Why graded plates stopped").

``integrate_gauss_seidel`` is the paper's Eq. 10: each angle from its own
equation with the latest values of the others, on the diagonal of A.  Its
sweeps converge at the rate of the elements' coupling, and not at all once
the chain's highest vacuum frequency is not resolved by the sub-step (many
short, light, stiff elements; measured: 100 sweeps without convergence
from N = 4 hinges of a uniform plate).  With one passive element the two
are the same computation, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from flexfin.kernels import jit_cache  # noqa: F401  (a stale numba cache dropped before any kernel loads)


@njit(cache=True)
def _joint_accelerations_into(th, dth, ddth, a0, lengths, ap):
    n = th.size
    ap[0, 0] = a0[0]
    ap[0, 1] = a0[1]
    for e in range(n - 1):
        c, s = math.cos(th[e]), math.sin(th[e])
        ap[e + 1, 0] = ap[e, 0] + lengths[e] * (-ddth[e] * s - dth[e] ** 2 * c)
        ap[e + 1, 1] = ap[e, 1] + lengths[e] * (ddth[e] * c - dth[e] ** 2 * s)


@njit(cache=True)
def _joint_accelerations(th, dth, ddth, a0, lengths):
    ap = np.empty((th.size, 2))
    _joint_accelerations_into(th, dth, ddth, a0, lengths, ap)
    return ap


@njit(cache=True)
def _tail_inertial_forces_into(th, dth, ddth, ap, mass, static, r):
    n = th.size
    r[n, 0] = 0.0
    r[n, 1] = 0.0
    for i in range(n - 1, -1, -1):
        c, s = math.cos(th[i]), math.sin(th[i])
        r[i, 0] = r[i + 1, 0] + mass[i] * ap[i, 0] + static[i] * (-ddth[i] * s - dth[i] ** 2 * c)
        r[i, 1] = r[i + 1, 1] + mass[i] * ap[i, 1] + static[i] * (ddth[i] * c - dth[i] ** 2 * s)


@njit(cache=True)
def _tail_inertial_forces(th, dth, ddth, ap, mass, static):
    """R_j = sum_{i >= j} m_i a_{G_i}; row n is zero."""
    r = np.empty((th.size + 1, 2))
    _tail_inertial_forces_into(th, dth, ddth, ap, mass, static, r)
    return r


@njit(cache=True)
def _residual_into(th, dth, ddth, a0, q, lengths, mass, static, inertia, stiff, damp,
                   ap, r, out):
    """:func:`chain_residual` into ``out``, with work arrays ap (n, 2) and
    r (n + 1, 2): the structure's inner loop allocates nothing."""
    n = th.size
    _joint_accelerations_into(th, dth, ddth, a0, lengths, ap)
    _tail_inertial_forces_into(th, dth, ddth, ap, mass, static, r)
    for e in range(1, n):
        ux, uy = math.cos(th[e]), math.sin(th[e])
        lhs = inertia[e] * ddth[e] + static[e] * (ux * ap[e, 1] - uy * ap[e, 0]) \
            + lengths[e] * (ux * r[e + 1, 1] - uy * r[e + 1, 0])
        lhs += stiff[e] * (th[e] - th[e - 1]) + damp[e] * (dth[e] - dth[e - 1])
        if e + 1 < n:
            lhs -= stiff[e + 1] * (th[e + 1] - th[e]) + damp[e + 1] * (dth[e + 1] - dth[e])
        out[e - 1] = lhs - q[e - 1]


@njit(cache=True)
def chain_residual(th, dth, ddth, a0, q, lengths, mass, static, inertia, stiff, damp):
    """Left-hand side of Eq. (4') minus Q for every passive element (index
    p = e - 1); all angle arrays cover every element, element 0 driven."""
    n = th.size
    out = np.empty(n - 1)
    _residual_into(th, dth, ddth, a0, q, lengths, mass, static, inertia, stiff, damp,
                   np.empty((n, 2)), np.empty((n + 1, 2)), out)
    return out


@njit(cache=True)
def _mass_diagonal_into(th, lengths, mass, static, inertia, zero, dd, ap, r, res, diag):
    """Diagonal of the inertia matrix at orientation th (work arrays given;
    ``zero`` must hold zeros, ``dd`` is overwritten)."""
    n = th.size
    a0 = zero[:2]
    q = zero[: n - 1]
    for f in range(1, n):
        dd[:] = 0.0
        dd[f] = 1.0
        # With zero rates, springs and load the residual is M dd.
        _residual_into(th, zero, dd, a0, q, lengths, mass, static, inertia, zero, zero,
                       ap, r, res)
        diag[f - 1] = res[f - 1]


@njit(cache=True)
def _mass_matrix(th, lengths, mass, static, inertia):
    n = th.size
    zero = np.zeros(max(n, 2))
    m = np.empty((n - 1, n - 1))
    ap = np.empty((n, 2))
    r = np.empty((n + 1, 2))
    res = np.empty(n - 1)
    for f in range(1, n):
        dd = np.zeros(n)
        dd[f] = 1.0
        _residual_into(th, zero[:n], dd, zero[:2], zero[: n - 1], lengths, mass, static,
                       inertia, zero[:n], zero[:n], ap, r, res)
        # element by element: an array assigned to a slice compiles numba's
        # shape-mismatch message (its string formatting, ~2 s of a first run)
        for p in range(n - 1):
            m[p, f - 1] = res[p]
    return m



@njit(cache=True)
def _newmark(th, th_old, dth_old, ddth_old, h, dth, ddth):
    """Rates and accelerations of the passive elements from their angles."""
    for f in range(1, th.size):
        ddth[f] = (2.0 / h) ** 2 * (th[f] - th_old[f]) - (4.0 / h) * dth_old[f] - ddth_old[f]
        dth[f] = (2.0 / h) * (th[f] - th_old[f]) - dth_old[f]


@njit(cache=True)
def _step_matrix(th, h, lengths, mass, static, inertia, stiff, damp, zero, dd, ap, r, res, a):
    """A = (2/h)^2 I(th) + (2/h) C + K into ``a`` (n-1, n-1)."""
    n = th.size
    for f in range(1, n):
        dd[:] = 0.0
        dd[f] = 1.0
        # With zero rates, springs and load the residual is I dd.
        _residual_into(th, zero[:n], dd, zero[:2], zero[: n - 1], lengths, mass, static,
                       inertia, zero[:n], zero[:n], ap, r, res)
        for p in range(n - 1):
            a[p, f - 1] = res[p]
    for p in range(n - 1):
        e = p + 1
        kk = stiff[e] + (stiff[e + 1] if e + 1 < n else 0.0)
        cc = damp[e] + (damp[e + 1] if e + 1 < n else 0.0)
        a[p, p] = a[p, p] * (2.0 / h) ** 2 + cc * (2.0 / h) + kk
        for q in range(p + 1, n - 1):
            off = 0.5 * (a[p, q] + a[q, p]) * (2.0 / h) ** 2
            if q == p + 1:
                off -= damp[e + 1] * (2.0 / h) + stiff[e + 1]
            a[p, q] = off
            a[q, p] = off


@njit(cache=True)
def _add_added_mass_matrix(a, added, h):
    """a += (2/h)^2 M_a (both symmetric)."""
    g = (2.0 / h) ** 2
    for p in range(added.shape[0]):
        for q in range(added.shape[1]):
            a[p, q] += g * added[p, q]


@njit(cache=True)
def _add_added_mass_force(res, ddth, added, acc_start, acc_end, frac):
    """res += M_a (theta'' - a_ref), a_ref linear from ``acc_start`` to
    ``acc_end`` across the fluid step (``frac`` of it done)."""
    n = added.shape[0]
    for p in range(n):
        s = 0.0
        for q in range(n):
            ref = (1.0 - frac) * acc_start[q] + frac * acc_end[q]
            s += added[p, q] * (ddth[q + 1] - ref)
        res[p] += s


@njit(cache=True)
def _ldl_factor(a):
    """In place: unit lower L below the diagonal, D on it (a = L D L^T)."""
    n = a.shape[0]
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k] * a[k, k]
        a[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k] * a[k, k]
            a[i, j] = s / d


@njit(cache=True)
def _ldl_solve(a, b):
    """Solve (L D L^T) x = b in place of b."""
    n = b.size
    for i in range(n):
        for k in range(i):
            b[i] -= a[i, k] * b[k]
    for i in range(n):
        b[i] = b[i] / a[i, i]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            b[i] -= a[k, i] * b[k]


@njit(cache=True)
def _begin_substep(m, ns, h, th, dth, ddth, th_old, dth_old, ddth_old, drv_th, drv_dth,
                   drv_ddth, q_start, q_end, q):
    """Start sub-step m of ns: the load interpolated to its end, the state
    saved, the driven element placed, the passive angles predicted at
    constant acceleration."""
    frac = (m + 1) / ns
    for p in range(q.size):
        q[p] = (1.0 - frac) * q_start[p] + frac * q_end[p]
    for e in range(th.size):  # (a loop: see _mass_matrix)
        th_old[e] = th[e]
        dth_old[e] = dth[e]
        ddth_old[e] = ddth[e]
    th[0] = drv_th[m + 1]
    dth[0] = drv_dth[m + 1]
    ddth[0] = drv_ddth[m + 1]
    for e in range(1, th.size):
        th[e] = th_old[e] + h * dth_old[e] + 0.5 * h * h * ddth_old[e]


@njit(cache=True)
def integrate_added(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0, q_start, q_end,
              lengths, mass, static, inertia, stiff, damp, dt, tol, max_iter,
              added, acc_start, acc_end):
    """Advance the chain over one fluid step of ``dt`` in ``ns`` sub-steps.

    th, dth, ddth : (n,) state at the step start (entry 0: driven element).
    drv_* : driven element's angle, rate, acceleration and LE acceleration at
        the ns + 1 sub-step times (rows 0..ns).
    q_start, q_end : (n-1,) generalized fluid forces at the step's two ends.
    added, acc_start, acc_end : the added mass M_a [kg m] and the reference
        accelerations [rad/s^2] of the module docstring (``added`` of shape
        (0, 0): none, the plain scheme).
    Returns the state at the step end and the largest Newton count used
    (``max_iter``: a sub-step that did not converge to ``tol`` [rad])."""
    ns = drv_th.size - 1
    h = dt / ns
    n = th.size
    th, dth, ddth = th.copy(), dth.copy(), ddth.copy()
    th_old, dth_old, ddth_old = np.empty(n), np.empty(n), np.empty(n)
    q, res = np.empty(n - 1), np.empty(n - 1)
    a = np.empty((n - 1, n - 1))
    ap, r = np.empty((n, 2)), np.empty((n + 1, 2))
    zero, dd = np.zeros(max(n, 2)), np.empty(n)
    with_added = added.shape[0] > 0
    worst = 0
    for m in range(ns):
        _begin_substep(m, ns, h, th, dth, ddth, th_old, dth_old, ddth_old, drv_th, drv_dth,
                       drv_ddth, q_start, q_end, q)
        a0 = drv_a0[m + 1]
        _step_matrix(th, h, lengths, mass, static, inertia, stiff, damp, zero, dd, ap, r, res, a)
        if with_added:
            _add_added_mass_matrix(a, added, h)
        _ldl_factor(a)
        count = 0
        while True:
            count += 1
            _newmark(th, th_old, dth_old, ddth_old, h, dth, ddth)
            _residual_into(th, dth, ddth, a0, q, lengths, mass, static, inertia, stiff, damp,
                           ap, r, res)
            if with_added:
                _add_added_mass_force(res, ddth, added, acc_start, acc_end, (m + 1) / ns)
            _ldl_solve(a, res)
            change = 0.0
            for p in range(n - 1):
                step = -res[p]
                th[p + 1] += step
                change = max(change, abs(step))
            if change < tol or count >= max_iter or not math.isfinite(change):
                break
        worst = max(worst, count)
        _newmark(th, th_old, dth_old, ddth_old, h, dth, ddth)
    return th, dth, ddth, worst


@njit(cache=True)
def integrate_gauss_seidel_added(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0, q_start, q_end,
              lengths, mass, static, inertia, stiff, damp, dt, tol, max_sweeps,
              added, acc_start, acc_end):
    """Advance the chain over one fluid step of ``dt`` in ``ns`` sub-steps.

    th, dth, ddth : (n,) state at the step start (entry 0: driven element).
    drv_* : driven element's angle, rate, acceleration and LE acceleration at
        the ns + 1 sub-step times (rows 0..ns).
    q_start, q_end : (n-1,) generalized fluid forces at the step's two ends.
    added, acc_start, acc_end : as for :func:`integrate_added` (its diagonal joins
        the sweeps' divisor).
    Returns the state at the step end and the largest sweep count used.
    """
    ns = drv_th.size - 1
    h = dt / ns
    n = th.size
    th = th.copy()
    dth = dth.copy()
    ddth = ddth.copy()
    th_old = np.empty(n)
    dth_old = np.empty(n)
    ddth_old = np.empty(n)
    q = np.empty(n - 1)
    diag = np.empty(n - 1)
    res = np.empty(n - 1)
    ap = np.empty((n, 2))
    r = np.empty((n + 1, 2))
    zero = np.zeros(max(n, 2))
    dd = np.empty(n)
    with_added = added.shape[0] > 0
    worst = 0
    for m in range(ns):
        _begin_substep(m, ns, h, th, dth, ddth, th_old, dth_old, ddth_old, drv_th, drv_dth,
                       drv_ddth, q_start, q_end, q)
        a0 = drv_a0[m + 1]
        _mass_diagonal_into(th, lengths, mass, static, inertia, zero, dd, ap, r, res, diag)
        for p in range(n - 1):
            e = p + 1
            kk = stiff[e] + (stiff[e + 1] if e + 1 < n else 0.0)
            cc = damp[e] + (damp[e + 1] if e + 1 < n else 0.0)
            diag[p] = diag[p] * (2.0 / h) ** 2 + cc * (2.0 / h) + kk
            if with_added:
                diag[p] += (2.0 / h) ** 2 * added[p, p]
        sweeps = 0
        while True:
            sweeps += 1
            change = 0.0
            for p in range(n - 1):
                e = p + 1
                _newmark(th, th_old, dth_old, ddth_old, h, dth, ddth)  # Eqs. (8)-(9)
                _residual_into(th, dth, ddth, a0, q, lengths, mass, static, inertia, stiff, damp,
                               ap, r, res)
                if with_added:
                    _add_added_mass_force(res, ddth, added, acc_start, acc_end, (m + 1) / ns)
                step = -res[p] / diag[p]
                th[e] += step
                change = max(change, abs(step))
            if change < tol or sweeps >= max_sweeps:
                break
        worst = max(worst, sweeps)
        _newmark(th, th_old, dth_old, ddth_old, h, dth, ddth)
    return th, dth, ddth, worst


@njit(cache=True)
def integrate(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0, q_start, q_end,
              lengths, mass, static, inertia, stiff, damp, dt, tol, max_iter):
    """:func:`integrate_added` without added mass (the plain scheme)."""
    none = np.zeros((0, 0))
    return integrate_added(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0, q_start, q_end,
                           lengths, mass, static, inertia, stiff, damp, dt, tol, max_iter,
                           none, q_start, q_start)


@njit(cache=True)
def integrate_gauss_seidel(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0, q_start, q_end,
                           lengths, mass, static, inertia, stiff, damp, dt, tol, max_sweeps):
    """:func:`integrate_gauss_seidel_added` without added mass (the
    paper's Eq. 10)."""
    none = np.zeros((0, 0))
    return integrate_gauss_seidel_added(th, dth, ddth, drv_th, drv_dth, drv_ddth, drv_a0,
                                        q_start, q_end, lengths, mass, static, inertia, stiff,
                                        damp, dt, tol, max_sweeps, none, q_start, q_start)


@njit(cache=True)
def step_bdf_added(th, dth, ddth, th_before, dth_before, drv_th, drv_dth, drv_ddth, drv_a0,
                   q_end, lengths, mass, static, inertia, stiff, damp, dt, tol, max_iter,
                   added, acc_ref, second_order):
    """One backward-difference step of the chain over a fluid step of ``dt``
    with the added mass in the structure (docs/coupling.md): solve

        R(theta_n) + M_a (theta_n'' - a_ref) = 0,
        theta_n'  = (c0 theta_n  + c1 theta_{n-1}  + c2 theta_{n-2})  / dt,
        theta_n'' = (c0 theta_n' + c1 theta_{n-1}' + c2 theta_{n-2}') / dt,

    BDF2 (c = 3/2, -2, 1/2; ``second_order``) or, at the first step, BDF1
    (c = 1, -1, 0): the same backward difference the pressure applies to
    d mu/dt, so at the coupled fixed point (a_ref = theta_n'') the added
    mass acts on the structure's own acceleration whatever M_a's error, and
    the step is that of the monolithic BDF scheme, L-stable: modes the
    fluid step does not resolve are damped, not kept at |z| = 1 as the
    trapezoid keeps them.

    th, dth, ddth : (n,) state at t_{n-1} (entry 0: driven element);
    th_before, dth_before : (n,) angles and rates at t_{n-2} (unused for
    BDF1); drv_* : the driven element at t_{n-1} and t_n (rows 0, 1);
    q_end : (n-1,) generalized fluid forces at t_n; added (n-1, n-1) [kg m]
    and acc_ref (n-1,) [rad/s^2].  Newton on theta_n with the matrix
    (c0/dt)^2 (I + M_a) + (c0/dt) C + K (:func:`_step_matrix` with
    h = 2 dt / c0).  Returns the state at t_n and the Newton count."""
    n = th.size
    if second_order:
        c0, c1, c2 = 1.5, -2.0, 0.5
    else:
        c0, c1, c2 = 1.0, -1.0, 0.0
    h_equiv = 2.0 * dt / c0
    new_th, new_dth, new_ddth = th.copy(), dth.copy(), ddth.copy()
    new_th[0], new_dth[0], new_ddth[0] = drv_th[1], drv_dth[1], drv_ddth[1]
    for e in range(1, n):
        new_th[e] = th[e] + dt * dth[e] + 0.5 * dt * dt * ddth[e]
    res = np.empty(n - 1)
    a = np.empty((n - 1, n - 1))
    ap, r = np.empty((n, 2)), np.empty((n + 1, 2))
    zero, dd = np.zeros(max(n, 2)), np.empty(n)
    a0 = drv_a0[1]
    _step_matrix(new_th, h_equiv, lengths, mass, static, inertia, stiff, damp, zero, dd, ap, r,
                 res, a)
    _add_added_mass_matrix(a, added, h_equiv)
    _ldl_factor(a)
    count = 0
    while True:
        count += 1
        _backward_rates(new_th, th, dth, th_before, dth_before, c0, c1, c2, dt, new_dth, new_ddth)
        _residual_into(new_th, new_dth, new_ddth, a0, q_end, lengths, mass, static, inertia,
                       stiff, damp, ap, r, res)
        _add_added_mass_force(res, new_ddth, added, acc_ref, acc_ref, 1.0)
        _ldl_solve(a, res)
        change = 0.0
        for p in range(n - 1):
            new_th[p + 1] -= res[p]
            change = max(change, abs(res[p]))
        if change < tol or count >= max_iter or not math.isfinite(change):
            break
    _backward_rates(new_th, th, dth, th_before, dth_before, c0, c1, c2, dt, new_dth, new_ddth)
    return new_th, new_dth, new_ddth, count


@njit(cache=True)
def _backward_rates(th, th1, dth1, th2, dth2, c0, c1, c2, dt, dth, ddth):
    """Passive rates and accelerations at t_n by the backward difference
    (c0, c1, c2) of the angles and of the rates (entry 0 untouched)."""
    for e in range(1, th.size):
        dth[e] = (c0 * th[e] + c1 * th1[e] + c2 * th2[e]) / dt
        ddth[e] = (c0 * dth[e] + c1 * dth1[e] + c2 * dth2[e]) / dt
