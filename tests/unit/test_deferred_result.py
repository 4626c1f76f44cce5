"""A run's Dataset is built when first asked for (simulation.DeferredResult):
`flexfin run` without an output file never imports xarray, and whoever
reads the Dataset (or unpickles the Result) gets the full one."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np

from flexfin.case import load_case
from flexfin.results.result import Result
from flexfin.simulation.deferred import DeferredResult
from flexfin.simulation.loop import Simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = {"foil.panels": 40, "solver.steps_per_cycle": 40, "solver.max_cycles": 2,
         "solver.min_cycles": 2}


def test_the_dataset_is_built_once_on_first_use_and_pickles_as_a_plain_result():
    sim = Simulation(load_case(EXAMPLES / "baseline.toml").with_updates(SMALL))
    result = sim.run(progress=False)
    assert isinstance(result, DeferredResult) and isinstance(result, Result)
    assert result._built is None  # nothing built yet
    ds = result.dataset
    assert result.dataset is ds  # built once
    assert ds.sizes["time"] == 80
    np.testing.assert_array_equal(ds["time"].values, np.arange(80) * sim.dt)
    again = pickle.loads(pickle.dumps(result))
    assert type(again) is Result and again.metrics == result.metrics
    assert again.dataset.identical(ds)


SCRIPT = """
import sys
from flexfin.cli import main
sys.argv = ["flexfin", "run", sys.argv[1], "-q", "--json"]
try:
    main()
except SystemExit as stop:
    assert not stop.code, stop.code
print("xarray" in sys.modules, "pandas" in sys.modules)
"""


def test_flexfin_run_without_an_output_file_imports_no_xarray(tmp_path):
    text = (EXAMPLES / "baseline.toml").read_text()
    text = text.replace("panels = 150", "panels = 40").replace(
        "steps_per_cycle = 150", "steps_per_cycle = 40\nmin_cycles = 2").replace(
        "max_cycles = 8", "max_cycles = 2")
    case = tmp_path / "small.toml"
    case.write_text(text)
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(case)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert '"Ct"' in lines[0]  # the JSON object
    assert lines[-1] == "False False"
