"""The validation suite: :func:`run_validation` (``flexfin validate``).

Garrick pure heave and pure pitch at small amplitude, the rigid limit of a
very stiff hinge and the energy balance of a damped hinge (what runs: a
:class:`flexfin.studies.runner.ValidationConfig`); writes ``validation_report.md``,
``validation_data.json``, ``validation_garrick.png`` and
``validation_energy.png``. docs/validation.md discusses the results.
"""

from __future__ import annotations

import dataclasses
import json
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

__all__ = ["run_validation", "VALIDATION_FILES"]

VALIDATION_FILES = ("validation_report.md", "validation_data.json",
                    "validation_garrick.png", "validation_energy.png")


def run_validation(out_dir, config: ValidationConfig | None = None, *, workers: int | None = None,
                   scheduler: str | None = None, progress: bool | None = None,
                   log: Callable[[str], None] | None = None,
                   retry_failed: bool = False, sweeps_dir=None) -> dict[str, Any]:
    """Run the validation suite into ``out_dir`` (sweeps under
    ``sweeps_dir``, default ``out_dir/sweeps``) and write ``validation_report.md``,
    ``validation_data.json`` and the two PNG plots; return the data."""
    from flexfin.plots import plot_garrick_validation

    cfg = config or full_validation_config()
    out, runner = StudyRunner.open(out_dir, cfg, workers=workers, scheduler=scheduler,
                                   progress=progress, log=log, retry_failed=retry_failed,
                                   sweeps_dir=sweeps_dir)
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
# The report
# --------------------------------------------------------------------------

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
        f"sin theta0 = St / (2k)); resolution {dict(cfg.garrick_resolution)}. Garrick's "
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
    f_res = dict(cfg.flexible_resolution) or "the examples' default (examples/one_hinge.toml)"
    lines = ["## 2. Rigid limit", "",
             f"A hinge at x/c = {cfg.rigid_limit_lambda:g} with Pi_k = {cfg.rigid_limit_pi_k:g} "
             f"(a spring ~1/Pi_k^2 times stiffer than the fluid's added-mass moment) against the "
             f"rigid foil; resolution {f_res}.", "",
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
        lines += [f"- {f['study']}: {json.dumps(json_ready(f['values']))}"
                  for f in data["coupling_fallbacks"]]
        lines.append("")
    if data["failed_cases"]:
        lines += ["## Cases not done", "", "| study | values | status | error |", "|---|---|---|---|"]
        for f in data["failed_cases"]:
            lines.append(f"| {f['study']} | {json.dumps(json_ready(f['values']))} | {f['status']} "
                         f"| {f['error'][:200]} |")
        lines.append("")
    return lines
