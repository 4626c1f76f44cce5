"""A stand-in solver and small helpers shared by the sweep tests
(test_sweep*.py): ``fake_runner`` gives metrics from the case's frequency
in microseconds, and fails on purpose at some frequencies; it is a
module-level function, so spawned worker processes can import it too."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import xarray as xr
from typer.testing import CliRunner

from flexfin.errors import SimulationError
from flexfin.results.result import Result

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# A rigid foil as small as the solver allows: a fraction of a second a case.
TINY = {"foil": {"panels": 40},
        "solver": {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 1}}


# --------------------------------------------------------------------------
# A stand-in solver
# --------------------------------------------------------------------------

FAIL_SIMULATION = 1.3   # motion.frequency values that make fake_runner fail
FAIL_BUG = 1.7          # (valid cases: the case's bounds on reduced frequency and
KILL_WORKER = 0.66      # Strouhal number hold)


def fake_runner(case) -> Result:
    """Metrics from the case's frequency; some frequencies fail on purpose.

    Appends the frequency to the file $FLEXFIN_FAKE_LOG (if set) on every
    call, so that a test can count how often each case ran, also in other
    processes.
    """
    f = case.motion.frequency
    log = os.environ.get("FLEXFIN_FAKE_LOG")
    if log:
        with open(log, "a") as stream:
            stream.write(f"{f!r}\n")
    if f == FAIL_SIMULATION:
        raise SimulationError("hinge angle is not finite", step=3, time=0.25,
                              quantity="hinge angle")
    if f == FAIL_BUG:
        raise ValueError("a bug in the solver")
    if f == KILL_WORKER:
        os._exit(3)  # a worker that dies (only ever used in worker processes)
    pi_k = case.hinge[0].pi_k if case.hinge else 0.0
    metrics = {"Ct": f, "Cp": 2.0 * f, "eta": 0.5, "Cp_fluid": 2.0 * f, "Cp_actuator": 2.0 * f,
               "eta_actuator": 0.5, "A": pi_k, "A_star": 1.0 + pi_k, "Ct_prime": 1.0,
               "Cp_prime": 2.0, "St": 0.1 * f}
    info = {"cycles": 2.0, "steps": 40, "fsi_iterations_mean": 1.0, "wall_time_s": 0.001}
    time_axis = np.arange(4) / (4 * f)
    ds = xr.Dataset({"thrust": ("time", np.sin(time_axis))}, coords={"time": time_axis},
                    attrs={"case_toml": case.to_toml()})
    return Result(metrics=metrics, info=info, dataset=ds)


def logged(path: Path) -> list[float]:
    return [float(x) for x in path.read_text().split()] if path.exists() else []


def freq_sweep(values, **extra) -> dict:
    spec = {"base": dict(TINY), "axis": [{"key": "motion.frequency", "name": "f",
                                          "values": list(values)}]}
    spec.update(extra)
    return spec


def runner_cli():
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 always separates them
        return CliRunner()
