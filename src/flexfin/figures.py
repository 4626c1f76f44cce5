"""The paper's studies and figures (Figs. 2-7), and the validation suite.

Two drivers, both built on :func:`flexfin.sweep.run_sweep`, so every case
lands as a NetCDF file in ``<out>/sweeps/<study>/`` and a rerun into the same
folder runs only what is missing:

:func:`make_figures` (``flexfin figures``)
    ``fig2_convergence.png``  eta against steps per cycle and body panels
                              (one hinge, lambda = 0.8, Pi_k = 0.3);
    ``fig3_moore.png``        Ct, Cp against f c / U for a thin plate heaving
                              at its LE on a torsional spring, BEM against
                              :func:`flexfin.theory.moore_spring`;
    ``fig4_one_hinge.png``    A*, Ct, Cp, eta against Pi_k, one curve per
                              lambda, the rigid foil at Pi_k = 0;
    ``fig5_one_hinge_prime.png``  Ct', Cp' against Pi_k and their maps in
                              the (Pi_k, lambda) plane with eta contours;
    ``fig6_two_hinges.png``   the same for hinges at 0.2 and 0.7 (equal
                              Pi_k) beside the one-hinge curves;
    ``fig7_deflections.png``  theta_0, theta_1, theta_2 over the last cycle
                              of the two-hinge foil at Pi_k = 0.2, 0.35, 0.5;
    ``snapshot.png``          foil and wake of the two-hinge foil at the
                              Pi_k of fig. 7 nearest 0.35;
    ``figures_data.json``     the plotted numbers, the resonance Pi_k
                              (argmax of A*) per curve, the paper's claims
                              evaluated on the grid, failed cases.

:func:`run_validation` (``flexfin validate``)
    Garrick pure heave and pure pitch at small amplitude, the rigid limit
    of a very stiff hinge and the energy balance of a damped hinge;
    ``validation_report.md``, ``validation_data.json``,
    ``validation_garrick.png`` and ``validation_energy.png``.

What runs is described by a :class:`StudyConfig` / :class:`ValidationConfig`
(:func:`full_config`, :func:`quick_config`, ...); tests pass tinier ones.
The flexible studies use ``coupling = "iqn"`` (the same answer as Aitken,
fewer iterations); a hinged case that fails with it is run again with
``aitken`` (:func:`simulate_with_fallback`; listed under
``coupling_fallbacks`` in the JSON files). Full mode takes its one- and two-hinge grids and base
cases from ``examples/paper_one_hinge.toml`` and ``paper_two_hinges.toml``
at their resolution; every other full-mode study uses the same base cases.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import sys
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexfin._version import __version__

__all__ = [
    "StudyConfig",
    "ValidationConfig",
    "full_config",
    "quick_config",
    "full_validation_config",
    "quick_validation_config",
    "make_figures",
    "run_validation",
    "FIGURE_FILES",
    "VALIDATION_FILES",
    "examples_dir",
    "simulate_with_fallback",
]

FIGURE_FILES = ("fig2_convergence.png", "fig3_moore.png", "fig4_one_hinge.png",
                "fig5_one_hinge_prime.png", "fig6_two_hinges.png", "fig7_deflections.png",
                "snapshot.png")
VALIDATION_FILES = ("validation_report.md", "validation_data.json",
                    "validation_garrick.png", "validation_energy.png")

_CURVE_KEYS = ("A_star", "Ct", "Cp", "eta", "Ct_prime", "Cp_prime", "Cp_actuator", "St",
               "fsi_iterations_mean")


# --------------------------------------------------------------------------
# Configurations
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class _RunConfig:
    """What every study of this module shares: a tag for its folders, the
    coupling of its flexible cases (with a retry by Aitken on failure) and
    the examples folder (None: the package's)."""

    tag: str = ""
    coupling: str = "iqn"
    coupling_fallback: bool = True
    examples: Path | None = None


# The quick modes' coarse resolution: seconds per case, not converged.
_QUICK_RESOLUTION = {"foil.panels": 60, "solver.steps_per_cycle": 60,
                     "solver.max_cycles": 3, "solver.min_cycles": 3}


@dataclass(frozen=True)
class StudyConfig(_RunConfig):
    """What :func:`make_figures` runs.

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


@dataclass(frozen=True)
class ValidationConfig(_RunConfig):
    """What :func:`run_validation` runs.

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
        energy_resolution={"solver.max_cycles": 4, "solver.min_cycles": 4})


def examples_dir(config_examples: Path | None = None) -> Path:
    """The ``examples`` folder: the given one, the checkout's, or ./examples."""
    candidates = [Path(config_examples)] if config_examples is not None else []
    candidates += [Path(__file__).resolve().parents[2] / "examples", Path.cwd() / "examples"]
    for folder in candidates:
        if (folder / "one_hinge.toml").is_file():
            return folder.resolve()
    from flexfin.sweep import SweepError

    raise SweepError("sweep error: cannot find the examples folder (with one_hinge.toml, "
                     "paper_one_hinge.toml, ...); run from the flexfin checkout")


