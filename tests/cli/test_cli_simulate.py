"""`railgear simulate` accepted inputs: a short constant-speed run with a spall, its file and plot,
and the motor torque it was asked for (`--motor-torque-nm`, honoured in a constant-speed run)."""

import errno
import pathlib
import tempfile

import numpy as np
import pytest
import xarray as xr

from railgear_jax import cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TORQUE_NM = 600.0


RUN = ["simulate", "--speed-kmh", "60", "--duration-s", "0.05", "--spall-length-mm", "4", "--motor-torque-nm", str(TORQUE_NM)]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("simulate")
    assert cli.main([*RUN, "--out", str(d / "run.nc"), "--plot", str(d / "run.png")]) == 0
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


def test_result_written_to_fallback_when_out_fails_at_the_end(run, tmp_path, monkeypatch, capsys):
    """--out passes its check, then writing it fails after the run (the disk filled): the
    result goes to the temporary directory, stderr says where, and it is the run's result."""
    lost, fallback_dir = tmp_path / "lost.nc", tmp_path / "tmp"
    fallback_dir.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(fallback_dir))
    write = xr.Dataset.to_netcdf

    def disk_full_at(self, path, *args, **kwargs):
        if pathlib.Path(path) == lost:
            raise OSError(errno.ENOSPC, "No space left on device")
        return write(self, path, *args, **kwargs)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", disk_full_at)
    assert cli.main([*RUN, "--out", str(lost)]) == 0
    err = capsys.readouterr().err
    (saved,) = fallback_dir.iterdir()
    assert not lost.exists() and saved.suffix == ".nc"
    assert str(lost) in err and str(saved) in err and "No space left" in err, err
    got, ref = xr.load_dataset(saved, engine="h5netcdf"), xr.load_dataset(run / "run.nc", engine="h5netcdf")
    np.testing.assert_array_equal(got.gearbox_acc_z.values, ref.gearbox_acc_z.values)
