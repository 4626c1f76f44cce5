"""The paper's figures (Figs. 2-7): :func:`make_figures` (``flexfin figures``).

Each figure has one function that runs its studies (:class:`flexfin.studies.runner.StudyRunner`,
what is missing only) and draws it with :mod:`flexfin.plots`:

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
    ``wake_sensitivity.png``  the wake-model evidence
                              (:mod:`flexfin.studies.evidence`);
    ``graded_profiles.png``   the EI(x) profiles against S and
                              Pi_eff (:mod:`flexfin.studies.graded`);
    ``plate_theory.png``      the [beam] plate against the flexible-plate
                              theory (:mod:`flexfin.studies.plate`);
    ``figures_data.json``     the plotted numbers, the resonance Pi_k
                              (argmax of A*) per curve, the paper's claims
                              evaluated on the grid (docs/studies/paper.md, "The
                              paper's claims"), failed cases.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexfin.results.result import last_cycles
from flexfin.studies.evidence import EVIDENCE_FILES, wake_evidence
from flexfin.studies.graded import GRADED_FILES, graded_study
from flexfin.studies.plate import PLATE_FILES, plate_study
from flexfin.studies.runner import (
    StudyConfig,
    StudyRunner,
    SweepGrid,
    base_case,
    cycle_phase,
    examples_dir,
    full_config,
    paper_sweep,
    provenance,
    study_label,
    write_json,
)

__all__ = ["make_figures", "FIGURE_FILES", "resonance_peak", "paper_claims"]

FIGURE_FILES = ("fig2_convergence.png", "fig3_moore.png", "fig4_one_hinge.png",
                "fig5_one_hinge_prime.png", "fig6_two_hinges.png", "fig7_deflections.png",
                "snapshot.png", *EVIDENCE_FILES, *GRADED_FILES, *PLATE_FILES)

_CURVE_KEYS = ("A_star", "Ct", "Cp", "eta", "Ct_prime", "Cp_prime", "Cp_actuator", "St",
               "fsi_iterations_mean")


@dataclass(frozen=True)
class _Paper:
    """What every figure's function shares: the config, the runner, the
    output folder and the [set] of the one-hinge study's cases."""

    cfg: StudyConfig
    runner: StudyRunner
    out: Path
    common: Mapping[str, Any]

    def write(self, fig, name: str) -> Path:
        """Save a figure as ``out/name``; a coarse mode's (``--quick``)
        carries a visible mark."""
        from flexfin.plots import write_study_figure

        mark = f"{self.cfg.tag} (coarse)" if self.cfg.tag else None
        return write_study_figure(fig, self.out / name, mark, dpi=150)


def make_figures(out_dir, config: StudyConfig | None = None, *, workers: int | None = None,
                 scheduler: str | None = None, progress: bool | None = None,
                 log: Callable[[str], None] | None = None,
                 retry_failed: bool = False, sweeps_dir=None,
                 connect_timeout: float = 5.0) -> dict[str, Any]:
    """Run what is missing and write the figures and ``figures_data.json``
    into ``out_dir``; return the data written to the JSON file.

    ``config``: default :func:`flexfin.studies.runner.full_config`. ``workers``,
    ``scheduler``, ``connect_timeout`` and ``progress`` go to
    :func:`flexfin.sweep.run_sweep`;
    ``retry_failed`` reruns cases that failed before (else they are kept as
    failed). The sweeps go into ``sweeps_dir`` (default ``out_dir/sweeps``).
    A failed case leaves a gap in its curve and is listed under
    ``failed_cases``.
    """
    cfg = config or full_config()
    out, runner = StudyRunner.open(out_dir, cfg, workers=workers, scheduler=scheduler,
                                   progress=progress, log=log, retry_failed=retry_failed,
                                   sweeps_dir=sweeps_dir, connect_timeout=connect_timeout)
    ex = examples_dir(cfg.examples)
    paper = _Paper(cfg, runner, out, {**dict(cfg.resolution), "solver.coupling": cfg.coupling})
    one_grid, one, one_sweeps = fig4_5_one_hinge(paper, ex / "paper_one_hinge.toml")
    two_grid, two, two_sweep = fig6_two_hinges(paper, ex / "paper_two_hinges.toml", one)
    deflections, snapshot_source, defl_sweep = fig7_deflections(paper, two_grid, two_sweep)
    snapshot_case = snapshot(paper, snapshot_source, [defl_sweep, two_sweep, *one_sweeps])
    conv = fig2_convergence(paper, one_grid)
    moore = fig3_moore(paper, one_grid.base)

    data = _figures_data(cfg, one, two, deflections, conv, moore, runner)
    data["snapshot_case"] = snapshot_case
    data["wake_evidence"] = wake_evidence(paper)  # studies/evidence.py
    data["graded"] = graded_study(paper)  # studies/graded.py
    data["plate_theory"] = plate_study(paper)  # studies/plate.py
    write_json(out / "figures_data.json", data)
    runner.log(f"figures written to {out} ({runner.cases_run} cases run, "
               f"{runner.cases_reused} reused, {len(runner.failed)} not done)")
    return data