# --------------------------------------------------------------------------
# Running studies through run_sweep
# --------------------------------------------------------------------------

def simulate_with_fallback(case):
    """:func:`flexfin.simulation.simulate`, and when a hinged case fails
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
    from flexfin.simulation import simulate

    scheme = case.solver.coupling
    try:
        result = simulate(case, progress=False)
    except SimulationError as first:
        if scheme == "aitken" or not case.hinge:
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


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted keys ({"foil": {"panels": 40}} -> foil.panels)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _json_ready(obj: Any) -> Any:
    """Numbers, arrays and containers as strict JSON (NaN -> null)."""
    if isinstance(obj, Mapping):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_ready(obj.tolist())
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


class _Studies:
    """Runs sweep specs into ``<out>/sweeps/<name>`` and collects failures."""

    def __init__(self, root: Path, tag: str, workers, scheduler, progress, log,
                 fallback: bool = True, retry_failed: bool = False):
        self.retry_failed = retry_failed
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
                       retry_failed=self.retry_failed)
        self.cases_run += int(ds.attrs.get("cases_run", 0))
        self.cases_reused += int(ds.attrs.get("cases_reused", 0))
        status = ds["status"].values
        for index in zip(*np.nonzero(status != "done")):
            where = {dim: _json_ready(ds[dim].values[i]) for dim, i in zip(ds["status"].dims, index)}
            self.failed.append({"study": name, "values": where, "status": str(status[index]),
                                "error": str(ds["error"].values[index])})
        for index in zip(*np.nonzero(status == "done")):
            used = _coupling_used(folder / str(ds["file"].values[index]))
            asked = _coupling_asked(spec)
            if used is not None and used != asked:
                where = {dim: _json_ready(ds[dim].values[i])
                         for dim, i in zip(ds["status"].dims, index)}
                self.fallbacks.append({"study": name, "values": where, "coupling_used": used})
        bad = int(np.sum(status != "done"))
        if bad:
            self.log(f"[{name}] {bad} of {status.size} cases not done (see {folder})")
        return ds, folder


def _coupling_used(path: Path) -> str | None:
    """The ``coupling_used`` attribute of a result file (None if absent)."""
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            value = ds.attrs.get("coupling_used")
    except (OSError, ValueError):
        return None
    return str(value) if value is not None else None


def _coupling_asked(spec: Mapping[str, Any]) -> str:
    return str(spec.get("set", {}).get("solver.coupling", "aitken"))


def _grid(ds, key: str, dims: Sequence[str]) -> np.ndarray:
    return np.asarray(ds[key].transpose(*dims).values, dtype=float)


def _resonance(pi_k: np.ndarray, a_star: np.ndarray) -> dict[str, float | None]:
    """argmax of A* on the grid, and the vertex of a parabola through it
    and its neighbours (when the maximum is interior)."""
    a_star = np.asarray(a_star, dtype=float)
    if not np.any(np.isfinite(a_star)):
        return {"grid": None, "parabolic": None, "A_star_max": None}
    i = int(np.nanargmax(a_star))
    out = {"grid": float(pi_k[i]), "parabolic": None, "A_star_max": float(a_star[i])}
    if 0 < i < len(pi_k) - 1 and np.all(np.isfinite(a_star[i - 1:i + 2])):
        c2, c1, _ = np.polyfit(pi_k[i - 1:i + 2], a_star[i - 1:i + 2], 2)
        if c2 < 0:
            out["parabolic"] = float(-c1 / (2 * c2))
    return out


def _any_result(sweeps):
    """The Result of the first finished case of the first sweep that has one."""
    from flexfin.results import open_result

    for ds, folder in sweeps:
        status = ds["status"].values.ravel()
        files = ds["file"].values.ravel()
        for state, name in zip(status, files):
            if state == "done":
                return open_result(Path(folder) / str(name))
    return None


def _last_cycle(ds) -> slice:
    spc = int(ds.attrs.get("steps_per_cycle", ds.sizes["time"]))
    n = ds.sizes["time"]
    start = (n // spc - 1) * spc if n >= spc else 0
    return slice(start, start + spc)


def _default_log(quiet: bool) -> Callable[[str], None]:
    if quiet:
        return lambda message: None
    return lambda message: print(message, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------
# The figures
# --------------------------------------------------------------------------

def _one_hinge_axes(cfg: StudyConfig, sweep_file: Path) -> tuple[list, dict, str]:
    """Axes, [set] and base of the one-/two-hinge studies from an example
    sweep file, with the config's grid values when it gives them."""
    data = tomllib.loads(sweep_file.read_text(encoding="utf-8"))
    base = data.get("base", {})
    if isinstance(base, str):
        base = str((sweep_file.parent / base).resolve())
    sets = _flatten(data.get("set", {}))
    return data["axis"], sets, base


