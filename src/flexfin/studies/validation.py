"""The validation suite: :func:`run_validation` (``flexfin validate``).

Garrick pure heave and pure pitch at small amplitude, the rigid limit of a
very stiff hinge and the energy balance of a damped hinge (what runs: a
:class:`flexfin.studies.runner.ValidationConfig`); writes ``validation_report.md``,
``validation_data.json``, ``validation_garrick.png`` and
``validation_energy.png``. docs/validation.md discusses the results.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from flexfin.results.result import last_cycles
from flexfin.studies.runner import (
    StudyRunner,
    ValidationConfig,
    cycle_phase,
    examples_dir,
    full_validation_config,
    json_ready,
    provenance,
    write_json,
)

__all__ = ["run_validation", "validation_checks", "VALIDATION_FILES"]

VALIDATION_FILES = ("validation_report.md", "validation_data.json",
                    "validation_garrick.png", "validation_energy.png")


def run_validation(out_dir, config: ValidationConfig | None = None, *, workers: int | None = None,
                   scheduler: str | None = None, progress: bool | None = None,
                   log: Callable[[str], None] | None = None,
                   retry_failed: bool = False, sweeps_dir=None,
                   connect_timeout: float = 5.0) -> dict[str, Any]:
    """Run the validation suite into ``out_dir`` (sweeps under
    ``sweeps_dir``, default ``out_dir/sweeps``) and write ``validation_report.md``,
    ``validation_data.json`` and the two PNG plots; return the data.
    ``workers``, ``scheduler``, ``connect_timeout`` and ``progress`` go to
    :func:`flexfin.sweep.run_sweep`."""
    from flexfin.plots import plot_garrick_validation

    cfg = config or full_validation_config()
    out, runner = StudyRunner.open(out_dir, cfg, workers=workers, scheduler=scheduler,
                                   progress=progress, log=log, retry_failed=retry_failed,
                                   sweeps_dir=sweeps_dir, connect_timeout=connect_timeout)
    ex = examples_dir(cfg.examples)
    garrick = {kind: _garrick_study(kind, cfg, runner) for kind in ("heave", "pitch")}
    plot_garrick_validation({kind: g["plot"] for kind, g in garrick.items()},
                            out / "validation_garrick.png")
    base = str(ex / "one_hinge.toml")
    flex_sets = {**dict(cfg.flexible_resolution), "solver.coupling": cfg.coupling}
    rigid_limit = _rigid_limit(cfg, runner, base, flex_sets)
    energy = _energy_balance(cfg, runner, base, flex_sets, out / "validation_energy.png")
    data = {
        **provenance(cfg),
        "config": {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)
                   if f.name != "examples"},
        "garrick": {kind: g["rows"] for kind, g in garrick.items()},
        "rigid_limit": rigid_limit,
        "energy_balance": energy,
        "failed_cases": runner.failed,
        "coupling_fallbacks": runner.fallbacks,
    }
    data["checks"] = validation_checks(data, cfg)
    data["passed"] = all(c["verdict"] == "pass" for c in data["checks"])
    write_json(out / "validation_data.json", data)
    (out / "validation_report.md").write_text(_report(data, cfg), encoding="utf-8")
    runner.log(f"validation report written to {out / 'validation_report.md'}")
    return data


def _rel(bem, ref) -> float:
    bem, ref = float(bem), float(ref)
    if not (math.isfinite(bem) and math.isfinite(ref)) or ref == 0:
        return math.nan
    return (bem - ref) / abs(ref)


# --------------------------------------------------------------------------
# The studies
# --------------------------------------------------------------------------

def _garrick_study(kind: str, cfg: ValidationConfig, runner: StudyRunner) -> dict[str, Any]:
    """BEM against Garrick for the thin foil in pure ``kind`` (heave or
    pitch) at every k: the table's rows and the plot's lines."""
    from flexfin.case import case_from_dict

    base = {"foil": {"thickness": cfg.thickness}}
    ref = case_from_dict(base)
    chord, speed = ref.foil.chord, ref.fluid.speed
    ks = np.asarray(cfg.garrick_k, dtype=float)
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
    freqs = ks * speed / chord
    ds, _ = runner.run(f"garrick_{kind}", base, sets,
                       [{"name": "k", "zip": [{"name": "frequency", "key": "motion.frequency",
                                               "values": [float(f) for f in freqs]}, member]}],
                       f"rigid thin foil in pure {kind} against Garrick")
    th = _garrick(kind, ref, ks, ratio)
    k_fine = np.linspace(ks.min() * 0.8, ks.max() * 1.1, 200)
    line = _garrick(kind, ref, k_fine, 0.5 * cfg.strouhal / k_fine)
    rows = []
    for i, k in enumerate(ks):
        row = {"k": float(k), "amplitude": float(member["values"][i]),
               "status": str(ds["status"].values[i])}
        for key in ("Ct", "Cp", "eta"):
            bem = float(ds[key].values[i])
            ref_value = float(np.asarray(getattr(th, key))[i])
            row.update({f"{key}_bem": bem, f"{key}_theory": ref_value,
                        f"{key}_rel_error": _rel(bem, ref_value)})
        row["St"] = float(ds["St"].values[i])
        row["cycles"] = float(ds["cycles"].values[i])
        rows.append(row)
    return {"rows": rows, "plot": {"k": ks, "Ct": ds["Ct"].values, "Cp": ds["Cp"].values,
                                   "k_theory": k_fine, "Ct_theory": np.asarray(line.Ct),
                                   "Cp_theory": np.asarray(line.Cp)}}


def _garrick(kind: str, ref, k, ratio):
    """Garrick's coefficients of the case ``ref`` at reduced frequencies
    ``k`` in pure heave (h0/c = ``ratio``) or pitch about the LE
    (sin theta0 = ``ratio``)."""
    from flexfin import theory

    chord, speed, rho = ref.foil.chord, ref.fluid.speed, ref.fluid.density
    f = np.asarray(k) * speed / chord
    if kind == "heave":
        return theory.garrick(chord=chord, speed=speed, frequency=f, pitch_amplitude=0.0,
                              heave_amplitude=np.asarray(ratio) * chord, density=rho)
    return theory.garrick(chord=chord, speed=speed, frequency=f,
                          pitch_amplitude=np.arcsin(ratio), pivot=0.0, density=rho)


def _rigid_limit(cfg: ValidationConfig, runner: StudyRunner, base: str,
                 flex_sets: dict[str, Any]) -> list[dict[str, Any]]:
    """A very stiff hinge against the rigid foil: one row per metric."""
    stiff_hinge = {"position": cfg.rigid_limit_lambda, "pi_k": cfg.rigid_limit_pi_k}
    ds, _ = runner.run("rigid_limit", base, flex_sets,
                       [{"name": "foil_kind", "key": "hinge",
                         "values": [[], [stiff_hinge]], "labels": ["rigid", "stiff_hinge"]}],
                       "a very stiff hinge against the rigid foil")
    rows = []
    for key in ("Ct", "Cp", "eta", "A_star"):
        r, s = (float(v) for v in ds[key].values)
        rows.append({"metric": key, "rigid": r, "stiff_hinge": s, "rel_diff": _rel(s, r)})
    return rows


def _energy_balance(cfg: ValidationConfig, runner: StudyRunner, base: str,
                    flex_sets: dict[str, Any], plot_path: Path) -> dict[str, Any]:
    """Actuator power against fluid power plus the damper's loss, for a
    damped hinge; draws the powers over the last cycle to ``plot_path``."""
    from flexfin.plots import plot_energy_balance
    from flexfin.results.result import open_result

    ds, folder = runner.run("energy_balance", base, {**flex_sets, **dict(cfg.energy_resolution)},
                            [{"name": "foil_kind", "key": "hinge",
                              "values": [[dict(cfg.energy_hinge)]], "labels": ["damped"]}],
                            "actuator power = fluid power + damper loss")
    energy: dict[str, Any] = {"hinge": dict(cfg.energy_hinge), "status": str(ds["status"].values[0])}
    for key in ("Cp_actuator", "Cp_fluid", "Cp_damping", "Cp"):
        energy[key] = float(ds[key].values[0]) if key in ds else math.nan
    energy["Cp_fluid_plus_damping"] = energy["Cp_fluid"] + energy["Cp_damping"]
    energy["rel_error"] = _rel(energy["Cp_actuator"], energy["Cp_fluid_plus_damping"])
    energy["damping_share"] = (energy["Cp_damping"] / energy["Cp_actuator"]
                               if energy["Cp_actuator"] else math.nan)
    powers = ("power_actuator", "power_fluid", "power_damping")
    plot: dict[str, Any] = {"t": [], **{k: [] for k in powers}}
    if energy["status"] == "done":
        run = open_result(folder / str(ds["file"].values[0])).dataset
        window = last_cycles(run)
        plot = {"t": cycle_phase(run, window), **{k: run[k].values[window] for k in powers}}
    hinge = cfg.energy_hinge
    plot["title"] = (f"Energy balance: hinge at x/c = {hinge['position']:g}, "
                     f"$\\Pi_k$ = {hinge['pi_k']:g}, damping {hinge.get('damping', 0):g} N m s/rad")
    plot_energy_balance(plot, plot_path)
    return energy


# --------------------------------------------------------------------------
# The verdicts
# --------------------------------------------------------------------------

def _check(name: str, error, tolerance: float, done: bool = True) -> dict[str, Any]:
    """One check: pass when |error| <= tolerance; "not done" for a case that
    did not finish or an error that is not a number."""
    ok = done and error is not None and math.isfinite(float(error))
    verdict = ("pass" if abs(float(error)) <= tolerance else "outside tolerance") if ok \
        else "not done"
    return {"check": name, "error": float(error) if ok else None, "tolerance": tolerance,
            "verdict": verdict}


def validation_checks(data: dict[str, Any], cfg: ValidationConfig) -> list[dict[str, Any]]:
    """Every check of the suite with its relative error, its tolerance
    (``cfg.tolerances``; :data:`flexfin.studies.runner.FULL_TOLERANCES`
    says where they come from) and its verdict."""
    tol = cfg.tolerances
    eta_garrick = 1 - (1 - tol["garrick_Ct"]) / (1 + tol["garrick_Cp"])
    eta_rigid = (1 + tol["rigid_limit"]) / (1 - tol["rigid_limit"]) - 1
    checks = []
    for kind in ("heave", "pitch"):
        for row in data["garrick"][kind]:
            for key, t in (("Ct", tol["garrick_Ct"]), ("Cp", tol["garrick_Cp"]),
                           ("eta", eta_garrick)):
                checks.append(_check(f"Garrick {kind} k = {row['k']:g}: {key}",
                                     row.get(f"{key}_rel_error"), t, row["status"] == "done"))
    for row in data["rigid_limit"]:
        t = eta_rigid if row["metric"] == "eta" else tol["rigid_limit"]
        checks.append(_check(f"rigid limit: {row['metric']}", row["rel_diff"], t))
    energy = data["energy_balance"]
    checks.append(_check("energy balance: Cp_actuator against Cp_fluid + Cp_damping",
                         energy["rel_error"], tol["energy_balance"],
                         energy["status"] == "done"))
    return checks


# --------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------

_RESOLUTION_WORDS = {"foil.panels": "{} panels", "solver.steps_per_cycle": "{} steps per cycle",
                     "solver.max_cycles": "at most {} cycles",
                     "solver.min_cycles": "at least {} cycles"}


def _resolution_text(settings) -> str:
    """A resolution's case keys in words: "200 panels, 80 steps per cycle, 3 cycles"."""
    settings = dict(settings)
    if settings.get("solver.max_cycles") is not None and \
            settings.get("solver.max_cycles") == settings.get("solver.min_cycles"):
        cycles = settings.pop("solver.max_cycles")
        settings.pop("solver.min_cycles")
        settings["cycles"] = cycles
    parts = []
    for key, value in settings.items():
        if key == "cycles":
            parts.append(f"{value} cycles")
        else:
            parts.append(_RESOLUTION_WORDS.get(key, f"{key} = {{}}").format(value))
    return ", ".join(parts)


