"""Two shares of a sum at once (kernels.two_threads): where each share
runs, errors, and the fast sums' two-share calls giving the numbers of
one thread."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from flexfin.kernels import fmm, fmm_self, tree, two_threads
from flexfin.kernels.fmm_expansions import FMM_TOL

# the FMM's kernels are compiled in one worker (as in test_fast_sums.py)
pytestmark = pytest.mark.xdist_group("numba-fmm")


def _with_threads(n, fn):
    """fn() with the calling thread held to n numba threads."""
    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        return fn()
    finally:
        numba.set_num_threads(before)


def test_the_second_share_runs_in_the_worker_and_both_results_come_back():
    here = threading.get_ident()
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread: the shares run here one after the other")
    a, b = _with_threads(2, lambda: two_threads.in_two(threading.get_ident,
                                                        threading.get_ident))
    assert a == here and b != here
    # from the worker itself (a share that splits again) both run in the worker
    inner = two_threads._worker().submit(
        lambda: two_threads.in_two(threading.get_ident, threading.get_ident)).result()
    assert inner[0] == inner[1] != here


def test_one_numba_thread_runs_the_shares_here_in_order():
    here = threading.get_ident()
    calls = []
    out = _with_threads(1, lambda: two_threads.in_two(
        lambda: calls.append(("first", threading.get_ident())) or 1,
        lambda: calls.append(("second", threading.get_ident())) or 2))
    assert out == (1, 2)
    assert calls == [("first", here), ("second", here)]


def test_an_error_of_a_share_is_raised_after_both_have_ended():
    ended = threading.Event()

    def slow_second():
        ended.wait(0.05)
        ended.set()
        return 2

    def failing_first():
        raise ValueError("first share")

    with pytest.raises(ValueError, match="first share"):
        _with_threads(2, lambda: two_threads.in_two(failing_first, slow_second))
    assert ended.is_set()

    def failing_second():
        raise KeyError("second share")

    with pytest.raises(KeyError, match="second share"):
        _with_threads(2, lambda: two_threads.in_two(lambda: 1, failing_second))


def _sheet(n, seed):
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 12.0, n)
    nodes = np.column_stack([s, 0.3 * np.sin(2.0 * s) + 0.01 * rng.normal(size=n)])
    return nodes, 1e-3 * rng.normal(size=n)


def test_the_two_share_sums_give_the_one_thread_numbers_bit_for_bit():
    """Every fast sum that splits a large call in two shares: one numba
    thread (both shares here, one after the other) against two (the
    second share in the worker): the same bits."""
    nodes, gamma = _sheet(2600, 21)
    order = fmm.kd_order(nodes)
    w1, w2, mu = nodes[:-1], nodes[1:], 50.0 * gamma[1:]
    panel_order = fmm.panel_order(w1, w2)
    rng = np.random.default_rng(22)
    targets = np.column_stack([rng.uniform(0.0, 12.0, fmm._PARALLEL_FMM_TARGETS),
                               rng.uniform(-0.5, 0.5, fmm._PARALLEL_FMM_TARGETS)])
    assert not fmm.serial_fmm(targets.shape[0], w1.shape[0])
    body = np.column_stack([np.linspace(-1.0, 0.0, 401), 0.03 * np.sin(np.arange(401))])
    b1, b2 = body[:-1], body[1:]
    sigma, body_gamma = rng.normal(size=400), 1e-3 * rng.normal(size=400)
    assert nodes.shape[0] * b1.shape[0] >= tree._PARALLEL_BODY_PAIRS
    limits = tree._term_limits(1e-10)
    sums = {
        "vortex": lambda: fmm.vortex_velocity_fmm_in_order_parallel(
            targets, nodes, gamma, 0.01, FMM_TOL, order),
        "source": lambda: fmm.source_velocity_fmm(targets, w1, w2, mu, FMM_TOL),
        "potential": lambda: fmm.doublet_potential_fmm_in_order_parallel(
            targets, w1, w2, mu, FMM_TOL, panel_order),
        "potential and gradient": lambda: np.column_stack(
            fmm.doublet_potential_gradient_fmm_in_order_parallel(
                targets, w1, w2, mu, FMM_TOL, panel_order)),
        "self": lambda: fmm_self.vortex_self_fmm_in_order(nodes, gamma, 0.01, FMM_TOL, order),
        "roll-up": lambda: np.column_stack(fmm_self.rollup_velocity_fmm_in_order(
            nodes, gamma, 0.01, FMM_TOL, order, b1, b2, sigma, body_gamma, 1e-10)),
        "body walk": lambda: tree._walk_tree_in_two(nodes, b1, b2, sigma, body_gamma, 1e-10),
        "body walk near": lambda: tree._walk_near_tree_in_two(nodes, b1, b2, sigma, body_gamma,
                                                              1e-10, limits),
    }
    for name, call in sums.items():
        one = _with_threads(1, call)
        two = _with_threads(min(2, numba.config.NUMBA_NUM_THREADS), call)
        assert np.all(np.isfinite(one)), name
        assert np.array_equal(one, two), name
    # and the body walks in two shares give the one-share walk's numbers
    assert np.array_equal(sums["body walk"](),
                          tree._walk_tree_serial(nodes, b1, b2, sigma, body_gamma, 1e-10))
    assert np.array_equal(sums["body walk near"](),
                          tree._walk_near_tree_serial(nodes, b1, b2, sigma, body_gamma, 1e-10,
                                                      limits))


def test_a_forked_child_makes_its_own_worker():
    import os

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one numba thread: no worker")
    parent_pool = two_threads._worker()
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: both shares come back, the second from a new worker
        try:
            ok = _with_threads(2, lambda: two_threads.in_two(lambda: 1, lambda: 2)) == (1, 2)
            ok = ok and two_threads._pool is not parent_pool
            os.write(write, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.close(write)
    answer = os.read(read, 1)
    os.waitpid(pid, 0)
    os.close(read)
    assert answer == b"1"
