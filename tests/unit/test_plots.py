"""The plotting API (flexfin.plots, exported from flexfin): helpers return a
Figure or Axes and write only when asked; what the figures show."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

import flexfin
from flexfin import plots
from flexfin.case import case_from_dict
from flexfin.plots import run as plot_run
from flexfin.plots import study as plot_study
from flexfin.simulation.loop import simulate
from flexfin.studies import animate

# The two runs (module-scoped fixtures) are made once: the module runs in one
# xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("plots-runs")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TINY = {"steps_per_cycle": 20, "max_cycles": 2, "min_cycles": 2}


@pytest.fixture(scope="module")
def bent():
    return simulate(case_from_dict({"foil": {"panels": 40}, "solver": TINY,
                                    "hinge": [{"position": 0.5, "pi_k": 0.3}]}), progress=False)


@pytest.fixture(scope="module")
def rigid():
    return simulate(case_from_dict({"foil": {"panels": 40}, "solver": TINY}), progress=False)


def test_the_helpers_are_public_and_write_nothing_unless_asked(bent, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("plot_result", "plot_wake", "plot_histories", "plot_bending", "plot_sweep",
                 "save_figure"):
        assert name in dir(flexfin) and getattr(flexfin, name) is getattr(plots, name)
    fig = flexfin.plot_result(bent)
    assert isinstance(fig, Figure) and list(tmp_path.iterdir()) == []
    # wake and its colour bar, histories and their twin axis, bending and its colour bar
    assert len(fig.axes) == 6
    assert any(ax.get_ylabel() == "deflection $w/c$" for ax in fig.axes)
    for helper in (flexfin.plot_wake, flexfin.plot_histories, flexfin.plot_bending):
        assert isinstance(helper(bent), Axes)
    assert list(tmp_path.iterdir()) == []
    path = flexfin.save_figure(fig, tmp_path / "sub" / "run.pdf")
    assert path.read_bytes()[:4] == b"%PDF"
    flexfin.plot_result(bent, tmp_path / "run.png")
    assert (tmp_path / "run.png").read_bytes()[:8] == PNG_MAGIC


def test_a_helper_draws_into_the_axes_it_is_given(bent):
    fig = Figure()
    ax = fig.subplots()
    assert flexfin.plot_bending(bent, ax) is ax
    # 8 phases of the last cycle and the w = 0 line; the envelope is a fill.
    assert len(ax.lines) == 8 + 1 + 1  # + the hinge's dotted line
    assert len(ax.collections) == 1


def test_the_bending_panel_draws_the_stored_deflection(bent):
    ax = flexfin.plot_bending(bent, shapes=4)
    ds = bent.dataset
    w = ds["deflection"].values / ds.attrs["chord"]
    window = flexfin.results.result.last_cycles(ds)
    first = ax.lines[0].get_ydata()
    np.testing.assert_allclose(first, w[window][0], rtol=0, atol=1e-15)
    assert np.max(np.abs(first)) > 0 or np.max(np.abs(ax.lines[1].get_ydata())) > 0


def test_a_rigid_foils_figure_has_no_bending_panel(rigid):
    fig = flexfin.plot_result(rigid)
    assert len(fig.axes) == 4  # wake and its colour bar, histories and their twin axis
    assert not any(ax.get_ylabel() == "deflection $w/c$" for ax in fig.axes)
    ax = flexfin.plot_bending(rigid)
    assert "rigid" in ax.texts[0].get_text()


def test_the_run_figure_plots_the_thrust_coefficient_and_names_the_case(bent):
    fig = flexfin.plot_result(bent)
    title = fig._suptitle.get_text()
    assert "teardrop t/c = 0.1" in title and "1 hinge at x/c = 0.5" in title
    assert "k = fc/U = 2.87" in title and "40 panels" in title
    ax = flexfin.plot_histories(bent)
    ds = bent.dataset
    ct = ds["thrust"].values / (0.5 * ds.attrs["density"] * ds.attrs["speed"] ** 2
                                * ds.attrs["chord"])
    np.testing.assert_allclose(ax.lines[0].get_ydata(), ct)
    # The cycle mean of the plotted curve is the metric Ct.
    window = flexfin.results.result.last_cycles(ds)
    assert np.mean(ct[window]) == pytest.approx(bent.metrics["Ct"], rel=1e-9)
    assert "C_t" in ax.get_ylabel()


def test_the_wake_line_breaks_where_nodes_are_far_apart():
    x = np.array([0.0, 0.1, 0.2, 2.0, 2.1, 2.2])
    y = np.zeros(6)
    gx, gy = plot_run._sheet_with_gaps(x, y)
    assert np.isnan(gx).sum() == 1 and np.isnan(gx[3])
    np.testing.assert_array_equal(gx[~np.isnan(gx)], x)
    # An evenly spaced sheet keeps its line.
    assert not np.isnan(plot_run._sheet_with_gaps(x[:3], y[:3])[0]).any()


def test_the_wake_draws_the_free_vortices_sized_by_strength(bent):
    ax = flexfin.plot_wake(bent)
    dots = ax.collections[-1]
    ds = bent.dataset
    gamma = plots.wake_node_strength(ds["wake_mu"].values)[:-1]
    assert len(dots.get_offsets()) == gamma.size  # the TE node is no free vortex
    sizes = dots.get_sizes()
    assert sizes[np.argmax(np.abs(gamma))] == pytest.approx(np.max(sizes))


def test_a_coarse_figure_carries_its_mark():
    fig = plots.plot_deflections({"cases": [
        {"pi_k": 0.2, "t": np.linspace(0, 1, 5), "theta": np.ones((5, 3))},
        {"pi_k": 0.5, "t": np.linspace(0, 1, 5), "theta": 10 * np.ones((5, 3))}]})
    plots.mark_figure(fig, "quick (coarse)")
    assert any(t.get_text() == "quick (coarse)" for t in fig.texts)
    # fig. 7: one angle scale for all panels, the legend outside them
    a, b = fig.axes[:2]
    assert a.get_ylim() == b.get_ylim()
    assert fig.legends and not a.get_legend()


def test_contour_labels_sit_inside_the_map():
    pi_k, lam = np.linspace(0.05, 1.0, 12), np.linspace(0.0, 0.8, 5)
    eta = np.add.outer(0.3 * lam, 0.5 * pi_k)
    fig = Figure()
    ax = fig.subplots()
    plot_study._contour_map(ax, fig, pi_k, lam, eta, eta, "eta")
    labels = [t for t in ax.texts if t.get_text()]
    assert labels
    for t in labels:
        x, y = t.get_position()
        assert 0.05 + 0.07 * 0.95 < x < 1.0 - 0.07 * 0.95 and 0.056 < y < 0.744, t.get_text()


def test_the_energy_balance_says_only_the_means_balance():
    t = np.linspace(0, 1, 11)
    fig = plots.plot_energy_balance({"t": t, "power_actuator": np.sin(t),
                                     "power_fluid": np.cos(t), "power_damping": 0 * t})
    assert "only the cycle means balance" in fig.axes[0].get_title()


def test_case_labels():
    assert plots.case_label({"foil": {"section": "naca", "thickness": 0.12, "chord": 0.1},
                             "motion": {"heave_amplitude": 0.01, "frequency": 1.0},
                             "fluid": {"speed": 0.1}}) == \
        "naca t/c = 0.12, heave h/c = 0.1, k = fc/U = 1, rigid"
    beam = {"beam": {"hinges": 16, "start": 0.2, "S": 0.5}}
    assert "beam of 16 hinges from x/c = 0.2 (uniform EI, S = 0.5)" in plots.case_label(beam)
    assert "hinge" not in plots.case_label(beam, flexible=False)


def test_plot_sweep_draws_one_line_per_value_and_refuses_a_wrong_axis():
    import xarray as xr

    ds = xr.Dataset({"Ct": (("lambda", "pi_k"), np.arange(6.0).reshape(2, 3),
                            {"units": "1"})},
                    coords={"lambda": [0.2, 0.8], "pi_k": [0.1, 0.2, 0.3]})
    ax = flexfin.plot_sweep(ds, "Ct")
    assert len(ax.lines) == 2
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), [3.0, 4.0, 5.0])
    assert len(flexfin.plot_sweep(ds, "Ct", x="lambda").lines) == 3
    with pytest.raises(ValueError, match="x: 'nope' is not an axis"):
        flexfin.plot_sweep(ds, "Ct", x="nope")


def test_an_old_file_without_deflection_still_draws_its_bent_foil(bent):
    ds = bent.dataset.drop_vars(["deflection", "curvature", "bending_energy", "chord_x"])
    x, w = plots.chord_deflection(ds)
    x2, w2 = plots.chord_deflection(bent.dataset)
    np.testing.assert_allclose(x, x2)
    np.testing.assert_allclose(w, w2, rtol=0, atol=1e-15)


def test_animation_frames_keep_the_bent_chord_line(tmp_path):
    case = case_from_dict({"foil": {"panels": 40}, "solver": TINY,
                           "hinge": [{"position": 0.5, "pi_k": 0.3}]})
    result, frames = animate.record(case, frames_per_cycle=5)
    chord = frames[-1].chord
    assert chord.shape == (3, 2)  # LE, hinge, TE
    assert math.hypot(*(chord[1] - chord[0])) == pytest.approx(0.5 * 0.1, rel=1e-12)
    path = animate.save_with_frames(result, frames, tmp_path / "f.nc")
    back = animate.saved_frames(flexfin.open_result(path).dataset)
    np.testing.assert_allclose(back[-1].chord, chord)
    # The TE deflection of the title is the stored w at the TE.
    renderer = animate._Renderer(back, 0.1, None)
    w = renderer._draw_chord(back[-1])
    last = np.argmin(np.abs(result.dataset["time"].values - back[-1].time))
    assert w == pytest.approx(float(result.dataset["deflection"].values[last, -1]), abs=1e-12)