def _values_text(values) -> str:
    """A case's sweep values as "name = value, ..."."""
    values = json_ready(values)
    if isinstance(values, dict):
        return ", ".join(f"{k} = {v}" for k, v in values.items())
    return str(values)


def _verdict_section(data: dict[str, Any], cfg: ValidationConfig) -> list[str]:
    """The checks' table: error, tolerance, verdict; and where the tolerances come from."""
    failed = [c for c in data["checks"] if c["verdict"] != "pass"]
    mode = data["mode"]
    source = ("the documented validation (docs/validation.md: Garrick Sec. 2, the rigid "
              "limit and the energy balance Sec. 6)" if mode == "full" else
              "looser ones for the coarse quick resolution (a smoke check; the full mode "
              "holds docs/validation.md's 5 %, 0.5 % and 1 %)")
    total = len(data["checks"])
    headline = "All checks pass" if not failed else f"{len(failed)} of {total} checks not passed"
    lines = ["## Verdict", "",
             f"**{headline}** "
             f"({mode} mode). Tolerances on |relative error|, from {source}; eta's follows "
             "from those of Ct and Cp (eta = Ct / Cp).", "",
             "| check | error | tolerance | verdict |", "|---|---|---|---|"]
    for c in data["checks"]:
        lines.append(f"| {c['check']} | {_pct(c['error'])} | {100 * c['tolerance']:.2g}% | "
                     f"{c['verdict']} |")
    return lines + [""]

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


