"""Optimization files that would give a wrong optimum or a broken folder,
refused in one line: two variables on one case value, a bound that
overflows to inf, a variable named like a metric or a history field,
a result folder holding symbolic links, a full disk."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import flexfin
from flexfin.cli import app
from flexfin.optimize import OptimizeError
from flexfin.optimize.driver import load_problem

# The linear model's per-evaluation LinearRangeWarning (outside its range of
# validity, docs/linear.md) is not what these tests look at.
pytestmark = pytest.mark.filterwarnings("ignore::flexfin.errors.LinearRangeWarning")

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BASE = str(EXAMPLES / "one_hinge.toml")


def graded_base() -> dict:
    base = flexfin.load_case(BASE).to_dict()
    del base["hinge"]
    base["foil"]["panels"] = 60
    base["beam"] = {"start": 0.2, "hinges": 3, "S": 0.5, "profile": "table",
                    "table": [[0.2, 1.0], [0.6, 1.0], [1.0, 1.0]]}
    return base


def spec_with(variables, constraints=(), base=BASE, goal="eta_actuator"):
    return {"name": "t", "base": base, "set": {"foil": {"panels": 60}},
            "variable": list(variables),
            "objective": {"maximize": goal, "constraints": list(constraints)},
            "optimizer": {"model": "linear", "budget": 20, "seed": 1}}


PI_K = {"key": "hinge[0].pi_k", "min": 0.05, "max": 1.0}


@pytest.mark.parametrize("keys", [("beam.table[1]", "beam.table[01]"),
                                  ("beam.table[2]", "beam.table[002]")])
def test_two_variables_on_one_table_point_are_refused(keys):
    variables = [{"key": k, "min": 0.2, "max": 2.0} for k in keys]
    with pytest.raises(OptimizeError) as err:
        load_problem(spec_with(variables, base=graded_base(), goal="Ct"))
    text = str(err.value)
    assert "\n" not in text and "set the same case value" in text
    assert repr(keys[0]) in text and repr(keys[1]) in text


def test_hinge_keys_written_two_ways_are_refused_and_distinct_points_accepted():
    with pytest.raises(OptimizeError, match="set the same case value"):
        load_problem(spec_with([PI_K, {"key": "hinge[00].pi_k", "min": 0.1, "max": 0.5}]))
    with pytest.raises(OptimizeError, match="set the same case value"):
        load_problem(spec_with([PI_K, {"key": "hinge[*].stiffness", "min": 0.1, "max": 0.5}]))
    problem, _ = load_problem(spec_with(
        [{"key": "beam.table[1]", "min": 0.2, "max": 2.0},
         {"key": "beam.table[2]", "min": 0.2, "max": 2.0}], base=graded_base(), goal="Ct"))
    assert [v.key for v in problem.variables] == ["beam.table[1]", "beam.table[2]"]


@pytest.mark.parametrize("constraint", ["Ct >= 1e400", "Ct <= -1e400", "A <= 2e308"])
def test_a_constraint_bound_that_overflows_is_refused(constraint):
    with pytest.raises(OptimizeError) as err:
        load_problem(spec_with([PI_K], [constraint]))
    text = str(err.value)
    assert "\n" not in text and "objective.constraints" in text
    assert "not a finite number (allowed: |bound| <= 1.798e+308)" in text
    load_problem(spec_with([PI_K], ["Ct >= 1e300"]))  # large, finite: accepted


@pytest.mark.parametrize("name", ["Ct", "eta_actuator", "Cp_damping", "status", "case_id",
                                  "feasible", "model", "cycles", "deflection_amplitude_0"])
def test_a_variable_named_like_a_metric_or_a_history_field_is_refused(name):
    variable = PI_K | {"name": name}
    with pytest.raises(OptimizeError) as err:
        load_problem(spec_with([variable]))
    text = str(err.value)
    assert "\n" not in text and "variable[0].name" in text
    assert f"name {name!r} is taken by a metric or a history field" in text


def test_history_keeps_a_metric_apart_from_a_variable_of_its_name(tmp_path):
    """Past the load-time refusal (a run fact a later solver adds): the
    variable keeps its name, the metric becomes metric_<name>, and
    history.nc opens with both as numbers."""
    import xarray as xr

    from flexfin.optimize.evaluate import Evaluation
    from flexfin.optimize.output import history_dataset
    from flexfin.optimize.search import Record, SearchOutcome

    problem, _ = load_problem(spec_with([PI_K | {"name": "newfact"}]))
    ev = Evaluation("case-1", "linear", {"newfact": 0.3}, "done", {"Ct": 1.5, "newfact": 7.0,
                                                                    "status": 2.0})
    outcome = SearchOutcome([Record("search", 0, 0, ev, True, 0.0)], None, [], [], True, None)
    ds = history_dataset(problem, outcome, {})
    ds.to_netcdf(tmp_path / "h.nc", engine="netcdf4")
    back = xr.open_dataset(tmp_path / "h.nc", engine="netcdf4")
    assert back["newfact"].values.tolist() == [0.3]
    assert back["metric_newfact"].values.tolist() == [7.0]
    assert back["status"].values.tolist() == ["done"]
    assert back["metric_status"].values.tolist() == [2.0]
    back.close()


# --------------------------------------------------------------------------
# The result folder: symbolic links, a full disk
# --------------------------------------------------------------------------

def opt_file(folder: Path, budget: int = 20) -> Path:
    path = folder / "opt.toml"
    path.write_text(f'name = "t"\nbase = "{BASE}"\n[set]\nfoil = {{ panels = 60 }}\n'
                    '[[variable]]\nkey = "hinge[0].pi_k"\nmin = 0.05\nmax = 1.0\n'
                    f'[objective]\nmaximize = "eta_actuator"\n[optimizer]\nbudget = {budget}\n')
    return path


@pytest.mark.parametrize("name", ["evaluations.jsonl", "history.nc", "cases"])
def test_a_symbolic_link_in_the_result_folder_is_refused_and_its_target_untouched(
        tmp_path, name):
    outside = tmp_path / "outside"
    outside.mkdir() if name == "cases" else outside.write_text("mine\n")
    out = tmp_path / "o"
    first = CliRunner().invoke(app, ["optimize", str(opt_file(tmp_path)), "-o", str(out),
                                     "--no-figures", "-q"])
    assert first.exit_code == 0, first.output
    target = out / name
    if target.is_dir():
        import shutil

        shutil.rmtree(target)
    elif target.exists():
        target.unlink()
    target.symlink_to(outside)
    result = CliRunner().invoke(app, ["optimize", str(opt_file(tmp_path)), "-o", str(out),
                                      "--no-figures", "-q"])
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, result.output
    assert f"{target} is a symbolic link" in lines[0]
    assert outside.is_dir() and not list(outside.iterdir()) if name == "cases" \
        else outside.read_text() == "mine\n"


def test_the_journal_is_appended_whole_lines_or_not_at_all(tmp_path, monkeypatch):
    """A full disk in the middle of an append: the journal is cut back to
    its former end (no half line for the next append to glue onto)."""
    import errno
    import os

    from flexfin.optimize.evaluate import append_lines

    journal = tmp_path / "evaluations.jsonl"
    append_lines(journal, '{"a": 1}\n')
    real_write = os.write

    def full(fd, data):
        real_write(fd, data[:5])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", full)
    with pytest.raises(OSError):
        append_lines(journal, '{"b": 2}\n{"c": 3}\n')
    monkeypatch.setattr(os, "write", real_write)
    assert journal.read_text() == '{"a": 1}\n'
    link = tmp_path / "link.jsonl"
    link.symlink_to(journal)
    with pytest.raises(OSError):
        append_lines(link, '{"d": 4}\n')
    assert journal.read_text() == '{"a": 1}\n'


@pytest.mark.parametrize("leave_kib, figures", [(6, False), (24, False), (90, True)])
def test_optimize_onto_a_full_disk_says_one_line_exits_1_and_leaves_no_half_file(
        tmp_path, leave_kib, figures):
    """A tmpfs filled but for a few KiB: the manifest (6), the journal or
    history.nc (24), a figure (90) cannot be written. (history.nc written by
    HDF5 itself onto a full disk could end in a segmentation fault.)"""
    import subprocess
    import sys

    import xarray as xr
    from test_sweep_faults import fill, mounted_tmpfs

    spec = opt_file(tmp_path)
    with mounted_tmpfs(tmp_path / "disk", "1m") as disk:
        fill(disk, leave_kib * 1024)
        out = disk / "o"
        proc = subprocess.run([sys.executable, "-m", "flexfin", "optimize", str(spec), "-o",
                               str(out), "-q"] + ([] if figures else ["--no-figures"]),
                              capture_output=True, text=True, timeout=300)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 1, proc.stderr
        assert len(lines) == 1 and "No space left on device" in lines[0], lines
        assert lines[0].startswith("error: cannot write"), lines
        names = [p.name for p in out.iterdir()] if out.exists() else []
        assert not [n for n in names if n.endswith(".tmp")], names
        for line in (out / "evaluations.jsonl").read_text().splitlines() \
                if "evaluations.jsonl" in names else []:
            json.loads(line)
        if "history.nc" in names:
            xr.open_dataset(out / "history.nc", engine="netcdf4").close()
        if "best.toml" in names:
            flexfin.load_case(out / "best.toml")
        if "summary.json" in names:
            json.loads((out / "summary.json").read_text())


def test_optimize_gives_up_on_an_unreachable_scheduler_after_its_connect_timeout(tmp_path):
    """--connect-timeout reaches the connection: exit 4 in one line that
    names the time given."""
    import socket

    pytest.importorskip("distributed")
    spec = opt_file(tmp_path)
    spec.write_text(spec.read_text() + 'model = "nonlinear"\n')  # into [optimizer]
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    out = tmp_path / "o"
    result = CliRunner().invoke(app, ["optimize", str(spec), "-o", str(out), "-q",
                                      "--scheduler", f"tcp://127.0.0.1:{port}",
                                      "--connect-timeout", "0.5"])
    assert result.exit_code == 4, result.output
    assert "cannot reach the Dask scheduler" in result.output
    assert "within 0.5 s" in result.output, result.output


@pytest.mark.parametrize("command", ["sweep", "optimize"])
@pytest.mark.parametrize("kind", ["fifo", "device", "large"])
def test_sweep_and_optimization_files_get_the_case_files_guard(tmp_path, command, kind):
    """A FIFO blocked forever, /dev/zero read until memory ran out, a 2 MB
    file was accepted: each is now one line, exit 2, nothing read."""
    import os

    if kind == "fifo":
        path = tmp_path / "f.toml"
        os.mkfifo(path)
        reason = "is a FIFO (named pipe), not a"
    elif kind == "device":
        path, reason = Path("/dev/zero"), "is a device, not a"
    else:
        path = tmp_path / "big.toml"
        path.write_text("# padding\n" * 200_000)  # 2 MB
        reason = "over 1024 KiB: too large for a"
    result = CliRunner().invoke(app, [command, str(path), "-o", str(tmp_path / "o")])
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, result.output
    assert str(path) in lines[0] and reason in lines[0], lines
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------
# SIGTERM (what batch schedulers send) is Ctrl-C
# --------------------------------------------------------------------------

def _terminate_when(proc, ready, stream_fd=None, timeout=120.0) -> bytes:
    """Wait for ``ready()`` (reading ``stream_fd`` meanwhile), SIGTERM the
    process, wait for it; what it wrote on ``stream_fd``."""
    import os
    import select
    import signal
    import time

    seen = b""
    deadline = time.monotonic() + timeout
    sent = False
    while proc.poll() is None and time.monotonic() < deadline:
        if stream_fd is not None and select.select([stream_fd], [], [], 0.1)[0]:
            try:
                seen += os.read(stream_fd, 65536)
            except OSError:
                break
        elif stream_fd is None:
            time.sleep(0.1)
        if not sent and ready(seen):
            time.sleep(0.3)
            proc.send_signal(signal.SIGTERM)
            sent = True
    proc.wait(timeout=60)
    assert sent, "the process ended before it was ready"
    return seen


def test_sigterm_stops_optimize_like_ctrl_c_without_a_resource_tracker_warning(tmp_path):
    import subprocess
    import sys

    spec = tmp_path / "opt.toml"
    spec.write_text(f'name = "t"\nbase = "{BASE}"\n'
                    "[set]\nfoil = { panels = 40 }\nsolver = { steps_per_cycle = 20, "
                    "max_cycles = 200, min_cycles = 200 }\n"
                    '[[variable]]\nkey = "hinge[0].pi_k"\nmin = 0.05\nmax = 1.0\n'
                    '[objective]\nmaximize = "Ct"\n[optimizer]\nmodel = "nonlinear"\n'
                    "budget = 10\n")
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "flexfin", "optimize", str(spec), "-o",
                             str(out), "-q", "--workers", "1"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL)
    _terminate_when(proc, lambda _: (out / "cases").is_dir())
    lines = proc.stderr.read().decode().strip().splitlines()
    proc.stderr.close()
    assert proc.returncode == 130, lines
    assert len(lines) == 1 and lines[0].startswith("interrupted:"), lines
    assert not list((out / "cases").glob("*.tmp"))
