"""`railgear simulate` accepted inputs: a short constant-speed run with a spall, its file and plot,
and the motor torque it was asked for (`--motor-torque-nm`, honoured in a constant-speed run)."""

import numpy as np
import pytest
import xarray as xr

from railgear_jax import cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TORQUE_NM = 600.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("simulate")
    argv = [
        "simulate", "--speed-kmh", "60", "--duration-s", "0.05", "--spall-length-mm", "4",
        "--motor-torque-nm", str(TORQUE_NM), "--out", str(d / "run.nc"), "--plot", str(d / "run.png"),
    ]
    assert cli.main(argv) == 0
    return d


def test_the_file_and_the_plot_are_written(run):
    ds = xr.load_dataset(run / "run.nc", engine="h5netcdf")
    assert int(ds.status.max()) == 0
    assert ds.sizes["time"] == round(0.05 * 10_000) + 1
    assert ds.attrs["spall_mm"] == "4.0 x 4.0 x 4.0"
    # the speed held is the one asked for, 60 km/h
    np.testing.assert_allclose(ds.speed.values * 3.6, 60.0, atol=0.05)
    assert (run / "run.png").read_bytes()[:8] == PNG_MAGIC


def test_the_motor_torque_asked_for_is_applied(run):
    """The PI controller trims around the feed-forward torque: the mean stays at the set value."""
    ds = xr.load_dataset(run / "run.nc", engine="h5netcdf")
    torque = ds.motor_torque.values  # (time, wheelset), N m
    np.testing.assert_allclose(torque.mean(axis=0), TORQUE_NM, rtol=0.02)
