"""Studies: what the paper's figures and the validation suite run, and the
runner that runs it.

A study is a set of sweeps, each run by :func:`flexfin.sweep.run_sweep`
through a :class:`StudyRunner`, so every case lands as a NetCDF file in
``<out>/sweeps/<study>/`` and a rerun into the same folder runs only what is
missing. Two drivers are built on it: :func:`flexfin.studies.paper.make_figures`
(``flexfin figures``) and :func:`flexfin.studies.validation.run_validation`
(``flexfin validate``).

What runs is described by a :class:`StudyConfig` / :class:`ValidationConfig`
(:func:`full_config`, :func:`quick_config`, ...); tests pass tinier ones.
The flexible studies use ``coupling = "iqn"`` (the same answer as Aitken,
fewer iterations); a hinged case that fails with it is run again with
``aitken`` (:func:`simulate_with_fallback`; listed under
``coupling_fallbacks`` in the JSON files). Full mode takes its one- and
two-hinge grids and base cases from ``examples/paper_one_hinge.toml`` and
``paper_two_hinges.toml`` at their resolution; every other full-mode study
uses the same base cases.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexfin._version import __version__
from flexfin.results.result import period

__all__ = [
    "StudyConfig",
    "ValidationConfig",
    "full_config",
    "quick_config",
    "full_validation_config",
    "quick_validation_config",
    "examples_dir",
    "simulate_with_fallback",
    "StudyRunner",
    "json_ready",
    "write_json",
    "provenance",
    "cycle_phase",
]


# --------------------------------------------------------------------------
# Configurations
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class _RunConfig:
    """What every study shares: a tag for its folders, the coupling of its
    flexible cases (with a retry by Aitken on failure) and the examples
    folder (None: the package's)."""

    tag: str = ""
    coupling: str = "iqn"
    coupling_fallback: bool = True
    examples: Path | None = None


# The quick modes' coarse resolution: seconds per case, not converged.
_QUICK_RESOLUTION = {"foil.panels": 60, "solver.steps_per_cycle": 60,
                     "solver.max_cycles": 3, "solver.min_cycles": 3}


@dataclass(frozen=True)
class StudyConfig(_RunConfig):
    """What :func:`flexfin.studies.paper.make_figures` runs.

    ``resolution`` holds case keys (dotted, as in a sweep's ``[set]``) put on
    every one-hinge, two-hinge, rigid and convergence case; empty keeps the
    examples' own. ``lambdas``, ``pi_ks`` and ``two_hinge_pi_ks`` of None
    take the axes of ``examples/paper_one_hinge.toml`` and
    ``paper_two_hinges.toml``. The convergence study varies
    ``solver.steps_per_cycle`` (panels as in ``resolution``) and
    ``foil.panels`` (steps as in ``resolution``). The Moore study is a thin
    teardrop with a spring of Moore stiffness S (``S rho U^2 c^2``) at the
    LE, heaving by ``moore_heave`` chords, at ``moore_resolution``.
    """

    resolution: Mapping[str, Any] = field(default_factory=dict)
    lambdas: Sequence[float] | None = None
    pi_ks: Sequence[float] | None = None
    two_hinge_pi_ks: Sequence[float] | None = None
    deflection_pi_ks: Sequence[float] = (0.2, 0.35, 0.5)
    convergence_lambda: float = 0.8
    convergence_pi_k: float = 0.3
    convergence_steps: Sequence[int] = (100, 150, 200, 400, 800)
    convergence_panels: Sequence[int] = (100, 150, 200, 400, 700)
    moore_S: Sequence[float] = (1.0, 5.0)
    moore_k: Sequence[float] = (0.15, 0.25, 0.35, 0.5, 0.65, 0.8, 1.0, 1.25, 1.5, 2.0)
    moore_heave: float = 0.02
    moore_thickness: float = 0.02
    moore_resolution: Mapping[str, Any] = field(default_factory=lambda: {
        "foil.panels": 300, "solver.steps_per_cycle": 100, "solver.max_cycles": 8})


def full_config() -> StudyConfig:
    """The paper's studies at the examples' resolution (about 10 minutes on 2 cores)."""
    return StudyConfig()


def quick_config() -> StudyConfig:
    """A coarse grid that draws every figure in a few minutes."""
    res = dict(_QUICK_RESOLUTION)
    return StudyConfig(
        tag="quick", resolution=res, lambdas=(0.0, 0.4, 0.8), pi_ks=(0.1, 0.3, 0.5, 0.8),
        # The grid holds the Pi_k of Fig. 7, whose cases are then reused.
        two_hinge_pi_ks=(0.1, 0.2, 0.35, 0.5, 0.8), convergence_steps=(30, 60, 120),
        convergence_panels=(40, 60, 100), moore_k=(0.3, 0.7, 1.2),
        # Thrust of a thin plate at h0/c = 0.02 is small: 60 panels would
        # show mostly discretization drag, and a rigid run is cheap.
        moore_resolution={**res, "foil.panels": 200})


# The validation's tolerances, on |relative error| (docs/validation.md).
# Full mode: Garrick's Ct and Cp within the 5 % asked of the thin foil at
# 600 panels (Sec. 2; measured -0.3 to -3.2 % in Ct, +1.0 to +3.7 % in Cp);
# the rigid limit within 0.5 % and the energy balance within 1 % (Sec. 6,
# what tests/validation asserts). Quick mode (200 panels and 80 steps per
# cycle for Garrick, 60 and 60 for the hinged foil, 3-4 cycles) is a smoke
# check, not a convergence one: the steady discretization drag, about
# panels^-2 (Sec. 4), takes -18 % off the thin plate's thrust at 300 panels
# and half the amplitude, the nose and the Kutta panel add a few percent to
# Cp (Secs. 2 and 4), so Ct within 30 %, Cp within 15 %, the rigid limit
# within 1 % and the energy balance within 2 % (a run of 4 cycles is not yet
# periodic). eta = Ct / Cp takes the tolerance the two imply:
# 1 - (1 - tol_Ct) / (1 + tol_Cp) for Garrick, (1 + tol) / (1 - tol) - 1
# for the rigid limit.
FULL_TOLERANCES = {"garrick_Ct": 0.05, "garrick_Cp": 0.05, "rigid_limit": 0.005,
                   "energy_balance": 0.01}
QUICK_TOLERANCES = {"garrick_Ct": 0.30, "garrick_Cp": 0.15, "rigid_limit": 0.01,
                    "energy_balance": 0.02}


@dataclass(frozen=True)
class ValidationConfig(_RunConfig):
    """What :func:`flexfin.studies.validation.run_validation` runs.

    Garrick: a thin teardrop (``thickness``) in pure heave
    (h0/c = St / (2 k)) and in pure pitch about the LE
    (sin theta0 = St / (2 k)), i.e. the output Strouhal number f A / U =
    ``strouhal`` at every reduced frequency k = f c / U of ``garrick_k``,
    at ``garrick_resolution``. The rigid limit (a hinge at
    ``rigid_limit_lambda`` with Pi_k = ``rigid_limit_pi_k`` against the
    rigid foil) and the energy balance (``energy_hinge``, damped) use
    ``examples/one_hinge.toml`` at ``flexible_resolution`` (and
    ``energy_resolution`` on top).
    """

    garrick_k: Sequence[float] = (0.5, 1.0, 2.0, 2.87)
    strouhal: float = 0.02
    thickness: float = 0.02
    garrick_resolution: Mapping[str, Any] = field(default_factory=lambda: {
        "foil.panels": 600, "solver.steps_per_cycle": 300, "solver.max_cycles": 8})
    flexible_resolution: Mapping[str, Any] = field(default_factory=dict)
    rigid_limit_lambda: float = 0.4
    rigid_limit_pi_k: float = 0.01
    energy_hinge: Mapping[str, Any] = field(default_factory=lambda: {
        "position": 0.6, "pi_k": 0.4, "damping": 2e-3})
    energy_resolution: Mapping[str, Any] = field(default_factory=lambda: {
        "solver.max_cycles": 10, "solver.min_cycles": 8})
    tolerances: Mapping[str, float] = field(default_factory=lambda: dict(FULL_TOLERANCES))


def full_validation_config() -> ValidationConfig:
    """600 panels and 300 steps per cycle for Garrick; examples' resolution else."""
    return ValidationConfig()


def quick_validation_config() -> ValidationConfig:
    """Coarse: seconds per case, about a minute in all."""
    res = dict(_QUICK_RESOLUTION)
    return ValidationConfig(
        tag="quick", garrick_k=(1.0, 2.87),
        garrick_resolution={**res, "foil.panels": 200, "solver.steps_per_cycle": 80},
        flexible_resolution=dict(res),
        energy_resolution={"solver.max_cycles": 4, "solver.min_cycles": 4},
        tolerances=dict(QUICK_TOLERANCES))


def examples_dir(config_examples: Path | None = None) -> Path:
    """The ``examples`` folder: the given one, the installed wheel's, the
    checkout's, or ./examples.

    A wheel carries the top-level ``examples/`` as ``flexfin/examples``
    (pyproject.toml, force-include); a checkout or editable install has none
    there and uses the repository's own, so there is one copy to edit.
    """
    here = Path(__file__).resolve().parents[1]  # the flexfin package
    candidates = [Path(config_examples)] if config_examples is not None else []
    candidates += [here / "examples", here.parents[1] / "examples", Path.cwd() / "examples"]
    for folder in candidates:
        if (folder / "one_hinge.toml").is_file():
            return folder.resolve()
    from flexfin.sweep import SweepError

    raise SweepError("sweep error: cannot find the examples folder (with one_hinge.toml, "
                     "paper_one_hinge.toml, ...); reinstall flexfin or run from its checkout")


# --------------------------------------------------------------------------
# Running one case, and studies through run_sweep
# --------------------------------------------------------------------------

def simulate_with_fallback(case):
    """:func:`flexfin.simulation.loop.simulate`, and when a hinged case fails
    with its coupling scheme (``iqn``: a step that does not converge, or a
    run that diverges), the same case again with ``aitken``.

    Both schemes converge to the same coupled solution; IQN is usually
    faster, but on coarse grids it can stall above the tolerance or settle
    on a diverging iterate where Aitken's damped iteration does not. The result's
    ``info["coupling_used"]`` and dataset attribute ``coupling_used`` say
    which scheme gave it (the sweep file keeps the case as asked). A
    module-level function, so sweep workers can unpickle it.
    """
    from flexfin.errors import SimulationError
    from flexfin.simulation.loop import simulate

    scheme = case.solver.coupling
    try:
        result = simulate(case, progress=False)
    except SimulationError as first:
        if scheme == "aitken" or not case.hinges:
            raise
        try:
            result = simulate(case.with_updates({"solver.coupling": "aitken"}), progress=False)
        except SimulationError as second:
            raise SimulationError(
                f"coupling \"{scheme}\" failed ({first}); the retry with \"aitken\" "
                f"failed too: {second.message}", step=second.step, time=second.time,
                quantity=second.quantity) from None
        result.info["coupling_fallback_reason"] = str(first)
        scheme = "aitken"
    result.info["coupling_used"] = scheme
    result.dataset.attrs["coupling_used"] = scheme
    return result


class StudyRunner:
    """Runs sweep specs into ``<root>/<study>[_<tag>]`` and collects the
    cases not done (``failed``), those that needed the coupling fallback
    (``fallbacks``) and the counts of cases run and reused."""

    def __init__(self, root: Path, tag: str, workers, scheduler, progress, log,
                 fallback: bool = True, retry_failed: bool = False,
                 connect_timeout: float = 5.0):
        self.retry_failed = retry_failed
        self.connect_timeout = connect_timeout
        self.root = Path(root)
        self.runner = simulate_with_fallback if fallback else None
        self.fallbacks: list[dict[str, Any]] = []
        self.tag = tag
        self.workers = workers
        self.scheduler = scheduler
        self.progress = progress
        self.log = log
        self.failed: list[dict[str, Any]] = []
        self.cases_run = 0
        self.cases_reused = 0

    @classmethod
    def open(cls, out_dir, cfg: _RunConfig, *, workers, scheduler, progress, log,
             retry_failed: bool, sweeps_dir,
             connect_timeout: float = 5.0) -> tuple[Path, StudyRunner]:
        """The output folder ``out_dir`` (made) and a runner for ``cfg``'s
        studies into ``sweeps_dir`` (default ``out_dir/sweeps``); ``log``
        None prints to stderr; ``connect_timeout`` [s]: how long a
        ``scheduler`` has to answer (:func:`flexfin.sweep.run_sweep`)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        root = Path(sweeps_dir) if sweeps_dir is not None else out / "sweeps"
        runner = cls(root, cfg.tag, workers, scheduler, progress, log or _stderr_log,
                     cfg.coupling_fallback, retry_failed, connect_timeout)
        return out, runner

    def name(self, study: str) -> str:
        return f"{study}_{self.tag}" if self.tag else study

    def run(self, study: str, base: str | Mapping[str, Any], sets: Mapping[str, Any],
            axes: list[dict[str, Any]], description: str = ""):
        """Run one study; return (Dataset of open_sweep, its folder)."""
        from flexfin.sweep import run_sweep

        name = self.name(study)
        spec = {"name": name, "description": description or study, "base": base,
                "set": dict(sets), "axis": axes}
        folder = self.root / name
        self.log(f"[{name}] -> {folder}")
        ds = run_sweep(spec, folder, workers=self.workers, scheduler=self.scheduler,
                       progress=self.progress, runner=self.runner,
                       retry_failed=self.retry_failed, connect_timeout=self.connect_timeout)
        self.cases_run += int(ds.attrs.get("cases_run", 0))
        self.cases_reused += int(ds.attrs.get("cases_reused", 0))
        self._note(name, spec, ds, folder)
        return ds, folder

    def _note(self, name: str, spec: Mapping[str, Any], ds, folder: Path) -> None:
        """Collect the sweep's cases not done and those the fallback ran."""
        status = ds["status"].values
        for index in zip(*np.nonzero(status != "done")):
            self.failed.append({"study": name, "values": _grid_point(ds, index),
                                "status": str(status[index]),
                                "error": str(ds["error"].values[index])})
        asked = str(spec.get("set", {}).get("solver.coupling", "aitken"))
        for index in zip(*np.nonzero(status == "done")):
            used = _coupling_used(folder / str(ds["file"].values[index]))
            if used is not None and used != asked:
                self.fallbacks.append({"study": name, "values": _grid_point(ds, index),
                                       "coupling_used": used})
        bad = int(np.sum(status != "done"))
        if bad:
            self.log(f"[{name}] {bad} of {status.size} cases not done (see {folder})")


def _grid_point(ds, index) -> dict[str, Any]:
    """The coordinates of one grid point of a sweep's Dataset."""
    return {dim: json_ready(ds[dim].values[i]) for dim, i in zip(ds["status"].dims, index)}


def _coupling_used(path: Path) -> str | None:
    """The ``coupling_used`` attribute of a result file (None if absent)."""
    from flexfin.results.result import read_text_attribute

    return read_text_attribute(path, "coupling_used")


def _stderr_log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------
# Shared by the drivers
# --------------------------------------------------------------------------

def json_ready(obj: Any) -> Any:
    """Numbers, arrays and containers as strict JSON (NaN -> null)."""
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    """``data`` as strict, indented JSON (:func:`json_ready`) in ``path``."""
    path.write_text(json.dumps(json_ready(data), indent=1, allow_nan=False) + "\n",
                    encoding="utf-8")


def provenance(cfg: _RunConfig) -> dict[str, Any]:
    """The head of a study's JSON file: flexfin version, time, mode."""
    return {"flexfin_version": __version__,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "mode": cfg.tag or "full"}


def cycle_phase(ds, window: slice) -> np.ndarray:
    """t/T at the steps of ``window``, less the whole cycles before it."""
    phase = ds["time"].values[window] / period(ds)
    return phase - math.floor(phase[0] + 1e-9)


# --------------------------------------------------------------------------
# The example sweeps a study starts from
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepGrid:
    """A sweep file's base (a file path or a table), [set] and axes."""

    base: str | dict[str, Any]
    sets: dict[str, Any]
    axes: list[dict[str, Any]]


def paper_sweep(sweep_file: Path) -> SweepGrid:
    """Base, [set] (dotted keys) and axes of an example sweep file, read by
    :func:`flexfin.sweep.load_sweep`; a base file's path made absolute."""
    from flexfin.sweep import flatten_set, load_sweep

    spec = load_sweep(sweep_file)
    base = spec.base
    if isinstance(base, str):
        base = str((sweep_file.parent / base).resolve())
    axes = [axis.model_dump(mode="python", exclude_none=True) for axis in spec.axis]
    return SweepGrid(base, flatten_set(spec.set), axes)


def base_case(base):
    """The case of a sweep's base: a case file's path or a table."""
    from flexfin.case import case_from_dict, load_case

    return load_case(base) if isinstance(base, str) else case_from_dict(base)


def study_label(base, sets: Mapping[str, Any]) -> str:
    """The line that names a study's base case in its figure's title (its
    flexible part left out: the study varies it)."""
    import tomllib

    from flexfin.plots import case_label

    case = base_case(base).with_updates(dict(sets))
    return case_label(tomllib.loads(case.to_toml()), flexible=False)
