"""flexfin.kernels.compile_ahead: a cold run's later kernels compiled on the
second core.  What matters is that the version the second process compiles
is the one a run calls (else the run compiles it again): checked by running
small cases through every kernel of ``KERNELS`` and then making each
warm-up call, which must add no new compiled version."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from flexfin.case import load_case
from flexfin.cli.warmup import ahead_for, fill_ins_for
from flexfin.kernels import compile_ahead, dispatch
from flexfin.simulation.loop import simulate
from flexfin.studies.runner import examples_dir

pytestmark = [pytest.mark.xdist_group("numba-fmm"),
              pytest.mark.filterwarnings("ignore::flexfin.errors.NotPeriodicWarning")]

_SMALL = {"foil.panels": 40, "solver.steps_per_cycle": 20, "solver.min_cycles": 2,
          "solver.max_cycles": 2}


def _case(name, updates=None):
    return load_case(examples_dir() / name).with_updates({**_SMALL, **(updates or {})})


def test_the_warm_up_calls_compile_the_versions_a_run_calls(monkeypatch):
    monkeypatch.setattr(dispatch, "DOUBLET_FMM_PAIRS", 0)  # every wake sum by the FMM
    simulate(_case("baseline.toml"), progress=False)
    simulate(_case("one_hinge.toml"), progress=False)
    monkeypatch.setattr(dispatch, "DOUBLET_FMM_PAIRS", 10**18)  # and by the tree
    simulate(_case("baseline.toml"), progress=False)
    simulate(_case("one_hinge.toml"), progress=False)
    for name, (kernel, warm_call) in {**compile_ahead.KERNELS, **compile_ahead.FILL_INS}.items():
        called = set(kernel.signatures)
        assert called, f"{name}: no run called it"
        warm_call()
        assert set(kernel.signatures) == called, f"{name}: the warm-up compiled another version"


def test_the_kernels_ahead_follow_the_run():
    assert ahead_for(_case("baseline.toml")) == ("body_tree",)
    assert set(fill_ins_for(_case("baseline.toml"))) < set(fill_ins_for(_case("one_hinge.toml")))
    assert set(fill_ins_for(_case("one_hinge.toml"))) == set(compile_ahead.FILL_INS)
    # The one-hinge example stays under the FMM's size: the second process
    # makes the wake's tree, the cut's search and the wake's direct
    # gradient after the walk.
    hinged = load_case(examples_dir() / "one_hinge.toml")
    assert ahead_for(hinged) == ("body_tree", "doublet_tree", "cut_search", "wake_direct")
    # Twice as many cycles grow past it.
    longer = {"foil.panels": 150, "solver.steps_per_cycle": 150, "solver.max_cycles": 20}
    rigid = load_case(examples_dir() / "baseline.toml").with_updates(longer)
    assert ahead_for(rigid)[-1] == "doublet_fmm_in_order"
    assert ahead_for(hinged.with_updates(longer))[-1] == "doublet_gradient_fmm"


class _Running:
    """A stand-in for the second process that runs until stopped."""

    def __init__(self, *args, **kwargs):
        self.ended = False

    def poll(self):
        return 0 if self.ended else None

    def terminate(self):
        self.ended = True

    def wait(self):
        return 0


def test_a_kernel_made_ahead_is_no_fill_in_of_the_run(monkeypatch, tmp_path):
    monkeypatch.setattr(compile_ahead.subprocess, "Popen", _Running)
    monkeypatch.setattr(compile_ahead, "index_path", lambda kernel: tmp_path / "none.nbi")
    monkeypatch.setattr(compile_ahead, "_uncached", lambda kernel: True)
    hinged = load_case(examples_dir() / "one_hinge.toml")
    try:
        assert compile_ahead.start(ahead_for(hinged), fill_ins_for(hinged))
        assert compile_ahead._fill_ins == ["wake_self", "near_panels", "block_rows",
                                           "chain_step"]
    finally:
        compile_ahead.stop()


def test_nothing_starts_when_switched_off_or_all_cached(monkeypatch, tmp_path):
    monkeypatch.setenv(compile_ahead.SWITCH, "0")
    assert not compile_ahead.start(["doublet_tree"])
    monkeypatch.delenv(compile_ahead.SWITCH)
    cached = tmp_path / "cached.nbi"
    cached.write_bytes(b"")
    monkeypatch.setattr(compile_ahead, "index_path", lambda kernel: cached)
    assert not compile_ahead.start(["doublet_tree"])
    monkeypatch.setattr(compile_ahead, "index_path", lambda kernel: None)  # no private attributes
    assert not compile_ahead.start(["doublet_tree"])


def test_a_run_waits_for_the_index_and_not_for_a_process_that_ended(monkeypatch, tmp_path):
    index = tmp_path / "kernel.nbi"
    kernel = compile_ahead.KERNELS["doublet_tree"][0]
    writer = subprocess.Popen([sys.executable, "-c", "import time, pathlib; time.sleep(0.3); "
                               f"pathlib.Path({str(index)!r}).write_bytes(b'')"])
    monkeypatch.setattr(compile_ahead, "_process", writer)
    monkeypatch.setitem(compile_ahead._pending, id(kernel), index)
    t0 = time.perf_counter()
    compile_ahead.wait_for(kernel)
    assert index.exists() and time.perf_counter() - t0 >= 0.2
    writer.wait()
    # A second process that ended without writing the index: no wait.
    ended = subprocess.Popen([sys.executable, "-c", "pass"])
    ended.wait()
    monkeypatch.setattr(compile_ahead, "_process", ended)
    monkeypatch.setitem(compile_ahead._pending, id(kernel), tmp_path / "never.nbi")
    t0 = time.perf_counter()
    compile_ahead.wait_for(kernel)
    assert time.perf_counter() - t0 < 0.2
    assert not compile_ahead._pending


def test_a_waiting_run_compiles_its_fill_ins_and_then_sleeps(monkeypatch, tmp_path):
    index = tmp_path / "kernel.nbi"
    kernel = compile_ahead.KERNELS["body_tree"][0]
    writer = subprocess.Popen([sys.executable, "-c", "import time, pathlib; time.sleep(0.5); "
                               f"pathlib.Path({str(index)!r}).write_bytes(b'')"])
    called = []
    fake = {name: (type("K", (), {"signatures": []})(), lambda name=name: called.append(name))
            for name in ("first", "second")}
    monkeypatch.setattr(compile_ahead, "FILL_INS", fake)
    monkeypatch.setattr(compile_ahead, "_process", writer)
    monkeypatch.setitem(compile_ahead._pending, id(kernel), index)
    monkeypatch.setattr(compile_ahead, "_fill_ins", ["first", "second"])
    compile_ahead.wait_for(kernel)
    writer.wait()
    assert called == ["first", "second"] and index.exists()  # in order, then the wait went on
    assert compile_ahead._fill_ins == []