# --------------------------------------------------------------------------
# The figures
# --------------------------------------------------------------------------

def fig4_5_one_hinge(paper: _Paper, sweep_file: Path):
    """Figs. 4-5: the one-hinge grid (lambda x Pi_k) of ``sweep_file``, or
    the config's, and the rigid foil at the same resolution. Returns the
    grid (its [set] with the config's), the plotted data and the two
    sweeps (Dataset, folder)."""
    from flexfin.plots import plot_one_hinge, plot_one_hinge_prime

    cfg = paper.cfg
    grid = paper_sweep(sweep_file)
    axes = grid.axes
    if cfg.lambdas is not None or cfg.pi_ks is not None:
        file_axes = {a.get("name"): a for a in axes}
        axes = [
            {"name": "lambda", "key": "hinge[0].position", "values": list(cfg.lambdas)}
            if cfg.lambdas is not None else file_axes["lambda"],
            {"name": "pi_k", "key": "hinge[0].pi_k", "values": list(cfg.pi_ks)}
            if cfg.pi_ks is not None else file_axes["pi_k"],
        ]
    grid = SweepGrid(grid.base, {**grid.sets, **paper.common}, axes)
    one_ds, one_folder = paper.runner.run("one_hinge", grid.base, grid.sets, grid.axes,
                                          "one hinge: lambda x Pi_k (Figs. 4-5)")
    rigid_ds, rigid_folder = paper.runner.run(
        "rigid", grid.base, grid.sets,
        [{"name": "foil_kind", "key": "hinge", "values": [[]], "labels": ["rigid"]}],
        "the rigid foil (Pi_k = 0)")
    rigid = {}
    if str(rigid_ds["status"].values.ravel()[0]) == "done":
        rigid = {k: float(rigid_ds[k].values.ravel()[0]) for k in _CURVE_KEYS if k in rigid_ds}
    one = {"lambda": np.asarray(one_ds["lambda_"].values, dtype=float),  # axis "lambda"
           "pi_k": np.asarray(one_ds["pi_k"].values, dtype=float), "rigid": rigid}
    for key in _CURVE_KEYS:
        one[key] = _grid(one_ds, key, ("lambda_", "pi_k"))
    one["case"] = study_label(grid.base, grid.sets)
    paper.write(plot_one_hinge(one), "fig4_one_hinge.png")
    paper.write(plot_one_hinge_prime(one), "fig5_one_hinge_prime.png")
    return grid, one, [(one_ds, one_folder), (rigid_ds, rigid_folder)]


