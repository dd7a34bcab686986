"""`railgear tvms`: the study's files and the one-case JSON carry the physics, not just bytes."""

import csv
import errno
import json
import pathlib
import tempfile

import numpy as np
import pytest
import xarray as xr

import railgear_jax as rg
from railgear_jax.cli import main


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tvms")
    assert main(["tvms", "--out", str(out), "--points-per-mesh", "32"]) == 0
    return out


def test_study_writes_figures_data_and_a_table_with_the_paper_trends(study_dir):
    for name in ("fig4_length.png", "fig5_width.png", "fig6_depth.png"):
        assert (study_dir / name).stat().st_size > 10_000
    rows = list(csv.DictReader(open(study_dir / "tvms_loss_table.csv")))
    by = {s: [r for r in rows if r["study"] == s] for s in ("fig4_length", "fig5_width", "fig6_depth")}
    loss = {s: np.array([float(r["max_loss_percent"]) for r in v]) for s, v in by.items()}
    extent = {s: np.array([float(r["loss_extent_deg"]) for r in v]) for s, v in by.items()}
    assert np.all(np.diff(loss["fig4_length"]) > 0) and np.all(np.diff(loss["fig6_depth"]) > 0)
    assert np.all(np.diff(extent["fig5_width"]) > 0)
    # Length and depth change the amplitude, not the range of the loss (paper, Sec. 4.1).
    assert np.ptp(extent["fig6_depth"]) < 0.05 * extent["fig6_depth"].mean()
    ds = xr.open_dataset(study_dir / "tvms_study.nc", engine="h5netcdf")
    assert ds["stiffness_fig4_length"].shape == (5, 22 * 32)
    # The stored curves are the model's: the 20 mm case against a direct evaluation.
    direct = rg.mesh_stiffness(rg.GearPair(), ds["pinion_angle"].values, rg.Spall(20e-3, 4e-3, 4e-3))
    np.testing.assert_allclose(ds["stiffness_fig4_length"].values[4], np.asarray(direct), rtol=1e-12)


ONE_CASE = ["tvms", "--spall-length-mm", "12", "--spall-width-mm", "3", "--spall-depth-mm", "2", "--points-per-mesh", "32"]


def test_one_case_json(tmp_path):
    path = tmp_path / "case.json"
    assert main([*ONE_CASE, "--json", str(path)]) == 0
    res = json.loads(path.read_text())
    k = np.array(res["stiffness"])
    kh = np.array(res["healthy_stiffness"])
    assert res["mean"] == pytest.approx(k.mean(), rel=1e-12)
    assert res["max_loss"] == pytest.approx((kh - k).max(), rel=1e-12)
    assert res["healthy_mean"] > res["mean"]
    assert len(res["pinion_angle"]) == 22 * 32


@pytest.mark.parametrize("tooth", [0, 100])
def test_one_case_json_for_a_gear_tooth(tmp_path, tooth):
    # The gear spall repeats once per gear revolution (133 mesh periods); the spalled gear
    # tooth meets the pinion at mesh cycles m with m mod 133 = tooth.
    path = tmp_path / "gear.json"
    assert main(["tvms", "--spall-length-mm", "20", "--on", "gear", "--tooth", str(tooth),
                 "--json", str(path), "--points-per-mesh", "16"]) == 0
    res = json.loads(path.read_text())
    k, kh = np.array(res["stiffness"]), np.array(res["healthy_stiffness"])
    assert k.size == kh.size == 133 * 16
    healthy = np.asarray(rg.stiffness_table(rg.GearPair(), None, points_per_mesh=16).values[:16])
    np.testing.assert_array_equal(kh, np.tile(healthy, 133))
    lost = np.nonzero(kh - k > 1e-9 * kh.max())[0] // 16  # mesh cycles with a loss
    assert lost.min() == tooth and lost.max() <= tooth + 1
    assert res["max_loss"] > 0.01 * kh.max()
    assert res["spall_mm"]["width"] == res["spall_mm"]["depth"] == rg.gear.DEFAULT_SPALL_SIZE * 1e3


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--spall-length-mm", "80"], "face width"),
        (["--spall-length-mm", "5", "--spall-depth-mm", "-1"], "depth"),
        (["--spall-length-mm", "5"], "--json"),
        (["--spall-length-mm", "nan"], "length"),
        (["--spall-length-mm", "5", "--points-per-mesh", "1"], "points-per-mesh"),
        (["--spall-length-mm", "5", "--tooth", "133", "--on", "gear"], "--tooth"),
    ],
)
def test_bad_cli_input_is_a_clear_message(tmp_path, capsys, argv, match):
    if "--json" not in argv and match != "--json":
        argv = argv + ["--json", str(tmp_path / "x.json")]
    assert main(["tvms", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err and "Traceback" not in err


def test_summary_written_to_fallback_when_json_fails_at_the_end(tmp_path, monkeypatch, capsys):
    """--json passes its check, then writing it fails after the computation: the summary goes
    to the temporary directory, stderr says where, and it is the one case's summary."""
    lost, fallback_dir = tmp_path / "lost.json", tmp_path / "tmp"
    fallback_dir.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(fallback_dir))
    write_text = pathlib.Path.write_text

    def disk_full_at(self, *args, **kwargs):
        if self == lost:
            raise OSError(errno.ENOSPC, "No space left on device")
        return write_text(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "write_text", disk_full_at)
    assert main([*ONE_CASE, "--json", str(lost)]) == 0
    err = capsys.readouterr().err
    (saved,) = fallback_dir.iterdir()
    assert not lost.exists() and saved.suffix == ".json"
    assert str(lost) in err and str(saved) in err, err
    res = json.loads(saved.read_text())
    assert res["spall_mm"]["length"] == 12.0 and res["healthy_mean"] > res["mean"]
