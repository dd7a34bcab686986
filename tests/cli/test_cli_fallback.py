"""A long command whose output folder fails during the run (the disk fills after the check at
the start) keeps its results: that file and all after it go to one fresh folder in the
system's temporary directory, with the content a normal write gives, and stderr names it."""

import tempfile

import pytest
from _disk_full import fill_disk_after

from railgear_jax.cli import main

TVMS = ["tvms", "--points-per-mesh", "32"]


@pytest.fixture(scope="module")
def normal_tvms(tmp_path_factory):
    out = tmp_path_factory.mktemp("tvms-normal")
    assert main([*TVMS, "--out", str(out)]) == 0
    return out


def test_tvms_study_results_go_to_fallback_when_out_fails(normal_tvms, tmp_path, monkeypatch, capsys):
    """The third file fails: it and the three after it are in the fallback folder, the same
    bytes as a normal run's; no half-written file is left in --out."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir()
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    capsys.readouterr()
    before = fill_disk_after(monkeypatch, out, 2)  # tvms_study.nc and fig4_length.png
    assert main([*TVMS, "--out", str(out)]) == 0
    monkeypatch.undo()
    err = capsys.readouterr().err
    (fallback,) = tmp.iterdir()
    assert fallback.name.startswith("railgear-tvms-") and fallback.is_dir()
    assert sorted(p.name for p in out.iterdir()) == sorted(before) == ["fig4_length.png", "tvms_study.nc"]
    rest = ["fig5_width.png", "fig6_depth.png", "tvms_loss_table.csv", "tvms_loss_table.json"]
    assert sorted(p.name for p in fallback.iterdir()) == rest
    for name in rest:
        assert (fallback / name).read_bytes() == (normal_tvms / name).read_bytes(), name
    # one warning names the file that failed, why, and the folder that holds the rest
    (warning,) = [line for line in err.splitlines() if "warning" in line]
    assert str(out / "fig5_width.png") in warning and "No space left" in warning and str(fallback) in warning
    # the last line names the folder actually used, and where the first files stayed
    assert err.splitlines()[-1].startswith("wrote ") and f"to {fallback}/" in err.splitlines()[-1] and f"{out}/" in err.splitlines()[-1]
