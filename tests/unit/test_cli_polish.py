"""The command line's help, output checks, messages and small commands.

Every command that writes refuses an output it cannot write before any
work: the work itself (simulate, solve_linear, run_sweep, optimize, the
studies, the recording) is replaced by a stand-in that fails the test if
called. No test here runs the solver.
"""

from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path

import pytest
from typer.testing import CliRunner

import flexfin.cli.studies as cli_studies
from flexfin.cli import app
from flexfin.cli.common import EXIT_CHECK, EXIT_OUTPUT, EXIT_SCHEDULER
from flexfin.cli.outputs import check_output_folder
from flexfin.studies import runner as study_runner
from flexfin.studies import validation

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def invoke(*args, env=None):
    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always separates them
        runner = CliRunner()
    return runner.invoke(app, [str(a) for a in args], env=env or {"COLUMNS": "100"})


def never(*args, **kwargs):
    raise AssertionError("the work started before the output was checked")


@pytest.fixture
def no_work(monkeypatch):
    """Every entry point of a command's work fails the test when called."""
    import flexfin.linear
    import flexfin.optimize
    import flexfin.simulation.loop
    import flexfin.studies.animate
    import flexfin.sweep

    monkeypatch.setattr(flexfin.simulation.loop, "simulate", never)
    monkeypatch.setattr(flexfin.linear, "solve_linear", never)
    monkeypatch.setattr(flexfin.sweep, "run_sweep", never)
    monkeypatch.setattr(flexfin.optimize, "optimize", never)
    monkeypatch.setattr(flexfin.studies.animate, "record", never)
    monkeypatch.setattr(validation, "run_validation", never)
    import flexfin.studies.paper

    monkeypatch.setattr(flexfin.studies.paper, "make_figures", never)


# --------------------------------------------------------------------------
# Help
# --------------------------------------------------------------------------

def test_help_keeps_square_brackets_and_shows_flags_as_flags():
    linear = invoke("linear", "--help")
    assert linear.exit_code == 0
    assert "amplitude [deg]" in " ".join(linear.stdout.split())
    figures = " ".join(invoke("figures", "--help").stdout.split())
    assert "the [beam] plate" in figures
    run = invoke("run", "--help").stdout
    assert "<bool>" not in run and "bool" not in run
    json_line = next(line for line in run.splitlines() if "--json" in line)
    assert json_line.split()[0] == "--json" and "<" not in json_line.split()[1]


def test_run_is_the_first_command_listed():
    out = invoke("--help").stdout
    listed = out.split("Commands:")[1].split()
    assert listed[0] == "run"
    names = [line.split()[0] for line in out.split("Commands:")[1].splitlines() if line.strip()
             and line.startswith("  ") and not line.startswith("   ")]
    assert names[:4] == ["run", "linear", "modes", "sweep"] and "examples" in names


# --------------------------------------------------------------------------
# Outputs checked before the work
# --------------------------------------------------------------------------

