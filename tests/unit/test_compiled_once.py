"""(slow) A cold run compiles each kernel once: no kernel of flexfin is
compiled for a second argument-type signature that differs only in a
literal constant or an omitted default (each such version is a whole
compile more of a first run; benchmarks/bench_compile.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_compile.py"

# The FMM's walk is compiled once per kind of source (doublet potential,
# its gradient) on purpose: each version keeps only its own near-field sum.
BY_KIND = {"flexfin.kernels.fmm._walk", "flexfin.kernels.fmm._walk_halves",
           "flexfin.kernels.fmm._fmm", "flexfin.kernels.fmm._doublet_fmm",
           "flexfin.kernels.fmm._doublet_fmm_serial"}


def _bench():
    spec = importlib.util.spec_from_file_location("bench_compile", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_a_cold_hinged_run_and_the_fmm_compile_each_kernel_once():
    bench = _bench()
    result = bench.run_fresh("examples/one_hinge.toml", 2, True)
    twice = bench.twice_compiled(result)
    assert set(twice) <= BY_KIND, {k: v for k, v in twice.items() if k not in BY_KIND}
    for name in BY_KIND & set(twice):
        kinds = {signature.split(",")[0] for signature in twice[name]}
        assert len(kinds) == len(twice[name]), (name, twice[name])  # one version per kind
    # the run's kernels and the FMM were compiled (the listener saw them)
    assert "flexfin.kernels.fmm.doublet_potential_gradient_fmm_in_order_serial" in result["kernels"]
    # a body's collocation points walk in one thread: no parallel walk compiled
    assert "flexfin.kernels.fmm._walk_halves" not in result["kernels"]
    assert "flexfin.kernels.tree._walk_tree_serial" in result["kernels"]