def fig6_two_hinges(paper: _Paper, sweep_file: Path, one: dict[str, Any]):
    """Fig. 6: the two-hinge foil of ``sweep_file`` (equal Pi_k) beside the
    one-hinge curves. Returns the grid, the plotted data and the sweep."""
    from flexfin.plots import plot_two_hinges

    grid = paper_sweep(sweep_file)
    axes = grid.axes
    if paper.cfg.two_hinge_pi_ks is not None:
        axes = [{"name": "pi_k", "key": "hinge[*].pi_k",
                 "values": list(paper.cfg.two_hinge_pi_ks)}]
    grid = SweepGrid(grid.base, {**grid.sets, **paper.common}, axes)
    ds, folder = paper.runner.run("two_hinges", grid.base, grid.sets, grid.axes,
                                  "two hinges, equal Pi_k (Fig. 6)")
    two = {"pi_k": np.asarray(ds["pi_k"].values, dtype=float), "rigid": one["rigid"],
           "one_hinge": one}
    for key in _CURVE_KEYS:
        two[key] = np.asarray(ds[key].values, dtype=float)
    two["positions"] = [h.position for h in base_case(grid.base).hinges]
    two["case"] = study_label(grid.base, grid.sets)
    paper.write(plot_two_hinges(two), "fig6_two_hinges.png")
    return grid, two, (ds, folder)


def fig7_deflections(paper: _Paper, grid: SweepGrid, two_sweep):
    """Fig. 7: the angles over the last cycle of the two-hinge foil at the
    config's Pi_k; cases on the two-hinge grid are read from there, the
    others run apart. Returns the curves, the Result at the Pi_k nearest
    0.35 (None if it failed) and the sweep of the extra cases."""
    from flexfin.plots import plot_deflections
    from flexfin.results.result import open_result

    cfg = paper.cfg
    sources, defl_sweep = _deflection_sources(paper, grid, two_sweep)
    deflections = []
    snapshot_source = None
    target = min(cfg.deflection_pi_ks, key=lambda p: abs(p - 0.35))
    for pk in cfg.deflection_pi_ks:
        state, path = sources[float(pk)]
        if state != "done":
            continue
        result = open_result(path)
        ds = result.dataset
        window = last_cycles(ds)
        theta = np.column_stack([ds["theta"].values[window, 0]]
                                + [ds["hinge_deflection"].values[window, j]
                                   for j in range(ds.sizes.get("hinge", 0))])
        theta = np.degrees(theta)
        deflections.append({"pi_k": float(pk), "t": cycle_phase(ds, window), "theta": theta,
                            "amplitude_deg": [float(0.5 * np.ptp(theta[:, j]))
                                              for j in range(theta.shape[1])]})
        if pk == target:
            snapshot_source = result
    paper.write(plot_deflections({"cases": deflections,
                                  "case": study_label(grid.base, grid.sets)}),
                "fig7_deflections.png")
    return deflections, snapshot_source, defl_sweep


def _deflection_sources(paper: _Paper, grid: SweepGrid, two_sweep):
    """(status, result file) of each Pi_k of Fig. 7, and the sweep that
    holds the ones off the two-hinge grid (the two-hinge sweep if none)."""
    two_ds, two_folder = two_sweep
    two_pi_k = np.asarray(two_ds["pi_k"].values, dtype=float)
    sources: dict[float, tuple[str, Path]] = {}
    extra = []
    for pk in paper.cfg.deflection_pi_ks:
        match = np.nonzero(np.isclose(two_pi_k, pk, rtol=0, atol=1e-9))[0]
        if match.size:
            sources[float(pk)] = (str(two_ds["status"].values[match[0]]),
                                  two_folder / str(two_ds["file"].values[match[0]]))
        else:
            extra.append(float(pk))
    if not extra:
        return sources, two_sweep
    ds, folder = paper.runner.run(
        "two_hinges_deflections", grid.base, grid.sets,
        [{"name": "pi_k", "key": "hinge[*].pi_k", "values": extra}],
        "two hinges: deflection histories (Fig. 7)")
    for i, pk in enumerate(extra):
        sources[pk] = (str(ds["status"].values[i]), folder / str(ds["file"].values[i]))
    return sources, (ds, folder)


