"""What a result file costs: building, writing, opening and reading the
attributes of flexfin's NetCDF files (src/flexfin/results/netcdf.py), for
the results of the example cases.

    python benchmarks/bench_netcdf.py [--repeats N] [CASE ...]

Prints, per case, the number of variables and the file's size, then the
median time [ms] of each operation over N repeats. Where the h5netcdf
package is importable (it is not a dependency), the same Dataset written
and opened through xarray's h5netcdf engine is timed too, with the ratio.
Medians of one run on one machine: compare the ratios, not the times.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import os
import statistics
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = ("examples/baseline.toml", "examples/one_hinge.toml")


def median_ms(work, repeats: int) -> float:
    """Median wall time of ``work()`` [ms] over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def file_dataset(case_path: str):
    """The Dataset a run of ``case_path`` writes (metrics and info included)."""
    import flexfin
    from flexfin.results.result import metric_variables

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = flexfin.simulate(flexfin.load_case(ROOT / case_path), progress=False)
    ds = result.dataset.copy().assign(metric_variables(result.metrics, prefix="metric_"))
    ds.attrs.update({f"metric_{k}": float(v) for k, v in result.metrics.items()})
    return ds


def h5netcdf_timings(ds, path: Path, repeats: int) -> dict[str, float]:
    """Build and open times [ms] of the same file through h5netcdf."""
    import xarray as xr

    def build():
        buffer = io.BytesIO()
        ds.to_netcdf(buffer, engine="h5netcdf")

    def load():
        with xr.open_dataset(path, engine="h5netcdf") as opened:
            opened.load()

    return {"build": median_ms(build, repeats), "open and load": median_ms(load, repeats)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=CASES)
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    from flexfin.results.netcdf import netcdf_bytes, open_netcdf, read_attributes, write_netcdf

    has_h5netcdf = importlib.util.find_spec("h5netcdf") is not None
    print(f"load average {os.getloadavg()[0]:.2f}; medians of {args.repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            ds = file_dataset(case)
            path = write_netcdf(ds, Path(tmp) / "result.nc")
            print(f"\n{case}: {len(ds.variables)} variables, {path.stat().st_size / 1e3:.0f} kB")
            ours = {"build": median_ms(lambda: netcdf_bytes(ds), args.repeats),
                    "write (build + file)": median_ms(lambda: write_netcdf(ds, path),
                                                      args.repeats),
                    "open and load": median_ms(lambda: open_netcdf(path), args.repeats),
                    "attributes only": median_ms(lambda: read_attributes(path), args.repeats)}
            other = h5netcdf_timings(ds, path, args.repeats) if has_h5netcdf else {}
            for name, ms in ours.items():
                line = f"  {name:22s} {ms:8.1f} ms"
                if name in other:
                    line += f"   h5netcdf {other[name]:8.1f} ms   ratio {other[name] / ms:5.1f}"
                print(line)
    if not has_h5netcdf:
        print("\n(h5netcdf is not installed: no comparison)")


if __name__ == "__main__":
    main()