def make_figures(out_dir, config: StudyConfig | None = None, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool | None = None,
                 log: Callable[[str], None] | None = None,
                 retry_failed: bool = False, sweeps_dir=None) -> dict[str, Any]:
    """Run what is missing and write the figures and ``figures_data.json``
    into ``out_dir``; return the data written to the JSON file.

    ``config``: default :func:`full_config`. ``workers``, ``scheduler`` and
    ``progress`` go to :func:`flexfin.sweep.run_sweep`; ``retry_failed``
    reruns cases that failed before (else they are kept as failed). The
    sweeps go into ``sweeps_dir`` (default ``out_dir/sweeps``). A failed
    case leaves a gap in its curve and is listed under ``failed_cases``.
    """
    from flexfin.case import case_from_dict, load_case
    from flexfin.plots import (plot_convergence, plot_deflections, plot_moore, plot_one_hinge,
                               plot_one_hinge_prime, plot_snapshot, plot_two_hinges)
    from flexfin.results import open_result

    cfg = config or full_config()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = log or _default_log(False)
    ex = examples_dir(cfg.examples)
    root = Path(sweeps_dir) if sweeps_dir is not None else out / "sweeps"
    studies = _Studies(root, cfg.tag, workers, scheduler, progress, log, cfg.coupling_fallback,
                       retry_failed)
    common = {**dict(cfg.resolution), "solver.coupling": cfg.coupling}

    # ---- Figs. 4-5: one hinge, and the rigid foil at the same resolution --
    one_axes, one_set, one_base = _one_hinge_axes(cfg, ex / "paper_one_hinge.toml")
    if cfg.lambdas is not None or cfg.pi_ks is not None:
        file_axes = {a.get("name"): a for a in one_axes}
        one_axes = [
            {"name": "lambda", "key": "hinge[0].position", "values": list(cfg.lambdas)}
            if cfg.lambdas is not None else file_axes["lambda"],
            {"name": "pi_k", "key": "hinge[0].pi_k", "values": list(cfg.pi_ks)}
            if cfg.pi_ks is not None else file_axes["pi_k"],
        ]
    one_sets = {**one_set, **common}
    one_ds, one_folder = studies.run("one_hinge", one_base, one_sets, one_axes,
                            "one hinge: lambda x Pi_k (Figs. 4-5)")
    rigid_ds, rigid_folder = studies.run("rigid", one_base, one_sets,
                              [{"name": "foil_kind", "key": "hinge", "values": [[]],
                                "labels": ["rigid"]}], "the rigid foil (Pi_k = 0)")
    rigid = {}
    if str(rigid_ds["status"].values.ravel()[0]) == "done":
        rigid = {k: float(rigid_ds[k].values.ravel()[0]) for k in _CURVE_KEYS if k in rigid_ds}

    dims = ("lambda", "pi_k")
    lambdas = np.asarray(one_ds["lambda"].values, dtype=float)
    pi_k = np.asarray(one_ds["pi_k"].values, dtype=float)
    one = {"lambda": lambdas, "pi_k": pi_k, "rigid": rigid}
    for key in _CURVE_KEYS:
        one[key] = _grid(one_ds, key, dims)
    plot_one_hinge(one, out / "fig4_one_hinge.png")
    plot_one_hinge_prime(one, out / "fig5_one_hinge_prime.png")

    # ---- Fig. 6: two hinges ------------------------------------------------
    two_axes, two_set, two_base = _one_hinge_axes(cfg, ex / "paper_two_hinges.toml")
    if cfg.two_hinge_pi_ks is not None:
        two_axes = [{"name": "pi_k", "key": "hinge[*].pi_k", "values": list(cfg.two_hinge_pi_ks)}]
    two_sets = {**two_set, **common}
    two_ds, two_folder = studies.run("two_hinges", two_base, two_sets, two_axes,
                            "two hinges, equal Pi_k (Fig. 6)")
    two_pi_k = np.asarray(two_ds["pi_k"].values, dtype=float)
    two = {"pi_k": two_pi_k, "rigid": rigid, "one_hinge": one}
    for key in _CURVE_KEYS:
        two[key] = np.asarray(two_ds[key].values, dtype=float)
    two_case = load_case(two_base) if isinstance(two_base, str) else case_from_dict(two_base)
    two["positions"] = [h.position for h in two_case.hinges]
    plot_two_hinges(two, out / "fig6_two_hinges.png")

    # ---- Fig. 7 and the snapshot: two hinges at three Pi_k -----------------
    # Cases on the two-hinge grid are read from there; the others run apart.
    sources: dict[float, tuple[str, Path]] = {}
    extra = []
    for pk in cfg.deflection_pi_ks:
        match = np.nonzero(np.isclose(two_pi_k, pk, rtol=0, atol=1e-9))[0]
        if match.size:
            sources[float(pk)] = (str(two_ds["status"].values[match[0]]),
                                  two_folder / str(two_ds["file"].values[match[0]]))
        else:
            extra.append(float(pk))
    defl_ds, defl_folder = two_ds, two_folder
    if extra:
        defl_ds, defl_folder = studies.run(
            "two_hinges_deflections", two_base, two_sets,
            [{"name": "pi_k", "key": "hinge[*].pi_k", "values": extra}],
            "two hinges: deflection histories (Fig. 7)")
        for i, pk in enumerate(extra):
            sources[pk] = (str(defl_ds["status"].values[i]),
                           defl_folder / str(defl_ds["file"].values[i]))
    deflections = []
    snapshot_source = None
    target = min(cfg.deflection_pi_ks, key=lambda p: abs(p - 0.35))
    for pk in cfg.deflection_pi_ks:
        state, path = sources[float(pk)]
        if state != "done":
            continue
        result = open_result(path)
        ds = result.dataset
        window = _last_cycle(ds)
        time = ds["time"].values[window]
        period = 1.0 / float(ds.attrs["frequency"])
        phase = time / period
        phase = phase - math.floor(phase[0] + 1e-9)
        theta = np.column_stack([ds["theta"].values[window, 0]]
                                + [ds["hinge_deflection"].values[window, j]
                                   for j in range(ds.sizes.get("hinge", 0))])
        theta = np.degrees(theta)
        deflections.append({"pi_k": float(pk), "t": phase, "theta": theta,
                            "amplitude_deg": [float(0.5 * np.ptp(theta[:, j]))
                                              for j in range(theta.shape[1])]})
        if pk == target:
            snapshot_source = result
    plot_deflections({"cases": deflections}, out / "fig7_deflections.png")
    if snapshot_source is None:  # those cases failed: any finished one will do
        snapshot_source = _any_result([(defl_ds, defl_folder), (two_ds, two_folder),
                                       (one_ds, one_folder), (rigid_ds, rigid_folder)])
    snapshot_case = None
    if snapshot_source is not None:
        plot_snapshot(snapshot_source, out / "snapshot.png")
        snapshot_case = json.loads(snapshot_source.dataset.attrs.get("sweep_values_json", "{}"))
        snapshot_case["sweep"] = snapshot_source.dataset.attrs.get("sweep_name", "")

    # ---- Fig. 2: convergence ----------------------------------------------
    conv_sets = {**one_sets, "hinge[0].position": cfg.convergence_lambda,
                 "hinge[0].pi_k": cfg.convergence_pi_k}
    steps_ds, _ = studies.run("convergence_steps", one_base, conv_sets,
                              [{"name": "steps_per_cycle", "key": "solver.steps_per_cycle",
                                "values": [int(v) for v in cfg.convergence_steps]}],
                              "eta against steps per cycle (Fig. 2a)")
    panels_ds, _ = studies.run("convergence_panels", one_base, conv_sets,
                               [{"name": "panels", "key": "foil.panels",
                                 "values": [int(v) for v in cfg.convergence_panels]}],
                               "eta against body panels (Fig. 2b)")
    base_case = (load_case(one_base) if isinstance(one_base, str)
                 else case_from_dict(one_base)).with_updates(conv_sets)
    conv = {"lambda": cfg.convergence_lambda, "pi_k": cfg.convergence_pi_k,
            "steps": [int(v) for v in cfg.convergence_steps],
            "eta_steps": np.asarray(steps_ds["eta"].values, dtype=float),
            "panels_at_steps": base_case.foil.panels,
            "panels": [int(v) for v in cfg.convergence_panels],
            "eta_panels": np.asarray(panels_ds["eta"].values, dtype=float),
            "steps_at_panels": base_case.solver.steps_per_cycle}
    plot_convergence(conv, out / "fig2_convergence.png")

    # ---- Fig. 3: Moore's spring plate --------------------------------------
    moore = _moore_study(cfg, studies, one_base)
    plot_moore(moore, out / "fig3_moore.png")

    # ---- The numbers -------------------------------------------------------
    data = _figures_data(cfg, one, two, rigid, deflections, conv, moore, studies)
    data["snapshot_case"] = snapshot_case
    (out / "figures_data.json").write_text(json.dumps(_json_ready(data), indent=1,
                                                      allow_nan=False) + "\n", encoding="utf-8")
    log(f"figures written to {out} ({studies.cases_run} cases run, "
        f"{studies.cases_reused} reused, {len(studies.failed)} not done)")
    return data