def snapshot(paper: _Paper, source, fallbacks: Sequence) -> dict[str, Any] | None:
    """``snapshot.png`` of ``source`` (a Result), or when that case failed
    of the first finished case of the ``fallbacks`` sweeps; returns the
    case's sweep values and sweep name (None when no case finished)."""
    from flexfin.plots import plot_result

    source = source if source is not None else _any_result(fallbacks)
    if source is None:
        return None
    paper.write(plot_result(source), "snapshot.png")
    case = json.loads(source.dataset.attrs.get("sweep_values_json", "{}"))
    case["sweep"] = source.dataset.attrs.get("sweep_name", "")
    return case


def fig2_convergence(paper: _Paper, one_grid: SweepGrid) -> dict[str, Any]:
    """Fig. 2: eta of the one-hinge foil at the config's convergence point
    against steps per cycle and against body panels."""
    from flexfin.plots import plot_convergence

    cfg = paper.cfg
    sets = {**one_grid.sets, "hinge[0].position": cfg.convergence_lambda,
            "hinge[0].pi_k": cfg.convergence_pi_k}
    steps = [int(v) for v in cfg.convergence_steps]
    panels = [int(v) for v in cfg.convergence_panels]
    steps_ds, _ = paper.runner.run(
        "convergence_steps", one_grid.base, sets,
        [{"name": "steps_per_cycle", "key": "solver.steps_per_cycle", "values": steps}],
        "eta against steps per cycle (Fig. 2a)")
    panels_ds, _ = paper.runner.run(
        "convergence_panels", one_grid.base, sets,
        [{"name": "panels", "key": "foil.panels", "values": panels}],
        "eta against body panels (Fig. 2b)")
    base = base_case(one_grid.base).with_updates(sets)
    conv = {"lambda": cfg.convergence_lambda, "pi_k": cfg.convergence_pi_k, "steps": steps,
            "eta_steps": np.asarray(steps_ds["eta"].values, dtype=float),
            "panels_at_steps": base.foil.panels, "panels": panels,
            "eta_panels": np.asarray(panels_ds["eta"].values, dtype=float),
            "steps_at_panels": base.solver.steps_per_cycle}
    conv["case"] = study_label(one_grid.base, sets)
    paper.write(plot_convergence(conv), "fig2_convergence.png")
    return conv


def fig3_moore(paper: _Paper, one_base) -> dict[str, Any]:
    """Fig. 3: BEM and Moore (2014) for the LE-spring plate at each S and k."""
    from flexfin import theory
    from flexfin.plots import plot_moore

    cfg = paper.cfg
    ref = base_case(one_base)
    chord, speed, rho = ref.foil.chord, ref.fluid.speed, ref.fluid.density
    h0 = cfg.moore_heave * chord
    sets = {**dict(cfg.moore_resolution), "solver.coupling": cfg.coupling,
            "foil.thickness": cfg.moore_thickness, "motion.pitch_amplitude_deg": 0.0,
            "motion.heave_amplitude": h0,
            "hinge": [{"position": 0.0, "stiffness": 1.0}]}
    stiff = [float(theory.moore_stiffness_to_dimensional(S, chord=chord, speed=speed,
                                                         density=rho)) for S in cfg.moore_S]
    freqs = [float(k) * speed / chord for k in cfg.moore_k]
    ds, _ = paper.runner.run(
        "moore", one_base, sets,
        [{"name": "stiffness", "key": "hinge[0].stiffness", "values": stiff},
         {"name": "frequency", "key": "motion.frequency", "values": freqs}],
        "LE spring plate in heave against Moore (2014) (Fig. 3)")
    case = ref.with_updates({**sets, "hinge[0].stiffness": stiff[0], "motion.frequency": freqs[0]})
    mass = _plate_mass(case)
    k_fine = np.linspace(min(cfg.moore_k) * 0.8, max(cfg.moore_k) * 1.05, 200)
    moore: dict[str, Any] = {"S": list(cfg.moore_S), "k": list(cfg.moore_k),
                             "heave": cfg.moore_heave, "k_theory": k_fine,
                             "plate_mass_ratio": mass["mass"] / (rho * chord**2)}
    for key in ("Ct", "Cp", "Cp_actuator", "A_star"):
        moore[key] = _grid(ds, key, ("stiffness", "frequency"))
    moore.update(_moore_theory(case, stiff, freqs, k_fine, h0, mass))
    moore["case"] = study_label(one_base, sets)
    paper.write(plot_moore(moore), "fig3_moore.png")
    return moore


