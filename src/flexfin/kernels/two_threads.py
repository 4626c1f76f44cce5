"""Two shares of a sum at once: the second in a worker thread, the first
in the calling thread.

The fast sums split their largest calls into two shares that write to
disjoint outputs or to accumulators of their own (the FMM's target
halves, the self walk's seed pairs, every other chunk of a body's
targets): compiled kernels that release the GIL (``nogil``), so that two
Python threads run them on two cores.  Numba's own parallel loops would
do the same, but each ``parallel=True`` kernel compiles its callees once
more into its parallel region: the FMM's and the body walks' two-share
kernels took 59 s of a cold compile after their one-thread twins, and
4 s as shares of the compiled one-thread pieces (measured on 2 cores,
each entry point called once on a few sources).  The numbers are those of the one-thread
order of the shares, whichever thread runs which share.

Where the calling thread may use fewer than two numba threads (a sweep's
worker given one core, ``numba.set_num_threads(1)``), or where it is the
worker thread itself, the shares run one after the other in the calling
thread.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numba

_state = threading.local()
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _mark_worker() -> None:
    _state.worker = True


def _forget_pool() -> None:
    """In a forked child: the parent's worker thread does not exist there,
    and its lock may have been held by another thread at the fork."""
    global _pool, _pool_lock
    _pool = None
    _pool_lock = threading.Lock()


os.register_at_fork(after_in_child=_forget_pool)


def _worker() -> ThreadPoolExecutor:
    """The worker thread's pool, made once per process (a forked child
    makes its own: :func:`_forget_pool`)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="flexfin-share",
                                       initializer=_mark_worker)
        return _pool


def spare_thread() -> bool:
    """True where a call from this thread may put a share on the worker."""
    return numba.get_num_threads() >= 2 and not getattr(_state, "worker", False)


def in_two(first, second):
    """``(first(), second())``: the two calls at once, ``second`` in the
    worker thread (module docstring), else one after the other here.  An
    error of either is raised after both have ended."""
    if not spare_thread():
        return first(), second()
    future = _worker().submit(second)
    try:
        a = first()
    except BaseException:
        future.exception()  # wait: the share may still write to shared arrays
        raise
    return a, future.result()
