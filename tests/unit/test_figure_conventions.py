"""What every figure's text follows: symbols typeset (mathtext, never a
variable name such as Pi_k, eta_actuator, A*), colour bars labelled and
dimensionless like the axes, titles inside the figure, a note where a
panel has nothing to draw; and the optimizer's linear chord line in the
time domain's frame and sign."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.text import Text

from flexfin import plots
from flexfin.case import case_from_dict
from flexfin.simulation.loop import simulate
from flexfin.studies import animate

TINY = {"steps_per_cycle": 24, "max_cycles": 3, "min_cycles": 3}
# A variable name where a typeset symbol belongs: Pi_k, eta_actuator, A*,
# a bare Ct/Cp outside $...$.
PLAIN = re.compile(r"Pi_k|Pi_eff|eta_actuator|A\*|\bC[tp]\b|Π_k")


@pytest.fixture(scope="module")
def bent():
    case = case_from_dict({"foil": {"panels": 40}, "motion": {"pitch_amplitude_deg": 0.5},
                           "solver": TINY, "hinge": [{"position": 0.4, "pi_k": 0.3}]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 3 cycles: not periodic, and none is needed here
        return case, simulate(case, progress=False)


def texts(fig: Figure) -> list[str]:
    """Every non-empty text artist of the figure, with the maths taken out."""
    out = []
    for t in fig.findobj(Text):
        s = t.get_text()
        if s:
            out.append(re.sub(r"\$[^$]*\$", "", s))
    return out


def colorbar_labels(fig: Figure) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_label() == "<colorbar>"]


def test_the_run_figure_names_symbols_typeset_and_colours_dimensionless(bent):
    _, result = bent
    fig = plots.plot_result(result)
    assert not [s for s in texts(fig) if PLAIN.search(s)]
    assert r"$\Pi_k$ = 0.3" in fig._suptitle.get_text()
    labels = colorbar_labels(fig)
    assert r"vortex strength $\Gamma / (U c)$" in labels and "$t/T$ in the last cycle" in labels
    assert not any("m$^2$/s" in s for s in labels)


def test_the_vortex_colours_are_gamma_over_u_c(bent):
    _, result = bent
    ds = result.dataset
    ax = plots.plot_wake(result)
    gamma = plots.wake_node_strength(ds["wake_mu"].values)[:-1]
    np.testing.assert_allclose(ax.collections[-1].get_array(),
                               gamma / (ds.attrs["speed"] * ds.attrs["chord"]), rtol=1e-12)


def test_the_animation_title_fits_in_the_frame_and_its_colour_bar_is_dimensionless(bent):
    _, result = bent
    frames = [animate.Frame(time=0.1, body=np.array([[0.0, 0.0], [0.1, 0.01], [0.0, 0.0]]),
                            wake=np.array([[0.12, 0.0], [0.11, 0.0], [0.1, 0.0]]),
                            gamma=np.array([1e-3, -1e-3, 0.0]))]
    long_name = "examples/a_rather_long_case_file_name_for_a_narrow_frame"
    r = animate._Renderer(frames, 0.1, 1 / 2.87, speed=0.1,
                          title=f"{long_name}: $C_t$ = 1.23, $\\eta$ = 0.456")
    r.draw(0)
    renderer = r.canvas.get_renderer()
    width, height = r.fig.bbox.width, r.fig.bbox.height
    for t in (r.fig._suptitle, r.label):
        box = t.get_window_extent(renderer)
        assert box.x0 >= 0 and box.x1 <= width and box.y0 >= 0 and box.y1 <= height, t.get_text()
    assert "$t/T$" in r.label.get_text()
    assert colorbar_labels(r.fig) == [r"vortex strength $\Gamma / (U c)$"]
    # the colour scale: Gamma / (U c) = 1e-3 / (0.1 * 0.1) = 0.1
    assert r.points.norm.vmax == pytest.approx(0.1, rel=0.05)


def test_the_study_figures_label_with_symbols(tmp_path):
    pi_k, lam = np.linspace(0.1, 1.0, 4), np.array([0.2, 0.6])
    grid = np.add.outer(lam, pi_k)
    one = {"pi_k": pi_k, "lambda": lam, "rigid": {}, **{k: grid for k in (
        "A_star", "Ct", "Cp", "eta", "Ct_prime", "Cp_prime", "Cp_actuator")}}
    figs = [plots.plot_one_hinge(one), plots.plot_one_hinge_prime(one),
            plots.plot_two_hinges({"pi_k": pi_k, "positions": (0.2, 0.7), "rigid": {},
                                   "one_hinge": one, **{k: pi_k for k in (
                                       "A_star", "Ct", "Cp", "eta", "Ct_prime", "Cp_prime",
                                       "Cp_actuator")}})]
    for fig in figs:
        fig.canvas.draw()
        assert not [s for s in texts(fig) if PLAIN.search(s)]
    # Fig. 5's maps: each colour bar names its quantity
    assert sorted(colorbar_labels(figs[1])) == ["$C_p'$", "$C_t'$"]
    assert any(r"\eta_{\mathrm{actuator}}" in ax.get_ylabel() for ax in figs[0].axes)


def test_the_wake_evidence_without_a_resonance_says_why(tmp_path, monkeypatch):
    """Quick mode runs one Pi_k at lambda = 0: no peak; the panel says so."""
    from flexfin.studies import evidence

    drawn = {}
    monkeypatch.setattr("flexfin.plots.write_study_figure",
                        lambda fig, path, mark=None: drawn.setdefault("fig", fig))
    data = {"models": {"default": {"rigid": {"eta": 0.18}},
                       "path": {"rigid": {"eta": 0.2}}}}
    evidence.plot_wake_evidence(data, tmp_path / "w.png")
    fig = drawn["fig"]
    notes = [t.get_text() for t in fig.axes[1].texts]
    assert any("no model's $A^*$ peak is bracketed" in s for s in notes)
    assert not [s for s in texts(fig) if PLAIN.search(s)]
    assert r"$\Pi_k$" in fig.axes[1].get_xlabel()


def test_the_linear_chord_line_has_the_time_domains_sign(bent):
    """At 0.5 deg (the linear range) the optimizer figure's linear TE y/c
    and w/c follow the time-domain run's te_y and TE deflection over the
    last cycle, phase for phase: correlation above 0.99 (measured 0.9999
    and 0.9992 on 40 panels, 24 steps; a flipped sign gives -0.9999) and
    peak-to-peak within 30 % (measured 22 %: coarse grid)."""
    from flexfin.optimize.figures import cycle_shapes

    case, result = bent
    ds = result.dataset
    n, c = TINY["steps_per_cycle"], ds.attrs["chord"]
    te = ds["te_y"].values[-n:] / c
    w = ds["deflection"].values[-n:, -1] / c
    assert ds["time"].values[-n] * case.motion.frequency == pytest.approx(2.0)  # phase 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, y, bend = cycle_shapes(case, phases=n)
    for run, linear in ((te, y[:, -1]), (w, bend[:, -1])):
        assert np.corrcoef(run, linear)[0, 1] > 0.99
        assert np.ptp(linear) == pytest.approx(np.ptp(run), rel=0.3)


def test_the_optimum_figure_keys_its_phases_and_names_each_model(bent, tmp_path, monkeypatch):
    from flexfin.optimize import figures

    case, result = bent
    run_file = result.to_netcdf(tmp_path / "run.nc")
    drawn = {}
    monkeypatch.setattr(figures, "save_png", lambda fig, path: drawn.setdefault("fig", fig))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        figures.plot_deflection(Path(tmp_path / "d.png"), case, "optimum", Path(run_file))
    fig = drawn["fig"]
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert [ax.get_title()[:3] for ax in panels] == ["(a)", "(b)", "(c)"]
    assert "linear model" in panels[1].get_title() and "time-domain" in panels[2].get_title()
    assert panels[1].get_ylim() == panels[2].get_ylim()  # one w/c scale
    assert colorbar_labels(fig) == ["phase $t/T$ in the cycle"]


def test_the_coarse_mark_leaves_the_title_readable(bent):
    """A long case title is wrapped clear of the red corner mark."""
    _, result = bent
    fig = plots.plot_result(result, title="a very long case line, " * 8)
    plots.mark_figure(fig, "quick (coarse)")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    mark = next(t for t in fig.texts if t.get_text() == "quick (coarse)")
    title = fig._suptitle.get_window_extent(renderer)
    box = mark.get_bbox_patch().get_window_extent(renderer)
    assert title.x0 > box.x1 and title.x1 < fig.bbox.width