def _plate_mass(case) -> dict[str, float]:
    """Mass, LE moment of inertia and static moment of the BEM foil (the
    theory is given the foil's own mass, rho_s = foil.density)."""
    from flexfin.fluid.discretization import panel_count
    from flexfin.foil.geometry import build_foil
    from flexfin.structure.chain import make_chain

    foil = case.foil
    geometry = build_foil(foil.chord, foil.section, foil.thickness, panel_count(case), (0.0,))
    chain = make_chain(case, geometry)
    return dict(mass=float(np.sum(chain.mass)), inertia_le=float(chain.inertia[-1]),
                static_moment=float(chain.static[-1]))


def _moore_theory(case, stiff, freqs, k_fine, h0, mass) -> dict[str, np.ndarray]:
    """Moore's Ct and Cp per stiffness: on ``k_fine`` and at the BEM's k."""
    from flexfin import theory

    chord, speed, rho = case.foil.chord, case.fluid.speed, case.fluid.density
    ct_th, cp_th, ct_pt, cp_pt = [], [], [], []
    for ks in stiff:
        line = theory.moore_spring(chord=chord, speed=speed, frequency=k_fine * speed / chord,
                                   heave_amplitude=h0, stiffness=ks, density=rho, **mass)
        pts = theory.moore_spring(chord=chord, speed=speed, frequency=np.asarray(freqs),
                                  heave_amplitude=h0, stiffness=ks, density=rho, **mass)
        ct_th.append(np.asarray(line.Ct)), cp_th.append(np.asarray(line.Cp))
        ct_pt.append(np.asarray(pts.Ct)), cp_pt.append(np.asarray(pts.Cp))
    return dict(Ct_theory=np.array(ct_th), Cp_theory=np.array(cp_th),
                Ct_theory_at_k=np.array(ct_pt), Cp_theory_at_k=np.array(cp_pt))


# --------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------

def _grid(ds, key: str, dims: Sequence[str]) -> np.ndarray:
    return np.asarray(ds[key].transpose(*dims).values, dtype=float)


def _any_result(sweeps):
    """The Result of the first finished case of the first sweep that has one."""
    from flexfin.results.result import open_result

    for ds, folder in sweeps:
        status = ds["status"].values.ravel()
        files = ds["file"].values.ravel()
        for state, name in zip(status, files):
            if state == "done":
                return open_result(Path(folder) / str(name))
    return None


def resonance_peak(pi_k: np.ndarray, a_star: np.ndarray) -> dict[str, float | None]:
    """argmax of A* on the grid, and the vertex of a parabola through it
    and its neighbours (when the maximum is interior): ``{"grid": Pi_k of
    the maximum, "parabolic": the vertex or None, "A_star_max": the
    maximum}``. Any curve on any grid will do (``benchmarks/study_report.py``
    takes Ct's peaks and a two-hinge curve's single peaks with it)."""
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


# --------------------------------------------------------------------------
# The numbers (figures_data.json)
# --------------------------------------------------------------------------