def _refused(result, option: str, why: str) -> None:
    assert result.exit_code == EXIT_OUTPUT, (result.exit_code, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert option in lines[0] and why in lines[0], lines[0]


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "a_file.txt"
    path.write_text("not a folder\n")
    return path


def test_run_refuses_outputs_before_any_step(no_work, tmp_path, a_file):
    case = EXAMPLES / "baseline.toml"
    _refused(invoke("run", case, "-o", tmp_path / "out.csv"), "-o/--output", '".csv"')
    _refused(invoke("run", case, "-o", tmp_path / "out"), "-o/--output", "no suffix")
    (tmp_path / "dir.nc").mkdir()
    _refused(invoke("run", case, "-o", tmp_path / "dir.nc"), "-o/--output", "is a folder")
    _refused(invoke("run", case, "-o", a_file / "sub" / "out.nc"), "-o/--output",
             "is a file, not a folder")
    _refused(invoke("run", case, "--figure", tmp_path / "snap.nc"), "--figure", ".png")
    _refused(invoke("run", case, "--figure", a_file / "snap.png"), "--figure", "not a folder")
    if os.path.isdir("/proc/self"):  # a folder no one can create a file or folder in
        _refused(invoke("run", case, "-o", "/proc/flexfin-x/out.nc"), "-o/--output",
                 "cannot create a folder in /proc")


def test_every_writing_command_checks_its_output_first(no_work, tmp_path, a_file):
    case = EXAMPLES / "one_hinge.toml"
    bad_folder = a_file / "out"
    _refused(invoke("linear", case, "-o", tmp_path / "x.csv"), "-o/--output", ".nc")
    _refused(invoke("sweep", EXAMPLES / "quick_sweep.toml", "-o", bad_folder), "-o/--output",
             "is a file")
    _refused(invoke("optimize", EXAMPLES / "optimize_one_hinge.toml", "-o", bad_folder),
             "-o/--output", "is a file")
    _refused(invoke("figures", "--quick", "-o", bad_folder), "-o/--output", "is a file")
    _refused(invoke("validate", "--quick", "-o", bad_folder), "-o/--output", "is a file")
    _refused(invoke("validate", "--quick", "-o", tmp_path / "v", "--sweeps", bad_folder),
             "--sweeps", "is a file")
    _refused(invoke("animate", case, "-o", tmp_path / "movie.avi"), "-o/--output", ".mp4, .gif")
    _refused(invoke("animate", case, "-o", tmp_path / "m.gif", "--save", tmp_path / "r.h5"),
             "--save", ".nc")
    _refused(invoke("examples", bad_folder), "FOLDER", "is a file")


def test_the_check_leaves_nothing_behind(tmp_path):
    check_output_folder(tmp_path / "a" / "b", "-o")
    check_output_folder(tmp_path, "-o")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------
# figures: ./figures unless told
# --------------------------------------------------------------------------

def test_figures_writes_into_figures_unless_told(monkeypatch, tmp_path):
    seen = []
    monkeypatch.setattr(cli_studies, "_study", lambda what, quick, output, *a: seen.append(output))
    assert invoke("figures", "--quick").exit_code == 0
    assert seen[-1] == Path("figures")
    assert invoke("figures", "-o", tmp_path / "f").exit_code == 0
    assert seen[-1] == tmp_path / "f"
    docs = cli_studies.checkout_docs_figures()
    assert docs == ROOT / "docs" / "figures"  # these tests run from the checkout
    assert invoke("figures", "--into-docs").exit_code == 0
    assert seen[-1] == docs
    both = invoke("figures", "--into-docs", "-o", tmp_path / "f")
    assert both.exit_code == 2 and "not both" in both.stderr
    assert len(seen) == 3


# --------------------------------------------------------------------------
# validate: tolerances, verdicts, exit code
# --------------------------------------------------------------------------

def _data(ct_error: float, energy_error: float = 1e-4) -> dict:
    row = {"k": 1.0, "amplitude": 0.01, "status": "done", "Ct_rel_error": ct_error,
           "Cp_rel_error": 0.02, "eta_rel_error": ct_error - 0.02}
    return {
        "mode": "full", "garrick": {"heave": [row], "pitch": [dict(row, status="failed")]},
        "rigid_limit": [{"metric": m, "rigid": 1.0, "stiff_hinge": 1.001, "rel_diff": 1e-3}
                        for m in ("Ct", "Cp", "eta", "A_star")],
        "energy_balance": {"status": "done", "rel_error": energy_error},
        "failed_cases": [], "coupling_fallbacks": [],
    }


def test_each_check_has_a_tolerance_and_a_verdict():
    full = study_runner.full_validation_config()
    checks = {c["check"]: c for c in validation.validation_checks(_data(-0.04), full)}
    assert checks["Garrick heave k = 1: Ct"]["verdict"] == "pass"
    assert checks["Garrick heave k = 1: Ct"]["tolerance"] == 0.05
    # eta's tolerance is the one Ct's and Cp's imply: 1 - 0.95 / 1.05
    assert checks["Garrick heave k = 1: eta"]["tolerance"] == pytest.approx(0.0952, abs=1e-4)
    assert checks["Garrick pitch k = 1: Ct"]["verdict"] == "not done"
    assert checks["rigid limit: Ct"]["tolerance"] == 0.005
    failing = validation.validation_checks(_data(-0.10, energy_error=0.02), full)
    verdicts = {c["check"]: c["verdict"] for c in failing}
    assert verdicts["Garrick heave k = 1: Ct"] == "outside tolerance"
    assert verdicts["energy balance: Cp_actuator against Cp_fluid + Cp_damping"] == \
        "outside tolerance"
    quick = study_runner.quick_validation_config()
    assert all(quick.tolerances[k] > full.tolerances[k] for k in full.tolerances)
    assert validation.validation_checks(_data(-0.10), quick)[0]["verdict"] == "pass"


def test_the_report_states_verdicts_in_words():
    cfg = study_runner.quick_validation_config()
    data = dict(_data(-0.10), mode="quick", flexfin_version="x", created="now",
                coupling_fallbacks=[{"study": "rigid_limit", "values": {"foil_kind": "stiff"}}])
    data["energy_balance"].update(hinge={"position": 0.6, "pi_k": 0.4, "damping": 2e-3},
                                  Cp_actuator=1.0, Cp_fluid=0.7, Cp_damping=0.3,
                                  Cp_fluid_plus_damping=1.0, damping_share=0.3)
    for key in ("Ct", "Cp", "eta"):
        for row in (data["garrick"]["heave"][0],):
            row.update({f"{key}_bem": 1.0, f"{key}_theory": 1.0})
    data["checks"] = validation.validation_checks(data, cfg)
    report = validation._report(data, cfg)
    assert "## Verdict" in report and "| pass |" in report and "not done" in report
    assert "{'" not in report and '{"' not in report  # no dict reprs
    assert "200 panels, 80 steps per cycle, 3 cycles" in report
    assert "foil_kind = stiff" in report


def test_validate_exits_non_zero_when_a_check_fails(monkeypatch, tmp_path):
    cfg = study_runner.full_validation_config()

    def fake(out, config, **kwargs):
        data = _data(-0.10)
        data["checks"] = validation.validation_checks(data, cfg)
        return data

    monkeypatch.setattr(validation, "run_validation", fake)
    result = invoke("validate", "-o", tmp_path / "v")
    assert result.exit_code == EXIT_CHECK
    assert "outside tolerance  Garrick heave k = 1: Ct: error -10.00 %, tolerance 5 %" \
        in result.stderr
    assert "checks outside tolerance" in result.stderr.splitlines()[-1]

    def passing(out, config, **kwargs):
        data = _data(-0.01)
        data["garrick"]["pitch"] = []
        data["checks"] = validation.validation_checks(data, cfg)
        return data

    monkeypatch.setattr(validation, "run_validation", passing)
    result = invoke("validate", "-o", tmp_path / "v")
    assert result.exit_code == 0, result.stderr
    assert "all 8 checks within tolerance" in result.stderr


# --------------------------------------------------------------------------
# Messages for the wrong kind of file
# --------------------------------------------------------------------------

def test_a_case_file_given_to_sweep_says_so(tmp_path):
    result = invoke("sweep", EXAMPLES / "one_hinge.toml", "-o", tmp_path / "s")
    assert result.exit_code == 2
    line = result.stderr.strip()
    assert "looks like a case file" in line and "flexfin run" in line and "[[axis]]" in line
    assert not (tmp_path / "s").exists()


def test_a_netcdf_file_given_as_a_case_says_so(tmp_path):
    result_file = tmp_path / "out.nc"
    result_file.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 4)
    result = invoke("run", result_file)
    assert result.exit_code == 2
    assert "is a NetCDF file" in result.stderr and "not a case file" in result.stderr
    assert "UTF-8" not in result.stderr


