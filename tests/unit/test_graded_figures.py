"""The graded-flexibility figure's bookkeeping (graded_figures.py, issue
#11): the resonance in log S, Pi_eff = sqrt(S* / S) and the collapse's
spreads, on made-up sweeps whose answer is known; the runner is a fake."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

from flexfin.studies import graded as graded_figures
from flexfin.studies.graded import collapse, graded_data, graded_study, resonance_s

PROFILES = ["uniform", "linear_0.25", "power_1", "power_2", "power_3"]
S = np.geomspace(20.0, 400.0, 12)  # the sweep's grid
S_STAR = {"uniform": 42.6, "linear_0.25": 50.1, "power_1": 54.2, "power_2": 74.8,
          "power_3": 121.0}


def peaked(s, s_peak, height=2.5):
    """A* as a parabola in log S with its vertex at (s_peak, height)."""
    return height - 0.8 * (np.log(s) - math.log(s_peak)) ** 2


def curves(pi_peak: dict[str, float]):
    """Profile -> curves whose A* peaks at Pi_eff = pi_peak[profile], i.e.
    at S = S* / pi_peak^2; Ct = 10 A*, eta_actuator = 0.05 A*."""
    out = {}
    for name, pi in pi_peak.items():
        a = peaked(S, S_STAR[name] / pi ** 2)
        out[name] = {"S": S.tolist(), "A_star": a.tolist(), "Ct": (10 * a).tolist(),
                     "eta_actuator": (0.05 * a).tolist()}
    return out


def test_resonance_is_the_vertex_in_log_s_of_the_first_mode():
    s_peak, a_peak = resonance_s(S, peaked(S, 77.0))
    assert s_peak == pytest.approx(77.0, rel=1e-10) and a_peak == pytest.approx(2.5, rel=1e-10)
    # A higher mode at a smaller S (a taller peak) is not the first resonance.
    narrow = 4.0 - 20.0 * (np.log(S) - math.log(24.0)) ** 2
    two = np.maximum(peaked(S, 77.0), narrow)
    assert two[1] == narrow[1] and two[6] == peaked(S, 77.0)[6]  # both peaks there
    assert resonance_s(S, two)[0] == pytest.approx(77.0, rel=1e-10)
    # Not bracketed: rising to the grid's end, or a failed neighbour.
    assert resonance_s(S, np.log(S)) == (None, None)
    gap = peaked(S, 77.0)
    gap[int(np.argmax(gap)) + 1] = np.nan
    assert resonance_s(S, gap) == (None, None)


def test_pi_eff_collapses_profiles_that_resonate_at_one_pi_eff_and_not_others():
    same = collapse(curves({p: 0.85 for p in PROFILES}), S_STAR)
    for name, row in same["profiles"].items():
        assert row["S_peak"] == pytest.approx(S_STAR[name] / 0.85 ** 2, rel=1e-9)
        assert row["pi_eff_peak"] == pytest.approx(0.85, rel=1e-9)
        # Ct at the grid point nearest the peak, from the data.
        i = int(np.argmin(np.abs(np.log(S / row["S_peak"]))))
        assert row["Ct_near_peak"] == pytest.approx(10 * peaked(S, row["S_peak"])[i])
    assert same["pi_eff_peak_spread"] == pytest.approx(1.0, abs=1e-9)
    assert same["S_peak_spread"] == pytest.approx(121.0 / 42.6, rel=1e-9)
    # One profile resonating at Pi_eff 1.1 breaks the collapse by 1.1 / 0.85.
    off = collapse(curves({**{p: 0.85 for p in PROFILES}, "power_3": 1.1}), S_STAR)
    assert off["pi_eff_peak_spread"] == pytest.approx(1.1 / 0.85, rel=1e-9)
    # A profile whose peak is not bracketed is left out of the spreads.
    flat = curves({**{p: 0.85 for p in PROFILES}, "linear_0.25": 1.1})
    flat["power_3"]["A_star"] = np.log(S).tolist()
    rest = collapse(flat, S_STAR)
    assert rest["profiles"]["power_3"]["S_peak"] is None and rest["profiles_peaked"] == 4
    assert rest["pi_eff_peak_spread"] == pytest.approx(1.1 / 0.85, rel=1e-9)
    assert rest["S_peak_spread"] == pytest.approx(
        (74.8 / 0.85 ** 2) / (50.1 / 1.1 ** 2), rel=1e-9)  # power_2 over linear_0.25


def test_the_data_add_pi_eff_per_case_and_pick_the_headline_source():
    data = graded_data(curves({p: 0.9 for p in PROFILES}), S_STAR,
                       linear=curves({p: 1.0 for p in PROFILES}), source="linear")
    assert data["time_domain"]["power_2"]["pi_eff"] == pytest.approx(
        np.sqrt(S_STAR["power_2"] / S).tolist())
    assert data["collapse"] is data["linear_collapse"]
    assert data["collapse"]["profiles"]["uniform"]["pi_eff_peak"] == pytest.approx(1.0)
    assert data["time_domain_collapse"]["profiles"]["uniform"]["pi_eff_peak"] == \
        pytest.approx(0.9)


def sweep_dataset(s_values, pi_peak=0.85) -> xr.Dataset:
    """A profile x S sweep Dataset whose A* peaks at Pi_eff = pi_peak; one
    failed case (power_1 at the smallest S)."""
    s = np.asarray(s_values, dtype=float)
    a = np.array([peaked(s, S_STAR[p] / pi_peak ** 2) for p in PROFILES])
    status = np.full(a.shape, "done", dtype=object)
    status[2, 0] = "failed"
    dims = ("profile", "S")
    return xr.Dataset({"A_star": (dims, a), "Ct": (dims, 10 * a),
                       "eta_actuator": (dims, 0.05 * a), "status": (dims, status)},
                      coords={"profile": PROFILES, "S": s})


class FakeRunner:
    def __init__(self):
        self.calls = {}

    def run(self, study, base, sets, axes, description=""):
        self.calls[study] = (base, sets, axes)
        s_axis = next(a for a in axes if a["name"] == "S")
        values = s_axis.get("values") or np.geomspace(
            s_axis["range"]["start"], s_axis["range"]["stop"], s_axis["range"]["num"])
        return sweep_dataset(values), None


def paper(tmp_path, resolution, tag=""):
    common = {**resolution, "solver.coupling": "iqn"}
    return SimpleNamespace(cfg=SimpleNamespace(resolution=resolution, tag=tag, examples=None),
                           runner=FakeRunner(), out=tmp_path, common=common)


def fake_linear(case, s_values):
    """The linear curves of a profile, peaking at Pi_eff 1.0."""
    name = _name(case)
    return curves({name: 1.0})[name]


def test_full_mode_runs_the_sweep_file_and_draws_the_collapse(tmp_path, monkeypatch):
    monkeypatch.setattr(graded_figures, "linear_curves", fake_linear)
    cases = []
    p = paper(tmp_path, {})
    data = graded_study(p, s_star_of=lambda case: cases.append(case) or S_STAR[_name(case)])
    base, sets, axes = p.runner.calls["graded_profiles"]
    assert base.endswith("graded_plate.toml") and sets["solver.coupling"] == "iqn"
    assert [a["name"] for a in axes] == ["profile", "S"]
    assert axes[1]["range"]["num"] == 12  # the file's own grid
    assert len(cases) == 5 and all(c.beam.S == 150.0 for c in cases)
    assert data["source"] == "time_domain"
    # The failed case is a gap, not a number.
    assert data["time_domain"]["power_1"]["A_star"][0] is None
    assert data["collapse"]["pi_eff_peak_spread"] == pytest.approx(1.0, abs=1e-9)
    assert data["collapse"]["profiles"]["power_3"]["pi_eff_peak"] == pytest.approx(0.85)
    assert data["linear_collapse"]["profiles"]["uniform"]["pi_eff_peak"] == pytest.approx(1.0)
    assert "teardrop" in data["case"]
    png = tmp_path / "graded_profiles.png"
    assert png.is_file() and png.stat().st_size > 5000


def test_quick_mode_cuts_the_sweep_to_three_s_and_draws_the_linear_model(tmp_path,
                                                                          monkeypatch):
    monkeypatch.setattr(graded_figures, "linear_curves", fake_linear)
    p = paper(tmp_path, {"foil.panels": 60}, tag="quick")
    data = graded_study(p, s_star_of=lambda case: S_STAR[_name(case)])
    _, sets, axes = p.runner.calls["graded_profiles"]
    assert sets["foil.panels"] == 60
    assert axes[1] == {"name": "S", "key": "beam.S", "values": [30.0, 60.0, 120.0]}
    assert data["source"] == "linear"
    assert data["collapse"]["profiles"]["power_2"]["pi_eff_peak"] == pytest.approx(1.0)
    assert (tmp_path / "graded_profiles.png").stat().st_size > 5000


def _name(case) -> str:
    beam = case.beam
    return {"uniform": "uniform", "linear": "linear_0.25"}.get(
        beam.profile, f"power_{int(beam.exponent)}")