def _report(data: dict[str, Any], cfg: ValidationConfig) -> str:
    lines = [
        "# flexfin validation report",
        "",
        f"Written by `flexfin validate` ({data['mode']} mode), flexfin {data['flexfin_version']}, "
        f"{data['created']}. Numbers: `validation_data.json`; the cases: `sweeps/`.",
        "",
        "Relative error = (BEM - reference) / |reference|. Reduced frequency k = f c / U "
        "(Theodorsen's k_T = pi k).",
        "",
    ]
    lines += _verdict_section(data, cfg)
    lines += _garrick_section(data, cfg)
    lines += _rigid_limit_section(data, cfg)
    lines += _energy_section(data)
    lines += _exceptions_section(data, cfg)
    return "\n".join(lines)


def _garrick_section(data: dict[str, Any], cfg: ValidationConfig) -> list[str]:
    lines = [
        "## 1. Garrick (1936): rigid thin foil at small amplitude",
        "",
        f"Teardrop t/c = {cfg.thickness:g}; output Strouhal number St = f A / U = "
        f"{cfg.strouhal:g} at every k (heave h0/c = St / (2k); pitch about the LE, "
        f"sin theta0 = St / (2k)); resolution: {_resolution_text(cfg.garrick_resolution)}. Garrick's "
        "theory is linear thin-plate theory (zero thickness, flat wake): thickness, finite "
        "amplitude and wake roll-up account for part of any difference.",
        "",
    ]
    for kind, title in (("heave", "### 1a. Pure heave"),
                        ("pitch", "### 1b. Pure pitch about the leading edge")):
        amp = "h0 (m)" if kind == "heave" else "theta0 (deg)"
        lines += [title, "",
                  f"| k | {amp} | Ct BEM | Ct Garrick | err | Cp BEM | Cp Garrick | err | "
                  "eta BEM | eta Garrick | err |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in data["garrick"][kind]:
            if r["status"] != "done":
                lines.append(f"| {r['k']:g} | {_fmt(r['amplitude'])} | {r['status']} | | | | | | | | |")
                continue
            cells = [f"{r['k']:g}", _fmt(r["amplitude"])]
            for key in ("Ct", "Cp", "eta"):
                cells += [_fmt(r[f"{key}_bem"]), _fmt(r[f"{key}_theory"]),
                          _pct(r[f"{key}_rel_error"])]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["![BEM against Garrick](validation_garrick.png)", ""]
    return lines


def _rigid_limit_section(data: dict[str, Any], cfg: ValidationConfig) -> list[str]:
    f_res = (_resolution_text(cfg.flexible_resolution)
             or "the examples' default (examples/one_hinge.toml)")
    lines = ["## 2. Rigid limit", "",
             f"A hinge at x/c = {cfg.rigid_limit_lambda:g} with Pi_k = {cfg.rigid_limit_pi_k:g} "
             f"(a spring ~1/Pi_k^2 times stiffer than the fluid's added-mass moment) against the "
             f"rigid foil; resolution: {f_res}.", "",
             "| metric | rigid | stiff hinge | rel. difference |", "|---|---|---|---|"]
    for r in data["rigid_limit"]:
        lines.append(f"| {r['metric']} | {_fmt(r['rigid'], '.6g')} | {_fmt(r['stiff_hinge'], '.6g')} "
                     f"| {_pct(r['rel_diff'])} |")
    return lines


def _energy_section(data: dict[str, Any]) -> list[str]:
    e = data["energy_balance"]
    h = e["hinge"]
    return ["", "## 3. Energy balance", "",
            f"A damped hinge (x/c = {h['position']:g}, Pi_k = {h['pi_k']:g}, damping "
            f"{h.get('damping', 0):g} N m s/rad per unit span); in a periodic state the "
            "actuator's mean power equals the power into the fluid plus the damper's loss.", "",
            "| Cp_actuator | Cp_fluid | Cp_damping | Cp_fluid + Cp_damping | rel. error | damper share |",
            "|---|---|---|---|---|---|",
            f"| {_fmt(e['Cp_actuator'], '.6g')} | {_fmt(e['Cp_fluid'], '.6g')} | "
            f"{_fmt(e['Cp_damping'], '.6g')} | {_fmt(e['Cp_fluid_plus_damping'], '.6g')} | "
            f"{_pct(e['rel_error'])} | {_pct(e['damping_share'])} |",
            "", "![Energy balance over the last cycle](validation_energy.png)", ""]


def _exceptions_section(data: dict[str, Any], cfg: ValidationConfig) -> list[str]:
    """The cases that needed the coupling fallback, and those not done."""
    lines: list[str] = []
    if data["coupling_fallbacks"]:
        lines += ["## Coupling fallbacks", "",
                  f"These cases failed with coupling = \"{cfg.coupling}\" (no convergence, or a "
                  "diverging run) and were "
                  "run again with \"aitken\" (the same coupled solution):", ""]
        lines += [f"- {f['study']}: {_values_text(f['values'])}"
                  for f in data["coupling_fallbacks"]]
        lines.append("")
    if data["failed_cases"]:
        lines += ["## Cases not done", "", "| study | values | status | error |", "|---|---|---|---|"]
        for f in data["failed_cases"]:
            lines.append(f"| {f['study']} | {_values_text(f['values'])} | {f['status']} "
                         f"| {f['error'][:200]} |")
        lines.append("")
    return lines
