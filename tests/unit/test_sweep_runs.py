"""Running sweeps (flexfin.sweep, ``flexfin sweep``): the output folder,
the manifest and the combined Dataset, failures, resuming, worker
processes, schedulers, and the real solver.

Most tests run a stand-in solver (``sweep_stand_in.fake_runner``) so that
the sweep machinery itself is checked in milliseconds. The tests that run
the real solver use rigid foils as small as the solver allows.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from sweep_stand_in import (  # (tests/unit is on the path)
    FAIL_BUG,
    FAIL_SIMULATION,
    KILL_WORKER,
    TINY,
    fake_runner,
    freq_sweep,
    logged,
    runner_cli,
)

import flexfin
from flexfin.results.result import open_result
from flexfin.sweep import SweepError, open_sweep, plan_sweep, run_sweep

# --------------------------------------------------------------------------
# Running: files, manifest, the combined Dataset, failures, resuming
# --------------------------------------------------------------------------

def test_a_sweep_writes_one_file_per_case_and_a_combined_dataset(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0, FAIL_SIMULATION], name="demo")
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)

    assert ds.sizes == {"f": 3}
    assert ds["f"].values.tolist() == [1.0, 2.0, FAIL_SIMULATION]
    assert ds["status"].values.tolist() == ["done", "done", "failed"]
    assert ds["Ct"].values[:2].tolist() == [1.0, 2.0] and math.isnan(ds["Ct"].values[2])
    assert "SimulationError" in str(ds["error"].values[2])
    assert ds["error"].values[0] == ""
    assert ds.attrs["cases_run"] == 3

    manifest = json.loads((out / "cases.json").read_text())
    assert manifest["shape"] == [3] and len(manifest["cases"]) == 3
    assert (out / "sweep.toml").read_text().count("motion.frequency") >= 1
    assert "[solver]" in (out / "base.toml").read_text()

    # Each finished case: a NetCDF file with its provenance.
    plan = plan_sweep(spec)
    first = plan.cases[0]
    result = open_result(out / first.file)
    attrs = result.dataset.attrs
    assert attrs["case_toml"] == first.case_toml
    assert attrs["flexfin_version"] == flexfin.__version__
    assert isinstance(attrs["git_commit"], str) and attrs["git_commit"]
    assert json.loads(attrs["sweep_values_json"]) == {"f": 1.0}
    assert result.metrics["Ct"] == 1.0
    # The failed one: an error record, no result file.
    failed = plan.cases[2]
    record = json.loads((out / failed.error_file).read_text())
    assert record["kind"] == "simulation" and record["error_type"] == "SimulationError"
    assert "hinge angle" in record["message"] and record["values"] == {"f": FAIL_SIMULATION}
    assert not (out / failed.file).exists()
    # Reading the folder again gives the same (attributes aside).
    xr.testing.assert_equal(open_sweep(out), ds)


def test_a_rerun_skips_finished_cases_and_keeps_simulation_failures(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0, FAIL_SIMULATION, FAIL_BUG])
    run_sweep(spec, out, workers=0, runner=fake_runner)
    assert sorted(logged(fake_log)) == [1.0, 1.3, 1.7, 2.0]
    nc = sorted(out.glob("case-*.nc"))
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in nc}

    again = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert again.attrs["cases_run"] == 0 and again.attrs["cases_kept_failed"] == 2
    assert len(logged(fake_log)) == 4  # nothing ran again
    assert {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in nc} == stamps

    # --retry-failed runs the failed ones (only those) again.
    retried = run_sweep(spec, out, workers=0, runner=fake_runner, retry_failed=True)
    assert retried.attrs["cases_run"] == 2
    assert sorted(logged(fake_log)[4:]) == [FAIL_SIMULATION, FAIL_BUG]
    assert retried["status"].values.tolist() == ["done", "done", "failed", "failed"]

    # A grown grid runs only its new cases.
    grown = run_sweep(freq_sweep([1.0, 2.0, 3.0]), out, workers=0, runner=fake_runner)
    assert grown.attrs["cases_run"] == 1 and logged(fake_log)[-1] == 3.0
    assert grown["status"].values.tolist() == ["done"] * 3


def test_a_crashed_case_is_retried_and_a_finished_one_wins(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    plan = plan_sweep(spec)
    out.mkdir()
    # A worker that died leaves a "crash" record: the next run retries it.
    (out / plan.cases[0].error_file).write_text(json.dumps(
        {"kind": "crash", "message": "the worker process running this case died"}))
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert ds["status"].values.tolist() == ["done", "done"]
    assert not (out / plan.cases[0].error_file).exists()
    # A stale error record beside a finished file: the file counts.
    (out / plan.cases[1].error_file).write_text(json.dumps({"kind": "simulation",
                                                            "message": "old"}))
    assert open_sweep(out)["status"].values.tolist() == ["done", "done"]


def test_temporary_files_are_never_read_and_removed_by_the_next_run(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    plan = plan_sweep(spec)
    out.mkdir()
    # What a run killed while writing leaves behind.
    (out / (plan.cases[0].file + ".tmp")).write_bytes(b"half a file")
    (out / plan.cases[1].file).write_bytes(b"not a netcdf file")
    ds = run_sweep(spec, out, workers=0, runner=fake_runner)
    assert ds["status"].values.tolist() == ["done", "done"]
    assert sorted(logged(fake_log)) == [1.0, 2.0]  # the corrupt one ran again
    assert not list(out.glob("*.tmp"))


def test_only_one_sweep_writes_into_a_folder(tmp_path):
    fcntl = pytest.importorskip("fcntl")
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "a") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(SweepError, match="another flexfin sweep"):
            run_sweep(freq_sweep([1.0]), out, workers=0, runner=fake_runner)


def test_open_sweep_shows_missing_cases_and_refuses_other_folders(tmp_path, fake_log):
    out = tmp_path / "out"
    spec = freq_sweep([1.0, 2.0])
    run_sweep(spec, out, workers=0, runner=fake_runner)
    (out / plan_sweep(spec).cases[1].file).unlink()
    ds = open_sweep(out)
    assert ds["status"].values.tolist() == ["done", "missing"]
    assert math.isnan(ds["eta"].values[1]) and ds["eta"].values[0] == 0.5
    with pytest.raises(SweepError, match="not a sweep folder"):
        open_sweep(tmp_path)


def test_a_two_axis_grid_has_both_coordinates(tmp_path):
    spec = {"base": {**TINY, "hinge": [{"position": 0.4, "pi_k": 0.3}]},
            "axis": [{"key": "motion.frequency", "name": "f", "values": [1.0, 2.0, 3.0]},
                     {"key": "hinge[0].pi_k", "name": "pi_k", "values": [0.1, 0.5]}]}
    ds = run_sweep(spec, tmp_path / "out", workers=0, runner=fake_runner)
    assert ds["Ct"].dims == ("f", "pi_k")
    assert ds["Ct"].sel(f=2.0, pi_k=0.5).item() == 2.0
    assert ds["A"].sel(f=3.0, pi_k=0.1).item() == 0.1
    assert ds["pi_k"].attrs["keys"] == "hinge[0].pi_k"


def test_zipped_and_labelled_axes_give_coordinates(tmp_path):
    spec = {"base": {**TINY, "hinge": [{"position": 0.2, "pi_k": 0.3},
                                       {"position": 0.7, "pi_k": 0.3}]},
            "axis": [{"name": "pi_k", "zip": [
                {"key": "hinge[0].pi_k", "values": [0.1, 0.2]},
                {"key": "hinge[1].pi_k", "name": "rear", "values": [0.4, 0.5]}]},
                {"key": "motion.frequency", "name": "f", "values": [1.0, 2.0],
                 "labels": ["slow", "fast"]}]}
    ds = run_sweep(spec, tmp_path / "out", workers=0, runner=fake_runner)
    assert ds["Ct"].dims == ("pi_k", "f")
    assert ds["pi_k"].values.tolist() == [0.1, 0.2]
    assert ds["hinge0_pi_k"].values.tolist() == [0.1, 0.2]
    assert ds["rear"].dims == ("pi_k",) and ds["rear"].values.tolist() == [0.4, 0.5]
    assert ds["f"].values.tolist() == ["slow", "fast"]
    assert ds["f_value"].values.tolist() == [1.0, 2.0]
    assert ds["Ct"].sel(f="fast", pi_k=0.2).item() == 2.0
    assert ds["A"].sel(f="slow", pi_k=0.2).item() == 0.2


def test_the_progress_bar_is_quiet_off_a_terminal(tmp_path, capfd):
    run_sweep(freq_sweep([1.0, 2.0]), tmp_path / "a", workers=0, runner=fake_runner,
              progress=None)
    assert capfd.readouterr().err == ""  # pytest's stderr is not a terminal
    run_sweep(freq_sweep([1.0, 2.0]), tmp_path / "b", workers=0, runner=fake_runner,
              progress=True)
    err = capfd.readouterr().err
    assert "2/2" in err and "running=" in err and "failed=0" in err and "eta=" in err


def test_worker_processes_survive_a_case_that_kills_its_worker(tmp_path, fake_log):
    """A dying worker breaks the process pool; the sweep replaces the pool,
    finds the culprit by rerunning the suspects one at a time, records it
    as failed and finishes the rest, each finished case run once."""
    out = tmp_path / "out"
    values = [1.0, 2.0, KILL_WORKER, 3.0, 4.0]
    ds = run_sweep(freq_sweep(values), out, workers=2, runner=fake_runner)
    status = dict(zip(ds["f"].values.tolist(), ds["status"].values.tolist()))
    assert status == {1.0: "done", 2.0: "done", KILL_WORKER: "failed", 3.0: "done", 4.0: "done"}
    assert "died" in str(ds["error"].sel(f=KILL_WORKER).item())
    calls = logged(fake_log)
    finished_calls = [c for c in calls if c != KILL_WORKER]
    # A case that finished before its pool broke is not run again.
    assert sorted(set(finished_calls)) == [1.0, 2.0, 3.0, 4.0]
    nc = list(out.glob("case-*.nc"))
    assert len(nc) == 4 and all(open_result(p).metrics["eta"] == 0.5 for p in nc)


# --------------------------------------------------------------------------
# The real solver
# --------------------------------------------------------------------------

def test_a_sweep_gives_what_simulate_gives(tmp_path):
    from flexfin.case import case_from_dict
    from flexfin.simulation.loop import simulate

    spec = freq_sweep([2.0, 2.87])
    ds = run_sweep(spec, tmp_path / "out", workers=0)
    assert ds["status"].values.tolist() == ["done", "done"]
    direct = simulate(case_from_dict(TINY).with_updates({"motion.frequency": 2.87}),
                      progress=False)
    for key, value in direct.metrics.items():
        assert ds[key].sel(f=2.87).item() == pytest.approx(value, rel=1e-12, abs=1e-15)


def unused_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_an_unreachable_scheduler_fails_fast_with_exit_4(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[[axis]]\nkey = "motion.frequency"\nvalues = [1.0]\n')
    out = tmp_path / "out"
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o", str(out),
                           "--scheduler", f"tcp://127.0.0.1:{unused_port()}",
                           "--connect-timeout", "2"],
                          capture_output=True, text=True, timeout=60)
    elapsed = time.monotonic() - start
    assert proc.returncode == 4, proc.stderr
    # Gives up after the connect timeout instead of hanging until the 60 s
    # kill; the bound leaves a loaded machine room for start-up (11.6 s seen).
    assert elapsed < 30.0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scheduler error: cannot reach")
    assert "within 2 s" in lines[0], lines  # the --connect-timeout given
    assert not out.exists()  # refused before anything was written


def _alive_in_group(pgid: int) -> list[int]:
    """Processes (not zombies) of a process group, from /proc."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_killed_sweep_resumes_without_losing_or_redoing_a_case(tmp_path):
    """SIGKILL the command when some cases are done; the rerun completes the
    grid, leaves every finished file as it was and writes only the others."""
    n = 16
    sweep = tmp_path / "kill.toml"
    sweep.write_text(
        "[base.foil]\npanels = 40\n"
        "[base.solver]\nsteps_per_cycle = 20\nmax_cycles = 3\nmin_cycles = 3\n"
        f'[[axis]]\nname = "f"\nkey = "motion.frequency"\n'
        f"range = {{ start = 2.0, stop = 4.0, num = {n} }}\n")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "flexfin", "sweep", str(sweep), "-o", str(out),
               "--workers", "1"]
    with open(tmp_path / "first.log", "w") as log:
        proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(list(out.glob("case-*.nc"))) < 3:
            assert proc.poll() is None, "the sweep ended before it could be killed: " \
                + (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline, "no case finished in 120 s"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        # Its worker notices and exits by itself (nothing runs on, unseen).
        deadline = time.monotonic() + 15
        while _alive_in_group(proc.pid):
            assert time.monotonic() < deadline, "worker processes outlived the sweep"
            time.sleep(0.05)
    finally:
        for pid in _alive_in_group(proc.pid):
            os.kill(pid, signal.SIGKILL)

    finished = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns, p.stat().st_size)
                for p in out.glob("case-*.nc")}
    assert 3 <= len(finished) < n
    for name in finished:  # no corrupt file: every .nc opens
        assert np.isfinite(open_result(out / name).metrics["Ct"])
    assert open_sweep(out)["status"].values.tolist().count("done") == len(finished)

    # The same command again, in this process (typer's CliRunner).
    from flexfin.cli import app

    rerun = runner_cli().invoke(app, command[3:])
    assert rerun.exception is None or isinstance(rerun.exception, SystemExit), rerun.exception
    assert rerun.exit_code == 0, rerun.stderr
    assert f"({n - len(finished)} run now)" in rerun.stderr

    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns, p.stat().st_size)
             for p in out.glob("case-*.nc")}
    assert len(after) == n
    assert {k: after[k] for k in finished} == finished  # none lost, none rewritten
    assert not list(out.glob("*.tmp"))
    ds = open_sweep(out)
    assert ds["status"].values.tolist() == ["done"] * n
    assert np.isfinite(ds["Ct"].values).all()
    for name in after:
        with xr.open_dataset(out / name, engine="netcdf4") as one:
            assert "case_toml" in one.attrs