def _moore_study(cfg: StudyConfig, studies: _Studies, one_base) -> dict[str, Any]:
    """BEM and Moore (2014) for the LE-spring plate at each S and k."""
    from flexfin import theory
    from flexfin.case import case_from_dict, load_case
    from flexfin.geometry import build_foil
    from flexfin.simulation import make_chain

    ref = load_case(one_base) if isinstance(one_base, str) else case_from_dict(one_base)
    chord, speed, rho = ref.foil.chord, ref.fluid.speed, ref.fluid.density
    h0 = cfg.moore_heave * chord
    sets = {**dict(cfg.moore_resolution), "solver.coupling": cfg.coupling,
            "foil.thickness": cfg.moore_thickness, "motion.pitch_amplitude_deg": 0.0,
            "motion.heave_amplitude": h0,
            "hinge": [{"position": 0.0, "stiffness": 1.0}]}
    stiff = [float(theory.moore_stiffness_to_dimensional(S, chord=chord, speed=speed,
                                                         density=rho)) for S in cfg.moore_S]
    freqs = [float(k) * speed / chord for k in cfg.moore_k]
    ds, _ = studies.run("moore", one_base, sets,
                        [{"name": "stiffness", "key": "hinge[0].stiffness", "values": stiff},
                         {"name": "frequency", "key": "motion.frequency", "values": freqs}],
                        "LE spring plate in heave against Moore (2014) (Fig. 3)")
    # The theory with the BEM foil's own mass (rho_s = foil.density).
    case = ref.with_updates({**sets, "hinge[0].stiffness": stiff[0], "motion.frequency": freqs[0]})
    geometry = build_foil(chord, case.foil.section, case.foil.thickness, case.foil.panels, (0.0,))
    chain = make_chain(case, geometry)
    mass = dict(mass=float(np.sum(chain.mass)), inertia_le=float(chain.inertia[-1]),
                static_moment=float(chain.static[-1]))
    k_fine = np.linspace(min(cfg.moore_k) * 0.8, max(cfg.moore_k) * 1.05, 200)
    out: dict[str, Any] = {"S": list(cfg.moore_S), "k": list(cfg.moore_k), "heave": cfg.moore_heave,
                           "k_theory": k_fine, "plate_mass_ratio": mass["mass"] / (rho * chord**2)}
    for key in ("Ct", "Cp", "Cp_actuator", "A_star"):
        out[key] = _grid(ds, key, ("stiffness", "frequency"))
    ct_th, cp_th, ct_pt, cp_pt = [], [], [], []
    for ks in stiff:
        line = theory.moore_spring(chord=chord, speed=speed, frequency=k_fine * speed / chord,
                                   heave_amplitude=h0, stiffness=ks, density=rho, **mass)
        pts = theory.moore_spring(chord=chord, speed=speed, frequency=np.asarray(freqs),
                                  heave_amplitude=h0, stiffness=ks, density=rho, **mass)
        ct_th.append(np.asarray(line.Ct)), cp_th.append(np.asarray(line.Cp))
        ct_pt.append(np.asarray(pts.Ct)), cp_pt.append(np.asarray(pts.Cp))
    out.update(Ct_theory=np.array(ct_th), Cp_theory=np.array(cp_th),
               Ct_theory_at_k=np.array(ct_pt), Cp_theory_at_k=np.array(cp_pt))
    return out


