"""A run's Result whose Dataset is built when first asked for
(:class:`DeferredResult`), shared by the one-body loop
(:mod:`flexfin.simulation.loop`) and the school's (:mod:`flexfin.simulation.school`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from flexfin.results.result import Result

if TYPE_CHECKING:
    import xarray as xr


class DeferredResult(Result):
    """A :class:`Result` whose Dataset is built when first asked for.

    ``flexfin run`` without an output file reports metrics and run facts
    only: building no Dataset spares it importing xarray and pandas (and
    xarray's dask probes), ~0.3-0.4 s of a 2-3 s process.  Anything that
    reads ``dataset`` (writing NetCDF, a figure, a sweep) gets the same
    Dataset as before, built once; pickled, it is a plain Result."""

    def __init__(self, metrics, info, build: Callable[[], "xr.Dataset"]):
        self._build = build
        self._built = None
        super().__init__(metrics=metrics, info=info, dataset=None)

    @property
    def dataset(self) -> "xr.Dataset":
        if self._built is None:
            self._built = self._build()
            self._build = None  # the record, body and wake are not needed any more
        return self._built

    @dataset.setter
    def dataset(self, value) -> None:
        if value is not None:
            self._built, self._build = value, None

    def __reduce__(self):
        return (Result, (self.metrics, self.info, self.dataset))
