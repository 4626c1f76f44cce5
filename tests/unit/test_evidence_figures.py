"""The wake-model evidence's bookkeeping (flexfin.studies.evidence):
the resonance from the lambda = 0 scan and the plain answer, on made-up
sweeps whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from flexfin.studies.evidence import evidence_data, parabola_peak, plot_wake_evidence

SCAN = [0.14, 0.18, 0.22, 0.26, 0.30, 0.34]
FOILS = ["rigid", "fig2_l0.8_pk0.3"] + [f"l0_pk{p:.2f}" for p in SCAN]


def sweep(models: dict[str, tuple[float, float]]) -> xr.Dataset:
    """model -> (rigid eta, resonant Pi_k); A* a parabola peaking there."""
    shape = (len(models), len(FOILS))
    eta = np.full(shape, 0.3)
    a_star = np.ones(shape)
    for i, (rigid_eta, peak) in enumerate(models.values()):
        eta[i, 0] = rigid_eta
        a_star[i, 2:] = 1.7 - 5.0 * (np.array(SCAN) - peak) ** 2
    dims = ("model", "foil")
    return xr.Dataset({k: (dims, v) for k, v in {
        "Ct": np.ones(shape), "Cp": np.ones(shape) / eta, "eta": eta, "eta_actuator": eta,
        "A_star": a_star, "status": np.full(shape, "done")}.items()},
        coords={"model": list(models), "foil": FOILS})


def test_parabola_peak_is_exact_for_a_parabola_and_refuses_an_unbracketed_one():
    x = np.array(SCAN)
    assert parabola_peak(x, 2.0 - (x - 0.27) ** 2) == pytest.approx((0.27, 2.0), abs=1e-12)
    assert parabola_peak(x, -x) == (None, None)  # largest at the grid's end
    gap = 2.0 - (x - 0.27) ** 2
    gap[3] = np.nan  # 0.26 failed: the peak at 0.30 is not bracketed
    assert parabola_peak(x, gap) == (None, None)


def test_the_answer_lists_only_the_models_that_meet_the_paper(tmp_path):
    data = evidence_data([sweep({"default": (0.186, 0.245), "paper_like": (0.08, 0.29),
                                 "resonant_only": (0.19, 0.31)})])
    assert data["models"]["default"]["resonant_pi_k"] == pytest.approx(0.245, abs=1e-9)
    assert data["reproduce_resonance"] == ["paper_like", "resonant_only"]
    assert data["reproduce_rigid_eta"] == ["paper_like"]
    plot_wake_evidence(data, tmp_path / "w.png", mark="tiny (coarse)")
    assert (tmp_path / "w.png").stat().st_size > 5000


def test_full_mode_runs_every_evidence_sweep_with_the_files_own_resolution(tmp_path):
    """Full mode (a config without a resolution) runs the four sweeps of
    examples/; the convergence sweep's panels and steps are its own axes,
    never overridden by the common keys."""
    from types import SimpleNamespace

    from flexfin.studies.evidence import wake_evidence

    calls = {}
    res = ["p150_s150", "p226_s150", "p300_s150", "p150_s225", "p150_s300"]

    class FakeRunner:
        def run(self, study, base, sets, axes, description=""):
            calls[study] = (sets, axes)
            if study == "wake_sensitivity_convergence":
                base_ds = sweep({"default": (0.186, 0.245)}).isel(foil=[0, 1])
                ds = xr.concat([base_ds] * len(res), dim="resolution")
                return ds.assign_coords(resolution=res).transpose("model", "foil", "resolution"), None
            if study == "wake_sensitivity_lambda":
                a = np.array([[1.7 - 5 * (p - c) ** 2 for p in SCAN] for c in (0.26, 0.23)])
                # As open_sweep names it: the axis "lambda" is the dimension lambda_.
                return xr.Dataset({"A_star": (("lambda_", "pi_k"), a),
                                   "status": (("lambda_", "pi_k"), np.full(a.shape, "done"))},
                                  coords={"lambda_": [0.4, 0.8], "pi_k": SCAN}), None
            return sweep({"default": (0.186, 0.245)}), None

    paper = SimpleNamespace(cfg=SimpleNamespace(resolution={}, tag="", examples=None),
                            runner=FakeRunner(), out=tmp_path,
                            common={"solver.coupling": "iqn", "foil.panels": 60})
    data = wake_evidence(paper)
    assert set(calls) == {"wake_sensitivity", "wake_sensitivity_kutta",
                          "wake_sensitivity_convergence", "wake_sensitivity_lambda"}
    assert "foil.panels" not in calls["wake_sensitivity_convergence"][0]
    assert calls["wake_sensitivity_convergence"][0]["solver.coupling"] == "iqn"
    assert data["most_linear_by_lambda"]["0.8"]["resonant_pi_k"] == pytest.approx(0.23, abs=1e-9)
    assert data["convergence"]["default/rigid"]["change"]["panels"]["Cp"] == pytest.approx(0.0)
    assert (tmp_path / "wake_sensitivity.png").is_file()
