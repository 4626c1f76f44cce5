"""The ``flexfin`` command line (SPEC Sec. 7).

Most tests replace the solver by a stand-in (a fake ``flexfin.simulation.loop``
module) so that the command's own behaviour is checked in milliseconds:
exit codes, the JSON line, files written, failures. The tests marked
"solver" run the real one on a tiny case.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

import flexfin
from flexfin.cli import app
from flexfin.cli.common import json_number, partial_path
from flexfin.errors import SimulationError
from flexfin.results.result import Result

METRIC_KEYS = ("Ct", "Cp", "eta", "Cp_fluid", "Cp_actuator", "eta_actuator",
               "A", "A_star", "Ct_prime", "Cp_prime", "St")
INFO_KEYS = ("cycles", "steps", "fsi_iterations_mean", "wall_time_s")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

def runner() -> CliRunner:
    """A runner that keeps stdout and stderr apart (old and new click)."""
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always separates them
        return CliRunner()


def invoke(*args: str):
    return runner().invoke(app, [str(a) for a in args])


@pytest.fixture
def bad_case(tmp_path) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text("[foil]\nchord = -0.1\n")
    return path


# --------------------------------------------------------------------------
# A stand-in solver
# --------------------------------------------------------------------------

def fake_dataset(n_wake: int = 30, n_time: int = 40) -> xr.Dataset:
    """What plot_snapshot reads: a foil outline, a wake and time histories."""
    angle = np.linspace(0, 2 * np.pi, 41)
    x_body = 0.05 * (1 + np.cos(angle))
    y_body = 0.005 * np.sin(angle)
    x_wake = np.linspace(0.1, 0.4, n_wake)
    time = np.arange(n_time) / (2.87 * 20)
    return xr.Dataset(
        {"body_x": ("body_node", x_body), "body_y": ("body_node", y_body),
         "wake_x": ("wake_node", x_wake), "wake_y": ("wake_node", 0.01 * np.sin(30 * x_wake)),
         "wake_mu": ("wake_panel", np.cos(np.arange(n_wake - 1))),
         "thrust": ("time", np.sin(2 * np.pi * 2.87 * time) ** 2),
         "te_y": ("time", 0.01 * np.sin(2 * np.pi * 2.87 * time))},
        coords={"time": time}, attrs={"chord": 0.1, "frequency": 2.87})


class FakeResult(Result):
    """A Result whose file writing is a stand-in."""

    def __init__(self, **metrics):
        self.metrics = {key: 0.1 * (i + 1) for i, key in enumerate(METRIC_KEYS)} | metrics
        self.info = {"cycles": 2, "steps": 40, "fsi_iterations_mean": 1.0,
                     "wall_time_s": 0.5}
        self.dataset = fake_dataset()
        self.written: list[Path] = []

    def to_netcdf(self, path):
        path = Path(path)
        path.write_bytes(b"netcdf stand-in")
        self.written.append(path)
        return path


@pytest.fixture
def fake_solver(monkeypatch):
    """Replace flexfin.simulation.loop; records the calls, returns a FakeResult.

    Set ``solver.error`` to make simulate raise it instead.
    """
    module = types.ModuleType("flexfin.simulation.loop")
    module.calls = []
    module.error = None
    module.result = FakeResult(eta=math.nan)

    def simulate(case, progress=None):
        module.calls.append((case, progress))
        if module.error is not None:
            raise module.error
        return module.result

    module.simulate = simulate
    monkeypatch.setitem(sys.modules, "flexfin.simulation.loop", module)
    return module


# --------------------------------------------------------------------------
# Version and case errors
# --------------------------------------------------------------------------

def test_version():
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"flexfin {flexfin.__version__}"


def test_a_bad_case_exits_2_with_one_line(bad_case, fake_solver):
    result = invoke("run", bad_case)
    assert result.exit_code == 2
    assert result.stderr.strip() == "case error: foil.chord = -0.1: must be > 0 (m)"
    assert result.stdout == ""
    assert fake_solver.calls == []


def test_a_missing_case_file_exits_2(tmp_path, fake_solver):
    result = invoke("run", tmp_path / "nowhere.toml")
    assert result.exit_code == 2
    assert "no such file" in result.stderr and "Traceback" not in result.stderr


def test_bad_toml_syntax_exits_2(tmp_path, fake_solver):
    path = tmp_path / "broken.toml"
    path.write_text("[foil\n")
    result = invoke("run", path)
    assert result.exit_code == 2
    assert "invalid TOML" in result.stderr


# --------------------------------------------------------------------------
# A run (stand-in solver)
# --------------------------------------------------------------------------

def test_json_is_the_last_line_and_holds_numbers(tiny_case, fake_solver):
    result = invoke("run", tiny_case, "--json")
    assert result.exit_code == 0, result.stderr
    last = result.stdout.strip().splitlines()[-1]
    data = json.loads(last)
    assert set(data) == set(METRIC_KEYS) | set(INFO_KEYS) | {"warnings"}
    assert data["eta"] is None  # NaN -> null, and said why
    assert [w.split(":")[0] for w in data["warnings"]] == ["eta"]
    assert data["Ct"] == pytest.approx(0.1) and data["steps"] == 40
    assert "NaN" not in last


def test_the_solver_gets_the_loaded_case_and_auto_progress(tiny_case, fake_solver):
    invoke("run", tiny_case)
    case, progress = fake_solver.calls[0]
    assert case.foil.panels == 40 and case.solver.steps_per_cycle == 20
    assert progress is None  # the solver shows a bar only on a terminal


def test_quiet_turns_progress_and_table_off(tiny_case, fake_solver):
    result = invoke("run", tiny_case, "--quiet")
    assert result.exit_code == 0
    assert fake_solver.calls[0][1] is False
    assert result.stdout == ""


def test_without_json_a_table_is_printed(tiny_case, fake_solver):
    result = invoke("run", tiny_case)
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    keys = [line.split()[0] for line in lines]
    assert keys[:3] == ["Ct", "Cp", "eta"]
    assert "wall_time_s" in keys
    assert not result.stdout.lstrip().startswith("{")


def test_output_goes_to_netcdf_in_a_new_folder(tiny_case, tmp_path, fake_solver):
    out = tmp_path / "out" / "run.nc"
    result = invoke("run", tiny_case, "-o", out)
    assert result.exit_code == 0, result.stderr
    assert fake_solver.result.written == [out]
    assert out.exists()


def test_figure_writes_a_png(tiny_case, tmp_path, fake_solver):
    png = tmp_path / "figs" / "snapshot.png"
    result = invoke("run", tiny_case, "--figure", png, "--json")
    assert result.exit_code == 0, result.stderr
    assert png.read_bytes()[:8] == PNG_MAGIC
    json.loads(result.stdout.strip().splitlines()[-1])


def test_a_figure_without_histories_still_draws(tmp_path):
    from flexfin.plots import plot_snapshot

    result = FakeResult()
    result.dataset = result.dataset.drop_vars(["thrust", "te_y"])
    path = plot_snapshot(result, tmp_path / "only_wake.png")
    assert Path(path).read_bytes()[:8] == PNG_MAGIC


def test_wake_node_strengths_are_differences_of_the_doublets():
    from flexfin.plots import wake_node_strength

    gamma = wake_node_strength([1.0, 3.0])
    np.testing.assert_allclose(gamma, [1.0, 2.0, -3.0])
    assert gamma.sum() == 0.0  # a doublet sheet carries no net circulation


# --------------------------------------------------------------------------
# A run that fails
# --------------------------------------------------------------------------

def test_a_simulation_error_exits_3_and_saves_the_partial_result(tiny_case, tmp_path,
                                                                 fake_solver):
    partial = FakeResult()
    fake_solver.error = SimulationError("reached 50 m/s", step=17, time=0.296,
                                        quantity="surface velocity", partial=partial)
    out = tmp_path / "run.nc"
    result = invoke("run", tiny_case, "-o", out, "--json")
    assert result.exit_code == 3
    assert "step 17" in result.stderr and "0.296" in result.stderr
    assert "surface velocity" in result.stderr
    assert "Traceback" not in result.stderr
    assert partial.written == [tmp_path / "run.partial.nc"]
    assert not out.exists()
    assert result.stdout == ""


def test_a_simulation_error_without_output_saves_nothing(tiny_case, fake_solver):
    fake_solver.error = SimulationError("diverged", step=2, time=0.01, quantity="wake",
                                        partial=FakeResult())
    result = invoke("run", tiny_case)
    assert result.exit_code == 3
    assert fake_solver.error.partial.written == []


def test_partial_path():
    assert partial_path(Path("out/baseline.nc")) == Path("out/baseline.partial.nc")
    assert partial_path(Path("result")) == Path("result.partial.nc")


def test_json_number():
    assert json_number(np.float64(1.5)) == 1.5 and json_number(np.int64(3)) == 3
    assert json_number(math.nan) is None and json_number(-math.inf) is None


# --------------------------------------------------------------------------
# As a program
# --------------------------------------------------------------------------

def test_the_module_exits_2_on_a_bad_case_without_traceback(bad_case):
    proc = subprocess.run([sys.executable, "-m", "flexfin.cli", "run", str(bad_case)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "case error: foil.chord = -0.1: must be > 0 (m)"


def test_python_dash_m_flexfin_version():
    proc = subprocess.run([sys.executable, "-m", "flexfin", "--version"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"flexfin {flexfin.__version__}"


# --------------------------------------------------------------------------
# The real solver, on a tiny case
# --------------------------------------------------------------------------

def _solver_exists() -> bool:
    # Skip only while the module is not written yet; once it exists, an
    # import error in it must fail these tests, not skip them.
    return importlib.util.find_spec("flexfin.simulation.loop") is not None


needs_solver = pytest.mark.skipif(not _solver_exists(), reason="flexfin.simulation.loop not written yet")


@needs_solver
def test_a_real_run_writes_netcdf_png_and_json(tiny_case, tmp_path):
    out, png = tmp_path / "tiny.nc", tmp_path / "tiny.png"
    result = invoke("run", tiny_case, "-o", out, "--figure", png, "--json")
    assert result.exit_code == 0, result.stderr + str(result.exception)
    data = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(METRIC_KEYS) | set(INFO_KEYS) <= set(data)
    assert math.isfinite(data["Ct"]) and math.isfinite(data["Cp"])
    assert data["steps"] <= 40 and data["cycles"] <= 2
    with xr.open_dataset(out, engine="netcdf4") as ds:
        assert "thrust" in ds and ds.sizes["time"] == data["steps"]
    assert png.read_bytes()[:8] == PNG_MAGIC


@needs_solver
def test_the_console_script_runs_a_case(tiny_case):
    script = Path(sys.executable).with_name("flexfin")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "flexfin"]
    proc = subprocess.run([*command, "run", str(tiny_case), "--json"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    assert math.isfinite(data["Ct"])


def test_a_run_that_is_not_periodic_warns(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text("[motion]\nfrequency = 2.87\n[foil]\npanels = 40\n"
                    "[solver]\nsteps_per_cycle = 20\nmax_cycles = 2\nmin_cycles = 2\n"
                    "periodic_tolerance = 1e-9\n")
    result = invoke("run", path, "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout.strip().splitlines()[-1])
    assert any(w.startswith("not periodic") for w in data["warnings"])
    assert "warning: not periodic" in result.stderr


def test_ctrl_c_during_a_run_keeps_what_was_computed(tmp_path, monkeypatch):
    """The solver's loop is interrupted in its 30th step (as Ctrl-C would):
    one line, exit 130, the 29 steps completed in OUT.partial.nc."""
    import flexfin.simulation.loop as simulation

    calls = {"n": 0}
    original = simulation.Simulation._record

    def record_then_interrupt(self, rec, step):
        original(self, rec, step)
        calls["n"] += 1
        if calls["n"] == 30:
            raise KeyboardInterrupt

    monkeypatch.setattr(simulation.Simulation, "_record", record_then_interrupt)
    path = tmp_path / "case.toml"
    path.write_text("[motion]\nfrequency = 2.87\n[foil]\npanels = 40\n"
                    "[solver]\nsteps_per_cycle = 20\nmax_cycles = 3\n")
    result = invoke("run", path, "-o", tmp_path / "out.nc")
    assert result.exit_code == 130
    assert result.stderr.strip().startswith("run interrupted after 29 steps")
    assert len(result.stderr.strip().splitlines()) == 1
    from flexfin.results.result import open_result
    assert open_result(tmp_path / "out.partial.nc").dataset.sizes["time"] == 29


def test_sigterm_during_a_run_is_ctrl_c_the_partial_result_kept(tiny_case, tmp_path,
                                                                fake_solver):
    """SIGTERM (what batch schedulers send) reaches the run as Ctrl-C: the
    solver's KeyboardInterrupt becomes RunInterrupted with its steps, saved
    as .partial.nc, exit 130."""
    import os
    import signal
    import time

    from flexfin.errors import RunInterrupted

    partial = FakeResult()

    def simulate(case, progress=None):
        try:  # as simulation.py's time loop does
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except KeyboardInterrupt:
            raise RunInterrupted(12, 0.3, partial) from None
        raise AssertionError("SIGTERM did not interrupt the run")

    fake_solver.simulate = simulate
    before = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "run.nc"
    result = invoke("run", tiny_case, "-o", out)
    assert result.exit_code == 130, result.output
    assert "run interrupted after 12 steps" in result.stderr
    assert partial.written == [tmp_path / "run.partial.nc"]
    assert signal.getsignal(signal.SIGTERM) == before  # restored after the command