def _figures_data(cfg, one, two, rigid, deflections, conv, moore, studies) -> dict[str, Any]:
    lambdas, pi_k = one["lambda"], one["pi_k"]
    curves = {f"{lam:g}": {key: one[key][i] for key in _CURVE_KEYS}
              for i, lam in enumerate(lambdas)}
    resonance = {f"{lam:g}": _resonance(pi_k, one["A_star"][i]) for i, lam in enumerate(lambdas)}
    two_res = _resonance(two["pi_k"], two["A_star"])

    # The paper's claims (SPEC Sec. 6), evaluated on this grid.
    claims: dict[str, Any] = {}
    grid_res = [r["grid"] for r in resonance.values() if r["grid"] is not None]
    claims["resonance_pi_k_per_lambda"] = {k: r["grid"] for k, r in resonance.items()}
    claims["resonance_pi_k_spread"] = (max(grid_res) - min(grid_res)) if grid_res else None
    eta = one["eta"]
    if np.any(np.isfinite(eta)):
        i, j = np.unravel_index(np.nanargmax(eta), eta.shape)
        claims["eta_max_one_hinge"] = {"eta": eta[i, j], "lambda": lambdas[i], "pi_k": pi_k[j]}
        if rigid.get("eta"):
            claims["eta_max_over_rigid"] = eta[i, j] / rigid["eta"]
    claims["Ct_mean_over_pi_k_per_lambda"] = {f"{lam:g}": np.nanmean(one["Ct"][i])
                                              if np.any(np.isfinite(one["Ct"][i])) else None
                                              for i, lam in enumerate(lambdas)}
    claims["eta_increasing_with_pi_k_per_lambda"] = {
        f"{lam:g}": bool(np.all(np.diff(one["eta"][i]) > 0)) for i, lam in enumerate(lambdas)}
    claims["A_star_peak_per_lambda"] = {k: r["A_star_max"] for k, r in resonance.items()}
    claims["two_hinge_resonance_pi_k"] = two_res["grid"]
    # Two hinges against every one-hinge foil, Pi_k > 0.3, where the grids share Pi_k.
    beats = {}
    for j, pk in enumerate(two["pi_k"]):
        if pk <= 0.3:
            continue
        match = np.nonzero(np.isclose(pi_k, pk))[0]
        if match.size and np.isfinite(two["Ct"][j]):
            best = np.nanmax(one["Ct"][:, match[0]])
            beats[f"{pk:.4g}"] = {"Ct_two": two["Ct"][j], "Ct_best_one": best,
                                  "two_beats_all": bool(two["Ct"][j] > best)}
    claims["two_hinge_Ct_vs_best_one_hinge_pi_k_gt_0.3"] = beats

    steps_eta, panels_eta = np.asarray(conv["eta_steps"]), np.asarray(conv["eta_panels"])

    def last_change(values):
        v = values[np.isfinite(values)]
        return float(abs(v[-1] - v[-2]) / abs(v[-1])) if v.size >= 2 and v[-1] != 0 else None

    moore_err = {}
    for key in ("Ct", "Cp"):
        bem, th = np.asarray(moore[key]), np.asarray(moore[f"{key}_theory_at_k"])
        with np.errstate(divide="ignore", invalid="ignore"):
            moore_err[key] = (bem - th) / np.abs(th)
    return {
        "flexfin_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "mode": cfg.tag or "full",
        "resolution": dict(cfg.resolution) or "examples' default",
        "coupling": cfg.coupling,
        "rigid": rigid,
        "one_hinge": {"lambda": lambdas, "pi_k": pi_k, "curves": curves,
                      "resonance_pi_k": resonance},
        "two_hinges": {"positions": two["positions"], "pi_k": two["pi_k"],
                       "curve": {key: two[key] for key in _CURVE_KEYS},
                       "resonance_pi_k": two_res},
        "deflections": [{"pi_k": d["pi_k"], "amplitude_deg": dict(zip(
            [f"theta_{j}" for j in range(len(d["amplitude_deg"]))], d["amplitude_deg"]))}
            for d in deflections],
        "convergence": {**{k: conv[k] for k in ("lambda", "pi_k", "steps", "panels",
                                                "panels_at_steps", "steps_at_panels")},
                        "eta_steps": steps_eta, "eta_panels": panels_eta,
                        "relative_change_last_steps": last_change(steps_eta),
                        "relative_change_last_panels": last_change(panels_eta)},
        "moore": {"S": moore["S"], "k": moore["k"], "heave_over_chord": moore["heave"],
                  "plate_mass_ratio_R": moore["plate_mass_ratio"],
                  "bem": {k: moore[k] for k in ("Ct", "Cp", "Cp_actuator")},
                  "theory": {"Ct": moore["Ct_theory_at_k"], "Cp": moore["Cp_theory_at_k"]},
                  "relative_error": moore_err},
        "claims": claims,
        "failed_cases": studies.failed,
        "coupling_fallbacks": studies.fallbacks,
        "cases_run": studies.cases_run,
        "cases_reused": studies.cases_reused,
        "files": [name for name in FIGURE_FILES],
    }


