"""flexfin's NetCDF files (results/netcdf.py): what is written is what is
read, from several threads at once, and a failed write leaves nothing."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import xarray as xr

from flexfin.results.netcdf import netcdf_bytes, open_netcdf, read_attributes, write_netcdf


def sample(seed: int = 0) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    return xr.Dataset(
        {"Ct": ("time", rng.normal(size=50), {"units": "1", "long_name": "thrust coefficient"}),
         "wake_x": (("node",), rng.normal(size=7)),
         "status": ((), "done"),
         "steps": ((), np.int64(40))},
        coords={"time": ("time", np.linspace(0.0, 1.0, 50), {"units": "s"})},
        attrs={"metric_Ct": 0.25, "info_json": '{"cycles": 3}', "case_toml": "[foil]\n"})


def test_a_file_reads_back_identical_and_its_attributes_alone(tmp_path):
    ds = sample()
    path = write_netcdf(ds, tmp_path / "sub" / "r.nc")
    xr.testing.assert_identical(open_netcdf(path), ds)
    attrs = read_attributes(path)
    assert attrs["metric_Ct"] == 0.25 and attrs["info_json"] == '{"cycles": 3}'
    assert attrs["case_toml"] == "[foil]\n"
    assert not list(tmp_path.glob("sub/*.tmp"))
    # The bytes are a whole file: xarray opens them from memory too.
    with xr.open_dataset(bytes(netcdf_bytes(ds))) as again:
        xr.testing.assert_identical(again.load(), ds)


def test_threads_writing_and_reading_at_once_each_get_their_own_file(tmp_path):
    datasets = [sample(seed) for seed in range(6)]
    errors: list[BaseException] = []
    reference = write_netcdf(datasets[0], tmp_path / "reference.nc")

    def work(i: int) -> None:
        try:
            for round_ in range(3):
                write_netcdf(datasets[i], tmp_path / f"t{i}-{round_}.nc")
                xr.testing.assert_identical(open_netcdf(reference), datasets[0])
        except BaseException as err:  # noqa: BLE001 (reported below)
            errors.append(err)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(datasets))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    for i, ds in enumerate(datasets):
        for round_ in range(3):
            xr.testing.assert_identical(open_netcdf(tmp_path / f"t{i}-{round_}.nc"), ds)


def test_a_write_that_fails_leaves_no_file_and_the_next_one_works(tmp_path):
    bad = xr.Dataset({"x": ("t", np.array([{"a": 1}, {"b": 2}], dtype=object))})
    with pytest.raises((TypeError, ValueError)):
        write_netcdf(bad, tmp_path / "bad.nc")
    assert list(tmp_path.iterdir()) == []
    # The library's lock was released: another write goes through.
    xr.testing.assert_identical(open_netcdf(write_netcdf(sample(), tmp_path / "ok.nc")), sample())


def test_a_file_that_is_not_netcdf_raises_oserror(tmp_path):
    text = tmp_path / "plain.nc"
    text.write_text("not a NetCDF file")
    with pytest.raises(OSError):
        read_attributes(text)
    with pytest.raises(OSError):
        read_attributes(tmp_path / "missing.nc")