# --------------------------------------------------------------------------
# flexfin examples
# --------------------------------------------------------------------------

def test_examples_lists_and_copies(tmp_path):
    listed = invoke("examples")
    assert listed.exit_code == 0
    line = next(x for x in listed.stdout.splitlines() if x.startswith("baseline.toml "))
    first = next(x for x in (EXAMPLES / "baseline.toml").read_text().splitlines()
                 if x.startswith("#"))
    assert line.split(None, 1)[1] == first.lstrip("# ").strip()
    target = tmp_path / "ex"
    copied = invoke("examples", target)
    assert copied.exit_code == 0
    names = sorted(p.name for p in target.iterdir())
    assert "one_hinge.toml" in names and "quick_sweep.toml" in names
    (target / "one_hinge.toml").write_text("# mine\n")
    again = invoke("examples", target)
    assert "kept" in again.stderr and (target / "one_hinge.toml").read_text() == "# mine\n"
    invoke("examples", target, "--force")
    assert (target / "one_hinge.toml").read_bytes() == (EXAMPLES / "one_hinge.toml").read_bytes()


# --------------------------------------------------------------------------
# The cluster extra, project URLs
# --------------------------------------------------------------------------

def test_a_scheduler_without_dask_distributed_is_one_line(monkeypatch, tmp_path, no_work):
    monkeypatch.setitem(sys.modules, "distributed", None)
    monkeypatch.setitem(sys.modules, "distributed.security", None)
    result = invoke("sweep", EXAMPLES / "quick_sweep.toml", "-o", tmp_path / "s",
                    "--scheduler", "tcp://127.0.0.1:1")
    assert result.exit_code == EXIT_SCHEDULER
    assert result.stderr.strip().splitlines() == [
        "scheduler error: a Dask scheduler needs dask.distributed, which is not installed: "
        "pip install 'flexfin[cluster]'"]


@pytest.mark.parametrize("command", ["figures", "validate"])
def test_the_studies_give_up_on_an_unreachable_scheduler_after_their_connect_timeout(
        tmp_path, command):
    """--connect-timeout of figures and validate reaches the connection:
    exit 4 in one line that names the time given, no case run."""
    import socket

    pytest.importorskip("distributed")
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    out = tmp_path / "o"
    result = invoke(command, "--quick", "-o", out, "-q", "--scheduler",
                    f"tcp://127.0.0.1:{port}", "--connect-timeout", "0.5")
    assert result.exit_code == EXIT_SCHEDULER, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scheduler error: cannot reach"), lines
    assert "within 0.5 s" in lines[0], lines
    assert not list(out.rglob("*.nc"))


def test_pyproject_dask_is_the_cluster_extra_and_urls_are_given():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(d.startswith("dask") for d in meta["dependencies"])
    assert any(d.startswith("dask[distributed]") for d in meta["optional-dependencies"]["cluster"])
    assert ".[test,docs,cluster]" in (ROOT / "Makefile").read_text()
    urls = meta["urls"]
    assert set(urls) == {"Homepage", "Documentation", "Source", "Changelog"}
    for target in urls.values():  # paths in the repository until it has a public address
        assert (ROOT / target).exists(), target