# --------------------------------------------------------------------------
# The validation suite
# --------------------------------------------------------------------------

def _rel(bem, ref) -> float:
    bem, ref = float(bem), float(ref)
    if not (math.isfinite(bem) and math.isfinite(ref)) or ref == 0:
        return math.nan
    return (bem - ref) / abs(ref)


def _garrick_study(kind: str, cfg: ValidationConfig, studies: _Studies) -> dict[str, Any]:
    from flexfin import theory
    from flexfin.case import case_from_dict

    base = {"foil": {"thickness": cfg.thickness}}
    ref = case_from_dict(base)
    chord, speed, rho = ref.foil.chord, ref.fluid.speed, ref.fluid.density
    ks = np.asarray(cfg.garrick_k, dtype=float)
    freqs = ks * speed / chord
    ratio = 0.5 * cfg.strouhal / ks  # h0/c, or sin(theta0)
    if kind == "heave":
        sets = {"motion.pitch_amplitude_deg": 0.0, "motion.heave_amplitude": 0.01 * chord}
        member = {"name": "heave_amplitude", "key": "motion.heave_amplitude",
                  "values": [float(r * chord) for r in ratio]}
    else:
        sets = {"motion.heave_amplitude": 0.0, "motion.pivot": 0.0}
        member = {"name": "pitch_amplitude_deg", "key": "motion.pitch_amplitude_deg",
                  "values": [float(math.degrees(math.asin(r))) for r in ratio]}
    sets.update(cfg.garrick_resolution)
    ds, _ = studies.run(f"garrick_{kind}", base, sets,
                        [{"name": "k", "zip": [{"name": "frequency", "key": "motion.frequency",
                                                "values": [float(f) for f in freqs]}, member]}],
                        f"rigid thin foil in pure {kind} against Garrick")

    def garrick(k, r):
        f = np.asarray(k) * speed / chord
        if kind == "heave":
            return theory.garrick(chord=chord, speed=speed, frequency=f, pitch_amplitude=0.0,
                                  heave_amplitude=np.asarray(r) * chord, density=rho)
        return theory.garrick(chord=chord, speed=speed, frequency=f,
                              pitch_amplitude=np.arcsin(r), pivot=0.0, density=rho)

    th = garrick(ks, ratio)
    k_fine = np.linspace(ks.min() * 0.8, ks.max() * 1.1, 200)
    line = garrick(k_fine, 0.5 * cfg.strouhal / k_fine)
    rows = []
    for i, k in enumerate(ks):
        row = {"k": float(k), "amplitude": float(member["values"][i]),
               "status": str(ds["status"].values[i])}
        for key in ("Ct", "Cp", "eta"):
            bem = float(ds[key].values[i])
            ref = float(np.asarray(getattr(th, key))[i])
            row.update({f"{key}_bem": bem, f"{key}_theory": ref, f"{key}_rel_error": _rel(bem, ref)})
        row["St"] = float(ds["St"].values[i])
        row["cycles"] = float(ds["cycles"].values[i])
        rows.append(row)
    return {"rows": rows, "plot": {"k": ks, "Ct": ds["Ct"].values, "Cp": ds["Cp"].values,
                                   "k_theory": k_fine, "Ct_theory": np.asarray(line.Ct),
                                   "Cp_theory": np.asarray(line.Cp)}}


