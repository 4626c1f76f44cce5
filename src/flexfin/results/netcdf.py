"""flexfin's NetCDF files: written, opened and their attributes read.

Every file flexfin writes (a run's result, a sweep's cases, a linear
result, an optimizer's history) is NetCDF-4 (HDF5 underneath), written by
the netCDF-C library (the ``netCDF4`` package, xarray's ``netcdf4``
engine). Measured on the examples' results (39 and 43 variables): 16-19 ms
to build a file against 87-99 ms through h5netcdf, 15-17 ms against
63-69 ms to open and load one (benchmarks/bench_netcdf.py); a sweep writes
and reads one file a case.

A file is built in memory (netCDF-C's diskless mode) and then written
under a temporary name and renamed, so that only plain file I/O touches
the disk: a full disk or a read-only folder is one OSError, never a
half-written HDF5 file (or a crash when HDF5 flushes it at exit). The
netCDF-C library is not thread-safe: every call into it here holds the
lock xarray holds for it, from the open to the close (Dask workers run
several tasks in threads), never a distributed lock from a scheduler.
Read flexfin's files with :func:`open_netcdf` where threads may run.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import xarray as xr

ENGINE = "netcdf4"  # xarray's engine for every file flexfin reads


def _library_lock():
    """The process's lock around netCDF-C (xarray's, so that our calls and
    xarray's own reads never run in the library at once)."""
    from xarray.backends.netCDF4_ import NETCDF4_PYTHON_LOCK

    return NETCDF4_PYTHON_LOCK


def netcdf_bytes(ds: xr.Dataset) -> bytes:
    """The NetCDF-4 file of ``ds``, built in memory (module docstring)."""
    import netCDF4
    from xarray.backends import NetCDF4DataStore

    with _library_lock():
        nc = netCDF4.Dataset("in-memory.nc", mode="w", memory=1 << 16, format="NETCDF4")
        try:
            # The store takes no lock of its own: this one is held throughout.
            ds.dump_to_store(NetCDF4DataStore(nc, lock=False))
        except BaseException:
            with contextlib.suppress(Exception):
                nc.close()
            raise
        return bytes(nc.close())


def write_atomic(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) under a temporary name, then rename:
    never a half-written file, and no temporary one left behind when the
    write fails (a full disk, Ctrl-C). Every file flexfin writes goes
    through it."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``ds`` to ``path`` (:func:`write_atomic` of
    :func:`netcdf_bytes`), making the parent folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, netcdf_bytes(ds))
    return path


def open_netcdf(path: str | os.PathLike) -> xr.Dataset:
    """The Dataset of a NetCDF file, loaded into memory and the file closed.

    The library's lock is held from the open to the close: xarray takes it
    only around each read of data, and reads a file's metadata outside it
    (two threads opening files at once crashed the interpreter, measured).
    """
    import xarray as xr

    with _library_lock():
        with xr.open_dataset(os.fspath(path), engine=ENGINE, lock=False) as ds:
            return ds.load()


def read_attributes(path: str | os.PathLike) -> dict[str, Any]:
    """The global attributes of a NetCDF file, without reading its
    variables (what a sweep asks of every finished case). Raises OSError
    for a file that does not open as NetCDF."""
    import netCDF4

    with _library_lock():
        with netCDF4.Dataset(os.fspath(path), mode="r") as nc:
            return {name: nc.getncattr(name) for name in nc.ncattrs()}