def _figures_data(cfg, one, two, deflections, conv, moore, runner) -> dict[str, Any]:
    lambdas, pi_k = one["lambda"], one["pi_k"]
    curves = {f"{lam:g}": {key: one[key][i] for key in _CURVE_KEYS}
              for i, lam in enumerate(lambdas)}
    resonance = {f"{lam:g}": resonance_peak(pi_k, one["A_star"][i]) for i, lam in enumerate(lambdas)}
    two_res = resonance_peak(two["pi_k"], two["A_star"])
    return {
        **provenance(cfg),
        "resolution": dict(cfg.resolution) or "examples' default",
        "coupling": cfg.coupling,
        "rigid": one["rigid"],
        "one_hinge": {"lambda": lambdas, "pi_k": pi_k, "curves": curves,
                      "resonance_pi_k": resonance},
        "two_hinges": {"positions": two["positions"], "pi_k": two["pi_k"],
                       "curve": {key: two[key] for key in _CURVE_KEYS},
                       "resonance_pi_k": two_res},
        "deflections": [{"pi_k": d["pi_k"], "amplitude_deg": dict(zip(
            [f"theta_{j}" for j in range(len(d["amplitude_deg"]))], d["amplitude_deg"]))}
            for d in deflections],
        "convergence": _convergence_data(conv),
        "moore": _moore_data(moore),
        "claims": paper_claims(one, two, resonance, two_res),
        "failed_cases": runner.failed,
        "coupling_fallbacks": runner.fallbacks,
        "cases_run": runner.cases_run,
        "cases_reused": runner.cases_reused,
        "files": [name for name in FIGURE_FILES],
    }


def paper_claims(one, two, resonance, two_res) -> dict[str, Any]:
    """The paper's claims (docs/studies/paper.md, "The paper's claims"), evaluated
    on this grid. ``one``: "lambda", "pi_k", "rigid" (a dict, may be empty)
    and (lambda x Pi_k) arrays "Ct", "eta"; ``two``: "pi_k" and "Ct";
    ``resonance`` / ``two_res``: :func:`resonance_peak` per lambda (keys
    ``f"{lambda:g}"``) and of the two-hinge curve."""
    lambdas, pi_k, rigid = one["lambda"], one["pi_k"], one["rigid"]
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
    claims["two_hinge_Ct_vs_best_one_hinge_pi_k_gt_0.3"] = _two_against_one(one, two)
    return claims


def _two_against_one(one, two) -> dict[str, Any]:
    """Two hinges against every one-hinge foil, Pi_k > 0.3, where the grids share Pi_k."""
    beats = {}
    for j, pk in enumerate(two["pi_k"]):
        if pk <= 0.3:
            continue
        match = np.nonzero(np.isclose(one["pi_k"], pk))[0]
        if match.size and np.isfinite(two["Ct"][j]):
            best = np.nanmax(one["Ct"][:, match[0]])
            beats[f"{pk:.4g}"] = {"Ct_two": two["Ct"][j], "Ct_best_one": best,
                                  "two_beats_all": bool(two["Ct"][j] > best)}
    return beats


def _convergence_data(conv) -> dict[str, Any]:
    steps_eta, panels_eta = np.asarray(conv["eta_steps"]), np.asarray(conv["eta_panels"])

    def last_change(values):
        v = values[np.isfinite(values)]
        return float(abs(v[-1] - v[-2]) / abs(v[-1])) if v.size >= 2 and v[-1] != 0 else None

    return {**{k: conv[k] for k in ("lambda", "pi_k", "steps", "panels",
                                    "panels_at_steps", "steps_at_panels")},
            "eta_steps": steps_eta, "eta_panels": panels_eta,
            "relative_change_last_steps": last_change(steps_eta),
            "relative_change_last_panels": last_change(panels_eta)}


def _moore_data(moore) -> dict[str, Any]:
    moore_err = {}
    for key in ("Ct", "Cp"):
        bem, th = np.asarray(moore[key]), np.asarray(moore[f"{key}_theory_at_k"])
        with np.errstate(divide="ignore", invalid="ignore"):
            moore_err[key] = (bem - th) / np.abs(th)
    return {"S": moore["S"], "k": moore["k"], "heave_over_chord": moore["heave"],
            "plate_mass_ratio_R": moore["plate_mass_ratio"],
            "bem": {k: moore[k] for k in ("Ct", "Cp", "Cp_actuator")},
            "theory": {"Ct": moore["Ct_theory_at_k"], "Cp": moore["Cp_theory_at_k"]},
            "relative_error": moore_err}