def _fmt(value, spec: str = ".4g") -> str:
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    value = float(value)
    return "n/a" if not math.isfinite(value) else format(value, spec)


def _pct(value) -> str:
    if value is None or not math.isfinite(float(value)):
        return "n/a"
    return f"{100 * float(value):+.2f}%"


def run_validation(out_dir, config: ValidationConfig | None = None, *, workers: int | None = None,
                   scheduler: str | None = None, progress: bool | None = None,
                   log: Callable[[str], None] | None = None,
                   retry_failed: bool = False, sweeps_dir=None) -> dict[str, Any]:
    """Run the validation suite into ``out_dir`` (sweeps under
    ``sweeps_dir``, default ``out_dir/sweeps``) and write ``validation_report.md``,
    ``validation_data.json`` and the two PNG plots; return the data."""
    from flexfin.plots import plot_energy_balance, plot_garrick_validation
    from flexfin.results import open_result

    cfg = config or full_validation_config()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = log or _default_log(False)
    ex = examples_dir(cfg.examples)
    root = Path(sweeps_dir) if sweeps_dir is not None else out / "sweeps"
    studies = _Studies(root, cfg.tag, workers, scheduler, progress, log, cfg.coupling_fallback,
                       retry_failed)
    garrick = {kind: _garrick_study(kind, cfg, studies)
               for kind in ("heave", "pitch")}
    plot_garrick_validation({kind: g["plot"] for kind, g in garrick.items()},
                            out / "validation_garrick.png")

    # Rigid limit: a very stiff hinge against the rigid foil.
    base = str(ex / "one_hinge.toml")
    flex_sets = {**dict(cfg.flexible_resolution), "solver.coupling": cfg.coupling}
    stiff_hinge = {"position": cfg.rigid_limit_lambda, "pi_k": cfg.rigid_limit_pi_k}
    lim_ds, _ = studies.run("rigid_limit", base, flex_sets,
                            [{"name": "foil_kind", "key": "hinge",
                              "values": [[], [stiff_hinge]], "labels": ["rigid", "stiff_hinge"]}],
                            "a very stiff hinge against the rigid foil")
    rigid_limit = []
    for key in ("Ct", "Cp", "eta", "A_star"):
        r, s = (float(v) for v in lim_ds[key].values)
        rigid_limit.append({"metric": key, "rigid": r, "stiff_hinge": s, "rel_diff": _rel(s, r)})

    # Energy balance of a damped hinge.
    energy_sets = {**flex_sets, **dict(cfg.energy_resolution)}
    en_ds, en_folder = studies.run("energy_balance", base, energy_sets,
                                   [{"name": "foil_kind", "key": "hinge",
                                     "values": [[dict(cfg.energy_hinge)]], "labels": ["damped"]}],
                                   "actuator power = fluid power + damper loss")
    energy: dict[str, Any] = {"hinge": dict(cfg.energy_hinge), "status": str(en_ds["status"].values[0])}
    for key in ("Cp_actuator", "Cp_fluid", "Cp_damping", "Cp"):
        energy[key] = float(en_ds[key].values[0]) if key in en_ds else math.nan
    energy["Cp_fluid_plus_damping"] = energy["Cp_fluid"] + energy["Cp_damping"]
    energy["rel_error"] = _rel(energy["Cp_actuator"], energy["Cp_fluid_plus_damping"])
    energy["damping_share"] = (energy["Cp_damping"] / energy["Cp_actuator"]
                               if energy["Cp_actuator"] else math.nan)
    energy_plot = {"t": [], "power_actuator": [], "power_fluid": [], "power_damping": []}
    if energy["status"] == "done":
        ds = open_result(en_folder / str(en_ds["file"].values[0])).dataset
        window = _last_cycle(ds)
        phase = ds["time"].values[window] * float(ds.attrs["frequency"])
        energy_plot = {"t": phase - math.floor(phase[0] + 1e-9),
                       **{k: ds[k].values[window] for k in
                          ("power_actuator", "power_fluid", "power_damping")}}
    hinge = cfg.energy_hinge
    energy_plot["title"] = (f"Energy balance: hinge at x/c = {hinge['position']:g}, "
                            f"$\\Pi_k$ = {hinge['pi_k']:g}, damping {hinge.get('damping', 0):g} N m s/rad")
    plot_energy_balance(energy_plot, out / "validation_energy.png")

    data = {
        "flexfin_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "mode": cfg.tag or "full",
        "config": {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)
                   if f.name != "examples"},
        "garrick": {kind: g["rows"] for kind, g in garrick.items()},
        "rigid_limit": rigid_limit,
        "energy_balance": energy,
        "failed_cases": studies.failed,
        "coupling_fallbacks": studies.fallbacks,
    }
    (out / "validation_data.json").write_text(
        json.dumps(_json_ready(data), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    (out / "validation_report.md").write_text(_report(data, cfg), encoding="utf-8")
    log(f"validation report written to {out / 'validation_report.md'}")
    return data


def _report(data: dict[str, Any], cfg: ValidationConfig) -> str:
    g_res = dict(cfg.garrick_resolution)
    f_res = dict(cfg.flexible_resolution) or "the examples' default (examples/one_hinge.toml)"
    lines = [
        "# flexfin validation report",
        "",
        f"Written by `flexfin validate` ({data['mode']} mode), flexfin {data['flexfin_version']}, "
        f"{data['created']}. Numbers: `validation_data.json`; the cases: `sweeps/`.",
        "",
        "Relative error = (BEM - reference) / |reference|. Reduced frequency k = f c / U "
        "(Theodorsen's k_T = pi k).",
        "",
        "## 1. Garrick (1936): rigid thin foil at small amplitude",
        "",
        f"Teardrop t/c = {cfg.thickness:g}; output Strouhal number St = f A / U = "
        f"{cfg.strouhal:g} at every k (heave h0/c = St / (2k); pitch about the LE, "
        f"sin theta0 = St / (2k)); resolution {g_res}. Garrick's theory is linear "
        "thin-plate theory (zero thickness, flat wake): thickness, finite amplitude and wake "
        "roll-up account for part of any difference.",
        "",
    ]
    for kind, title in (("heave", "### 1a. Pure heave"), ("pitch", "### 1b. Pure pitch about the leading edge")):
        amp = "h0 (m)" if kind == "heave" else "theta0 (deg)"
        lines += [title, "",
                  f"| k | {amp} | Ct BEM | Ct Garrick | err | Cp BEM | Cp Garrick | err | "
                  "eta BEM | eta Garrick | err |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in data["garrick"][kind]:
            if r["status"] != "done":
                lines.append(f"| {r['k']:g} | {_fmt(r['amplitude'])} | {r['status']} | | | | | | | | |")
                continue
            lines.append(
                f"| {r['k']:g} | {_fmt(r['amplitude'])} | {_fmt(r['Ct_bem'])} | {_fmt(r['Ct_theory'])} "
                f"| {_pct(r['Ct_rel_error'])} | {_fmt(r['Cp_bem'])} | {_fmt(r['Cp_theory'])} "
                f"| {_pct(r['Cp_rel_error'])} | {_fmt(r['eta_bem'])} | {_fmt(r['eta_theory'])} "
                f"| {_pct(r['eta_rel_error'])} |")
        lines.append("")
    lines += ["![BEM against Garrick](validation_garrick.png)", "",
              "## 2. Rigid limit", "",
              f"A hinge at x/c = {cfg.rigid_limit_lambda:g} with Pi_k = {cfg.rigid_limit_pi_k:g} "
              f"(a spring ~1/Pi_k^2 times stiffer than the fluid's added-mass moment) against the "
              f"rigid foil; resolution {f_res}.", "",
              "| metric | rigid | stiff hinge | rel. difference |", "|---|---|---|---|"]
    for r in data["rigid_limit"]:
        lines.append(f"| {r['metric']} | {_fmt(r['rigid'], '.6g')} | {_fmt(r['stiff_hinge'], '.6g')} "
                     f"| {_pct(r['rel_diff'])} |")
    e = data["energy_balance"]
    h = e["hinge"]
    lines += ["", "## 3. Energy balance", "",
              f"A damped hinge (x/c = {h['position']:g}, Pi_k = {h['pi_k']:g}, damping "
              f"{h.get('damping', 0):g} N m s/rad per unit span); in a periodic state the "
              "actuator's mean power equals the power into the fluid plus the damper's loss.", "",
              "| Cp_actuator | Cp_fluid | Cp_damping | Cp_fluid + Cp_damping | rel. error | damper share |",
              "|---|---|---|---|---|---|",
              f"| {_fmt(e['Cp_actuator'], '.6g')} | {_fmt(e['Cp_fluid'], '.6g')} | "
              f"{_fmt(e['Cp_damping'], '.6g')} | {_fmt(e['Cp_fluid_plus_damping'], '.6g')} | "
              f"{_pct(e['rel_error'])} | {_pct(e['damping_share'])} |",
              "", "![Energy balance over the last cycle](validation_energy.png)", ""]
    if data["coupling_fallbacks"]:
        lines += ["## Coupling fallbacks", "",
                  f"These cases failed with coupling = \"{cfg.coupling}\" (no convergence, or a "
                  "diverging run) and were "
                  "run again with \"aitken\" (the same coupled solution):", ""]
        lines += [f"- {f['study']}: {json.dumps(_json_ready(f['values']))}"
                  for f in data["coupling_fallbacks"]]
        lines.append("")
    if data["failed_cases"]:
        lines += ["## Cases not done", "", "| study | values | status | error |", "|---|---|---|---|"]
        for f in data["failed_cases"]:
            lines.append(f"| {f['study']} | {json.dumps(_json_ready(f['values']))} | {f['status']} "
                         f"| {f['error'][:200]} |")
        lines.append("")
    return "\n".join(lines)
