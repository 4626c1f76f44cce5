"""The study report (flexfin.studies.report, report_data, report_format;
the command line benchmarks/study_report.py) on tiny synthetic sweeps (no
simulation): the peaks and parabolas, the per-case relative changes, partial
studies, the sweep folder read back, the study's log and the docs' marked
regions."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import numpy as np
import pytest

from flexfin.studies import report_format
from flexfin.studies.report import (
    build_report,
    curve_peaks,
    equal_grid_index,
    missing_cases,
    one_hinge_summary,
    relative_changes,
    run_facts,
    unsettled,
)
from flexfin.studies.report_data import ONE_DIMS, Sweep, read_log, read_sweep, sweep_wall
from flexfin.studies.report_format import (
    CLAIMS_HEADING,
    CLAIMS_POINTER,
    COST_END,
    COST_HEADING,
    COST_START,
    RESULTS_END,
    RESULTS_START,
    render_cost,
    render_results,
    replace_region,
    with_claims_pointer,
    write_docs,
)

PI_K = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
LAMBDAS = np.array([0.0, 0.8])
VERTEX = (0.32, 0.24)  # the A* parabola's vertex per lambda, off the grid


def one_hinge(scale=1.0, status=None, periodic=None):
    """A* = 2 - 3 (Pi_k - vertex)^2 per lambda (a true parabola: the
    three-point fit returns the vertex exactly); Ct = scale x (1 + Pi_k)
    x (1 + lambda); eta rising for lambda 0.8, with one dip for lambda 0."""
    a_star = np.array([2.0 - 3.0 * (PI_K - v) ** 2 for v in VERTEX])
    ct = scale * np.outer(1.0 + LAMBDAS, 1.0 + PI_K)
    eta = np.array([[0.2, 0.15, 0.3, 0.4, 0.5], [0.2, 0.25, 0.3, 0.35, 0.4]])
    status = np.full(a_star.shape, "done") if status is None else status
    nan = np.where(status == "done", 1.0, np.nan)
    data = {"A_star": a_star * nan, "Ct": ct * nan, "eta": eta * nan, "Cp": 2 * ct * nan,
            "periodic": (np.ones(a_star.shape) if periodic is None else periodic) * nan,
            "cycles": 6.0 * nan, "wall_time_s": 100.0 * nan}
    return Sweep("one", ONE_DIMS, {"lambda": LAMBDAS, "pi_k": PI_K}, data, status,
                    np.full(status.shape, ""), "test", "synthetic", max_cycles=10)


def test_one_hinge_peaks_are_the_grid_maximum_and_the_parabola_vertex():
    rows = one_hinge_summary(one_hinge())["per_lambda"]
    assert rows["0"]["A_star_peak"]["grid"] == pytest.approx(0.3)
    assert rows["0"]["A_star_peak"]["parabolic"] == pytest.approx(0.32, abs=1e-12)
    assert rows["0"]["A_star_peak"]["value"] == pytest.approx(2.0 - 3.0 * 0.02 ** 2)
    assert rows["0.8"]["A_star_peak"]["grid"] == pytest.approx(0.2)
    assert rows["0.8"]["A_star_peak"]["parabolic"] == pytest.approx(0.24, abs=1e-12)
    # Ct rises with Pi_k: its peak is the grid's end, where no parabola goes
    assert rows["0.8"]["Ct_peak"]["grid"] == pytest.approx(0.5)
    assert rows["0.8"]["Ct_peak"]["parabolic"] is None
    assert rows["0.8"]["Ct_peak"]["value"] == pytest.approx(1.8 * 1.5)
    assert rows["0"]["eta_monotonic"] is False and rows["0.8"]["eta_monotonic"] is True
    assert rows["0"]["eta_first"] == 0.2 and rows["0.8"]["eta_last"] == 0.4


def test_relative_changes_median_largest_and_where():
    default = one_hinge()
    paper = one_hinge()
    change = np.array([[0.01, -0.02, 0.03, 0.0, 0.0], [0.0, 0.0, -0.10, 0.0, 0.05]])
    paper.data["Ct"] = default.data["Ct"] * (1.0 + change)
    paper.data["periodic"][1, 2] = 0.0  # the largest change is an unsettled case
    ct = relative_changes(paper, default)["Ct"]
    assert ct["cases"] == 10
    assert ct["median_abs"] == pytest.approx(np.median(np.abs(change)))
    assert ct["max_signed"] == pytest.approx(-0.10)
    assert ct["where"] == "lambda 0.8, Pi_k 0.3"
    assert ct["settled_cases"] == 9
    assert ct["median_abs_settled"] == pytest.approx(np.median(np.delete(np.abs(change), 7)))
    assert relative_changes(paper, default)["A_star"]["max_signed"] == 0.0


def test_a_partial_row_has_no_peak_and_its_cases_are_listed():
    status = np.full((2, 5), "done", dtype="<U7")
    status[0, 4] = "missing"
    status[1, 2] = "failed"
    paper = one_hinge(scale=1.1, status=status)
    summary = one_hinge_summary(paper)
    assert summary["complete"] is False and summary["eta_max"] is None
    row0, row1 = summary["per_lambda"]["0"], summary["per_lambda"]["0.8"]
    assert row0["A_star_peak"]["grid"] is None and row1["Ct_peak"]["value"] is None
    assert row0["cases"] == 4 and row0["missing_pi_k"] == [0.5]
    assert row0["eta_monotonic"] is False  # 0.2 -> 0.15 among the cases in decides it
    assert row1["eta_monotonic"] is None   # rising so far: undecided
    assert missing_cases(paper) == ["lambda 0: Pi_k 0.5", "lambda 0.8: Pi_k 0.3"]
    changes = relative_changes(paper, one_hinge())["Ct"]
    assert changes["cases"] == 8
    assert changes["median_abs"] == pytest.approx(0.1)
    facts = run_facts(paper)
    assert facts["done"] == 8 and facts["missing"] == 1 and len(facts["failed"]) == 1
    assert facts["wall_s"]["sum"] == pytest.approx(800.0)


def test_unsettled_counts_at_each_resolution():
    periodic = np.array([[0.0, 1.0, 0.0, 1.0, 1.0], [1.0, 1.0, 1.0, 1.0, 0.0]])
    sweep = one_hinge(periodic=periodic)
    assert unsettled(sweep, ()) == 3
    assert unsettled(sweep, (0,)) == 2
    among = np.zeros((2, 5), dtype=bool)
    among[0, :2] = True
    assert unsettled(sweep, (0,), among) == 1
    assert one_hinge_summary(sweep, among=among)["per_lambda"]["0"]["unsettled_among"] == 1


def test_two_peaks_and_the_dip_between_them():
    x = np.round(np.arange(0.05, 1.0001, 0.05), 10)
    y = 3.0 + np.maximum(2.0 - 50.0 * (x - 0.22) ** 2, 3.0 - 50.0 * (x - 0.68) ** 2)
    peaks, dips = curve_peaks(x, y)
    assert [p["grid"] for p in peaks] == pytest.approx([0.2, 0.7])
    assert [p["parabolic"] for p in peaks] == pytest.approx([0.22, 0.68], abs=1e-9)
    assert [p["value"] for p in peaks] == pytest.approx([5.0 - 50 * 0.02 ** 2,
                                                         6.0 - 50 * 0.02 ** 2])
    assert len(dips) == 1 and dips[0]["grid"] == pytest.approx(0.45)
    assert dips[0]["value"] == pytest.approx(3.0 + 3.0 - 50.0 * 0.23 ** 2)
    # a wobble shallower than DIP_DEPTH does not split a curve
    flat = np.array([1.0, 1.2, 1.19, 1.21, 1.0])
    assert len(curve_peaks(np.arange(5.0), flat)[0]) == 1


def test_the_twelve_equally_spaced_pi_k_on_the_refined_grid():
    grid = np.sort(np.concatenate([np.linspace(0.05, 1.0, 12), [0.16, 0.18, 0.2, 0.24]]))
    idx = equal_grid_index(grid)
    assert np.allclose(grid[idx], np.linspace(0.05, 1.0, 12))
    assert equal_grid_index(PI_K) is None


def _fake_sweep_folder(folder: Path, done: dict[tuple[int, int], dict[str, float]]) -> None:
    """A sweep folder as flexfin.sweep writes one: manifest, and a result
    file (metrics and info as attributes) for each case in ``done``."""
    import xarray as xr

    from flexfin.results.netcdf import write_netcdf

    cases = []
    for i, lam in enumerate(LAMBDAS):
        for j, pk in enumerate(PI_K):
            cid = f"case-{i}{j}"
            cases.append({"index": [i, j], "id": cid, "file": f"{cid}.nc",
                          "values": {"lambda": lam, "pi_k": pk}})
            if (i, j) in done:
                attrs = {f"metric_{key}": value for key, value in done[(i, j)].items()}
                attrs.update(git_commit="abcdef0123", git_dirty=str(j > 2).lower(),
                             sweep_case_id=cid,  # as a sweep's worker stamps it
                             info_json=json.dumps({"cycles": 7.0, "periodic": False,
                                                   "wall_time_s": 42.0,
                                                   "fsi_fallback_steps": 3}))
                write_netcdf(xr.Dataset(attrs=attrs), folder / f"{cid}.nc")
    axes = [{"name": n, "size": len(v), "labels": None,
             "keys": [{"key": k, "name": n, "values": list(map(float, v))}]}
            for n, k, v in (("lambda", "hinge[0].position", LAMBDAS),
                            ("pi_k", "hinge[0].pi_k", PI_K))]
    toml = ("[foil]\npanels = 700\n[solver]\nsteps_per_cycle = 800\nmax_cycles = 7\n"
            "coupling = \"iqn\"\n")
    (folder / "cases.json").write_text(json.dumps({
        "format": "flexfin-sweep-1", "name": "fake", "axes": axes, "cases": cases,
        "base_case_toml": toml}))


def test_a_sweep_folder_read_back(tmp_path):
    _fake_sweep_folder(tmp_path, {(0, 1): {"Ct": 1.5, "Cp": 3.0, "eta": 0.5, "A_star": 1.2},
                                  (1, 4): {"Ct": 0.5, "Cp": 2.0, "eta": 0.25, "A_star": 1.1}})
    sweep = read_sweep(tmp_path, ONE_DIMS, "fake")
    assert sweep.done.sum() == 2 and sweep.done[0, 1] and sweep.done[1, 4]
    assert sweep.get("Ct")[1, 4] == 0.5 and np.isnan(sweep.get("Ct")[0, 0])
    assert sweep.resolution == "700 panels, 800 steps per cycle, coupling `iqn`"
    facts = run_facts(sweep)
    assert facts["unsettled"] == 2 and facts["at_max_cycles"] == 2
    assert facts["fallback_cases"] == 2 and facts["fallback_steps"] == 6
    assert facts["wall_s"]["median"] == 42.0
    assert facts["code"] == {"abcdef0": 1, "abcdef0 (dirty)": 1}
    assert read_sweep(tmp_path / "absent", ONE_DIMS, "x") is None


def test_the_log_gives_each_sweeps_wall_and_the_running_one(tmp_path):
    log = tmp_path / "study.log"
    log.write_text(
        "start one-hinge pool 2026-12-15T08:00:00 load 0.05 0.43 0.73 commit abc\n"
        "end one-hinge pool rc=0 wall=3600.5 s 2026-12-15T09:00:00 load 2.0 2.0 1.9\n")
    now = dt.datetime(2026, 12, 15, 9, 10, tzinfo=dt.timezone.utc)
    walls = read_log(log, now)
    assert walls["one-hinge pool"]["wall_s"] == 3600.5
    assert walls["one-hinge pool"]["load_start"] == "0.05 0.43 0.73"
    # the two-hinge sweep started when the one-hinge one ended and is not logged yet
    assert sweep_wall(walls, "two-hinge pool", "one-hinge pool") is None
    with log.open("a") as f:
        f.write("end two-hinge pool rc=0 wall=300 s 2026-12-15T09:05:00 load 2.0 2.0 2.0\n")
    walls = read_log(log, now)
    assert walls["two-hinge pool"]["start"] == dt.datetime(2026, 12, 15, 9, 0,
                                                           tzinfo=dt.timezone.utc)
    log.write_text("start one-hinge pool 2026-12-15T08:00:00 load 0.05 0.43 0.73 commit abc\n")
    running = sweep_wall(read_log(log, now), "one-hinge pool")
    assert running["running"] and running["wall_s"] == pytest.approx(4200.0)


def test_docs_regions_replace_only_their_own_text():
    text = ("# R\n\n## Two hinges\n\nold two\n\n## The paper's claims\n\n| claim |\n\n"
            "### The paper's whole study at its resolution (measured)\n\nold body\nmore\n\n"
            "## Sweeps\n\nkeep\n")
    once = replace_region(text, RESULTS_START, RESULTS_END, "new A", CLAIMS_HEADING,
                             before=True)
    assert once.index(RESULTS_START) < once.index(CLAIMS_HEADING)
    assert "old two" in once and "new A" in once
    twice = replace_region(once, RESULTS_START, RESULTS_END, "newer A",
                              CLAIMS_HEADING, before=True)
    assert "new A\n" not in twice and twice.count(RESULTS_START) == 1
    assert twice.replace("newer A", "new A") == once
    cost = replace_region(twice, COST_START, COST_END, "cost", COST_HEADING,
                             before=False)
    assert "old body" not in cost and "more" not in cost and "## Sweeps\n\nkeep" in cost
    assert cost.index(COST_START) > cost.index(COST_HEADING)
    pointed = with_claims_pointer(cost)
    assert pointed.count(CLAIMS_POINTER) == 1
    assert with_claims_pointer(pointed) == pointed


def test_the_report_renders_on_a_partial_study():
    status = np.full((2, 5), "done", dtype="<U7")
    status[1, :] = "missing"
    sweeps = {"default_one": one_hinge(), "default_two": None,
              "paper_one": one_hinge(scale=1.05, status=status), "paper_two": None}
    report = build_report(sweeps, {}, commit="abc", created="now")
    text = render_results(report)
    prose = " ".join(text.split())  # the prose is wrapped, the tables are not
    assert report["partial"] and "**Partial" in text
    assert "one hinge: 5 of 10 cases in; not yet in: lambda 0.8: all 5" in prose
    assert "| 0 | 5 / 5 | 0.30 (2) / 0.30 (2) | 0.32 / 0.32 |" in text
    assert "two hinges: not started" in prose
    assert "* Resonance (A* peak, parabola's Pi_k): lambda 0: 0.32 -> 0.32 (+0.000)." in prose
    assert "* Peak Ct: lambda 0: 1.5 -> 1.58 (+5.0 %)." in prose
    assert "| Ct | 5 | 5.0 % |" in text.replace("| one hinge ", "")
    assert "cost" in report and render_cost(report).count("\n") > 2


def test_write_docs_stages_only_its_regions_on_top_of_head(tmp_path, monkeypatch):
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("needs git")

    def git(*args):
        return subprocess.run(["git", *args], cwd=tmp_path, capture_output=True, text=True,
                              check=True).stdout

    docs = tmp_path / "docs"
    docs.mkdir()
    results, performance = docs / "results.md", docs / "performance.md"
    results.write_text("# R\n\n## Two\n\nt\n\n## The paper's claims\n\n| c |\n")
    performance.write_text(f"# P\n\n{COST_HEADING}\n\nold\n\n## Sweeps\n\nkeep\n")
    git("init", "-q")
    git("-c", "user.name=t", "-c", "user.email=t@t", "add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "docs")
    # another engineer's uncommitted edit elsewhere in the same file
    performance.write_text(performance.read_text() + "\n### Theirs\n\nnot mine\n")
    monkeypatch.setattr(report_format, "ROOT", tmp_path)
    monkeypatch.setattr(report_format, "RESULTS_MD", results)
    monkeypatch.setattr(report_format, "PERFORMANCE_MD", performance)
    monkeypatch.setattr(report_format, "render_results", lambda report: "RESULTS BODY")
    monkeypatch.setattr(report_format, "render_cost", lambda report: "COST BODY")
    write_docs({}, stage=True)
    staged = git("show", ":docs/performance.md")
    assert "COST BODY" in staged and "old" not in staged and "not mine" not in staged
    assert "not mine" in performance.read_text() and "COST BODY" in performance.read_text()
    staged_results = git("show", ":docs/results.md")
    assert staged_results.index("RESULTS BODY") < staged_results.index(CLAIMS_HEADING)
    assert CLAIMS_POINTER in staged_results
    assert git("diff", "--stat").strip().endswith("1 file changed, 4 insertions(+)")


def test_a_two_hinge_grid_run_on_dask_only_is_reported_as_such():
    """--two-on dask: the two-hinge row is the Dask sweep's (its wall from
    the log's 'two-hinge dask' entry), and no Dask-against-pool ratio is
    claimed where no pool run of the same cases exists."""
    now = dt.datetime(2026, 12, 15, 9, 10, tzinfo=dt.timezone.utc)
    log = {"one-hinge pool": {"start": now, "end": now, "wall_s": 100.0, "rc": 0,
                              "load_start": "0 0 0", "load_end": "1 1 1", "running": False},
           "two-hinge dask": {"start": now, "end": now, "wall_s": 40.0, "rc": 0,
                              "load_start": "1 1 1", "load_end": "1 1 1", "running": False}}
    sweeps = {"default_one": one_hinge(), "default_two": None,
              "paper_one": one_hinge(scale=1.05), "paper_two": None}
    on_dask = render_cost(build_report(sweeps, log, commit="abc", created="now",
                                             two_on="dask"))
    assert "on a local Dask cluster" in on_dask and "then the two-hinge file again" not in on_dask
    assert on_dask.count("| two hinges, Dask (2 workers) |") <= 1
    assert "not measured (the two-hinge grid ran on the Dask cluster only" in " ".join(
        on_dask.split())
    on_pool = render_cost(build_report(sweeps, log, commit="abc", created="now"))
    assert "then the two-hinge file again" in " ".join(on_pool.split())


def test_the_script_keeps_its_command_line(capsys):
    """benchmarks/study_report.py: its options, and an error for a missing one."""
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "study_report.py"
    spec = importlib.util.spec_from_file_location("study_report_cli", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    with pytest.raises(SystemExit) as exit_help:
        script.main(["--help"])
    assert exit_help.value.code == 0
    usage = capsys.readouterr().out
    for option in ("--one", "--two", "--two-dask", "--two-on", "--log", "--default-one",
                   "--default-two", "--figures-data", "--rigid", "--json", "--write-docs",
                   "--stage"):
        assert option in usage
    with pytest.raises(SystemExit) as exit_missing:
        script.main(["--one", "x"])
    assert exit_missing.value.code == 2 and "--two" in capsys.readouterr().err
