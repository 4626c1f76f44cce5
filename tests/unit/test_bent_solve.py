"""The bent foil's linear solve (PanelMethod._solve_bending): GMRES
preconditioned by the LU factors of an earlier matrix meets a direct solve
of the current matrix: residual <= 1e-13 of the right-hand side (2-norms,
the stopping rule, recomputed here), solution within 1e-11 (max norm,
relative: the matrices' condition numbers are 60-180, so a 1e-13 backward
error allows ~2e-11), and it reuses one factorization across many bent
poses (the reason it exists)."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from flexfin.fluid.dense_solve import _lu_factor, preconditioned_gmres, single_precision
from flexfin.fluid.panel_method import PanelMethod
from flexfin.foil.body import body_state, make_layout
from flexfin.foil.geometry import build_foil

# Compiles chain-solve and dense-solve kernels that `flexfin warmup` leaves
# out. All such tests run in one xdist worker (--dist loadgroup): each
# kernel then compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-chain")

BOUND = 1e-11  # forward error, relative
RESIDUAL = 1e-13  # backward error, relative (fluid._GMRES_TOL)


def _lu_preconditioner(m):
    """The single-precision LU factors of m, as the solver keeps them."""
    return single_precision(_lu_factor(m))


def _no_kutta(n):
    return np.zeros(n)


def test_gmres_with_a_nearby_preconditioner_meets_the_direct_solve():
    rng = np.random.default_rng(1)
    n = 300
    a_old = 0.5 * np.eye(n) + rng.normal(size=(n, n)) / n
    a_new = a_old + 1e-3 * rng.normal(size=(n, n)) / n
    b = rng.normal(size=n)
    x, iterations, converged = preconditioned_gmres(
        a_new, _no_kutta(n), _lu_preconditioner(a_old), b, 1e-13, 30)
    exact = np.linalg.solve(a_new, b)
    assert converged
    assert 1 <= iterations <= 6  # a 1e-3 change: a few iterations, not N
    assert np.max(np.abs(x - exact)) < BOUND * np.max(np.abs(exact))


def test_gmres_converged_means_the_true_residual_is_under_the_tolerance():
    """The stopping residual is built from the kept products A d_k, not a
    fresh product: recomputed afresh it must still meet the tolerance, over
    many systems and preconditioners of different quality."""
    rng = np.random.default_rng(4)
    n = 120
    for trial in range(20):
        a_old = 0.5 * np.eye(n) + rng.normal(size=(n, n)) / n
        a_new = a_old + 10.0 ** -(1 + trial % 4) * rng.normal(size=(n, n)) / n
        b = rng.normal(size=n) * 10.0 ** (trial % 5 - 2)
        x0 = None if trial % 2 else np.linalg.solve(a_old, b)
        x, _, converged = preconditioned_gmres(
            a_new, _no_kutta(n), _lu_preconditioner(a_old), b, RESIDUAL, 30, x0)
        assert converged
        assert np.linalg.norm(b - a_new @ x) <= 1.01 * RESIDUAL * np.linalg.norm(b)


def test_single_precision_factors_reproduce_the_matrix_to_single_precision():
    """_single_factors (LAPACK sgetrf of the float32 rounding): P L U equals
    the matrix to ~n eps_32 (here within 1e-5 of its largest entry), in the
    form GMRES takes (column-major float32, 1-based int32 pivots), and as a
    preconditioner of the matrix itself GMRES converges in a few iterations."""
    from flexfin.fluid.dense_solve import _single_factors

    rng = np.random.default_rng(5)
    n = 300
    a = 0.5 * np.eye(n) + rng.normal(size=(n, n)) / n
    lu, piv = _single_factors(a)
    assert lu.dtype == np.float32 and lu.flags.f_contiguous and piv.dtype == np.int32
    lower = np.tril(lu.astype(np.float64), -1) + np.eye(n)
    upper = np.triu(lu.astype(np.float64))
    pa = a.copy()
    for i, p in enumerate(piv - 1):  # the row swaps, in LAPACK's order
        pa[[i, p]] = pa[[p, i]]
    assert np.max(np.abs(lower @ upper - pa)) < 1e-5 * np.max(np.abs(a))
    b = rng.normal(size=n)
    x, iterations, converged = preconditioned_gmres(a, _no_kutta(n), (lu, piv), b, 1e-13, 30)
    assert converged and iterations <= 3
    assert np.max(np.abs(x - np.linalg.solve(a, b))) < BOUND * np.max(np.abs(x))


def test_gmres_reports_failure_when_the_preconditioner_is_far_off():
    rng = np.random.default_rng(2)
    n = 200
    a = 0.5 * np.eye(n) + rng.normal(size=(n, n)) / np.sqrt(n)
    b = rng.normal(size=n)
    _, iterations, converged = preconditioned_gmres(a, _no_kutta(n), _lu_preconditioner(np.eye(n)),
                                                    b, 1e-13, 5)
    assert not converged and iterations == 5


def test_gmres_from_an_exact_guess_stops_at_once():
    rng = np.random.default_rng(3)
    a = np.eye(50) + 0.1 * rng.normal(size=(50, 50))
    b = rng.normal(size=50)
    x0 = np.linalg.solve(a, b)
    x, iterations, converged = preconditioned_gmres(a, _no_kutta(50), _lu_preconditioner(np.eye(50)),
                                                    b, 1e-13, 10, x0)
    assert converged and iterations == 0 and np.array_equal(x, x0)


@pytest.mark.parametrize("panels", [300, 120])
def test_the_bent_solve_equals_a_direct_solve_over_a_bending_sequence(panels):
    """A hinge at 0.6 c bending through 0..6 deg in steps of 0.15 deg, with
    two coupling-like re-solves at each pose: every solution meets
    numpy's dense solve of that pose's matrix, its residual under 1e-13 of
    the right-hand side and its error under the condition number times
    that (every solve at 300 panels is a GMRES solve, those right after a
    factorization too: measured 1.5e-11 relative, max norm); at 300 panels one
    factorization serves many poses, at 120 each pose factorizes."""
    geometry = build_foil(0.1, "teardrop", 0.1, panels, (0.6,))
    layout = make_layout(geometry, 0.01)
    solver = PanelMethod(geometry, density=1000.0, speed=0.1)
    rng = np.random.default_rng(4)
    kutta_col = rng.normal(size=panels) * 0.01
    with threadpool_limits(limits=1, user_api="blas"):  # as in Simulation.run
        n_solves = _bend(solver, layout, kutta_col, rng, panels)
    gmres_solves, iterations, factorizations = solver.solve_stats
    if panels >= 250:
        assert factorizations < n_solves / 4  # 12 of 80 measured
        # every solve by GMRES, those right after a factorization (single
        # precision) with the fresh factors
        assert gmres_solves == n_solves
    else:
        assert factorizations == n_solves and gmres_solves == 0


def _bend(solver, layout, kutta_col, rng, panels):
    """Solve at each pose of the sequence; returns the number of solves."""
    n_solves = 0
    for k in range(40):
        for wiggle in (0.0, 1e-6):
            angle = np.radians(0.15 * k) + wiggle
            body = body_state(layout, np.zeros(2), np.zeros(2), np.array([0.0, angle]),
                              np.zeros(2))
            doublet, source, lu = solver.body_influence(body)
            assert lu is None  # a bent foil has no constant factors
            rhs = -(source @ rng.normal(size=panels))
            mu = solver._solve_dirichlet(doublet, lu, kutta_col, rhs, solver._last_mu)
            solver._last_mu = mu
            matrix = doublet + np.outer(kutta_col, solver._kutta_vector)
            exact = np.linalg.solve(matrix, rhs)
            assert np.linalg.norm(rhs - matrix @ mu) <= RESIDUAL * np.linalg.norm(rhs)
            # the forward error the backward error allows: kappa times it
            # (2-norms; kappa 60-180 here), plus the dense solve's own
            kappa = np.linalg.cond(matrix)
            assert np.linalg.norm(mu - exact) <= kappa * (RESIDUAL + 1e-15) * np.linalg.norm(exact)
            n_solves += 1
    return n_solves


def test_a_run_that_refactorizes_behind_gives_the_same_numbers_each_time(monkeypatch):
    """The bent foil's refactorizations run in a second thread and serve
    from a fixed step (fluid.FACTOR_AHEAD_STEPS), whatever the threads'
    timing: two runs give the same numbers to the bit, and a run that
    factorizes in place (no core to spare) the same to 1e-7.  The two
    differ only in which factors precondition the GMRES solves, each
    converged to 1e-13 of its right-hand side; a coupled run turns any
    such rounding-level change into ~1e-8 of its coefficients (measured
    1.9e-8 for a changed summation order, measured;
    1.5e-8 here), far under the issue's 1e-6."""
    import threading
    from pathlib import Path

    from flexfin.case import load_case
    from flexfin.fluid import panel_method as fluid
    from flexfin.fluid import rollup
    from flexfin.simulation.loop import Simulation

    root = Path(__file__).resolve().parents[2]
    case = load_case(root / "examples" / "one_hinge.toml").with_updates(
        {"foil.panels": 300, "solver.steps_per_cycle": 60, "solver.max_cycles": 1,
         "solver.min_cycles": 1})
    made = []
    single_factors = fluid._single_factors

    def counted(matrix):
        if threading.current_thread().name.startswith("flexfin-factor"):
            made.append(1)
        return single_factors(matrix)

    monkeypatch.setattr(fluid, "_single_factors", counted)
    monkeypatch.setattr(rollup, "_spare_core", lambda: True)
    runs = [Simulation(case).run(progress=False).metrics for _ in range(2)]
    assert len(made) >= 2  # each run refactorized behind at least once
    for key in ("Ct", "Cp", "eta"):
        assert runs[0][key] == runs[1][key]
    monkeypatch.setattr(rollup, "_spare_core", lambda: False)
    in_place = Simulation(case).run(progress=False).metrics
    for key in ("Ct", "Cp", "eta"):
        assert abs(in_place[key] - runs[0][key]) <= 1e-7 * abs(runs[0][key])
