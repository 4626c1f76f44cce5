"""Shared fixtures of the unit tests."""

from pathlib import Path

import pytest

TINY_CASE = """\
# A rigid foil, as small as the solver allows: seconds, not minutes.
[motion]
pitch_amplitude_deg = 5.0
[foil]
panels = 40
[solver]
steps_per_cycle = 20
max_cycles = 2
min_cycles = 1
"""


@pytest.fixture
def tiny_case(tmp_path) -> Path:
    """A case file of a rigid foil that runs in a fraction of a second."""
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_CASE)
    return path


@pytest.fixture
def fake_log(tmp_path, monkeypatch) -> Path:
    """The file where the sweep tests' stand-in solver
    (``sweep_stand_in.fake_runner``) logs each case's frequency, in every
    process."""
    path = tmp_path / "calls.log"
    monkeypatch.setenv("FLEXFIN_FAKE_LOG", str(path))
    return path


@pytest.fixture(scope="session")
def dask_cluster(tmp_path_factory):
    """A Dask scheduler and 2 single-thread workers on 127.0.0.1, as
    subprocesses (dask_cluster.Cluster), started once for the test process
    and stopped at its end. A task is tried twice (once again after its
    worker died); the stand-in solver logs into dask-calls.log of the run's
    base temporary folder. The tests that take it are in the xdist group
    "dask-cluster" (--dist loadgroup), so one worker starts it."""
    pytest.importorskip("distributed")
    from dask_cluster import Cluster

    cluster = Cluster(tmp_path_factory.mktemp("dask"), 2, env={
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
        "FLEXFIN_FAKE_LOG": str(tmp_path_factory.getbasetemp() / "dask-calls.log")})
    try:
        yield cluster
    finally:
        cluster.stop()
