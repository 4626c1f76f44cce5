"""flexfin: flexible, fish-fin-like propulsors in unsteady potential flow.

A 2D foil whose leading edge is driven (pitch, heave) and whose chord is a
chain of rigid elements joined by torsional springs, in inviscid flow solved
by a source-doublet boundary element method with a free wake.

Public API::

    case = flexfin.load_case("examples/baseline.toml")
    result = flexfin.simulate(case)
    result.metrics["eta"]; result.to_netcdf("out.nc")
    fig = flexfin.plot_result(result, "out.png")   # a matplotlib Figure
"""

from flexfin._version import __version__

_PLOTS = ("plot_result", "plot_wake", "plot_histories", "plot_bending", "plot_sweep",
          "save_figure")

__all__ = ["__version__", "load_case", "simulate", "Result", "open_result",
           "run_sweep", "open_sweep", *_PLOTS]


def __dir__():
    # The lazy names below are part of the public API: list them.
    return sorted(set(globals()) | set(__all__))


def __getattr__(name):
    # Lazy imports keep `import flexfin` (and the CLI's --help) fast: numba
    # kernels compile or load from cache only when a simulation needs them.
    if name == "load_case":
        from flexfin.case import load_case
        return load_case
    if name == "simulate":
        from flexfin.simulation.loop import simulate
        return simulate
    if name in ("Result", "open_result"):
        from flexfin.results import result as results
        return getattr(results, name)
    if name in ("run_sweep", "open_sweep"):
        from flexfin import sweep
        return getattr(sweep, name)
    if name in _PLOTS:  # matplotlib loads only when a figure is asked for
        from flexfin import plots
        return getattr(plots, name)
    if name == "optimize":
        from flexfin.optimize import optimize
        return optimize
    raise AttributeError(f"module 'flexfin' has no attribute {name!r}")
