"""`railgear reproduce --quick` end to end: the files, and the numbers in summary.json and the
figure data recomputed independently (numpy, scipy) from the stored signals.

One quick run (about 1-1.5 minutes on a 2-core CPU) is shared by all tests of this module.
"""

import dataclasses
import json
import shutil
import tempfile

import numpy as np
import pytest
import scipy.signal
import xarray as xr
from _disk_full import fill_disk_after

from railgear_jax import cli
from railgear_jax.study.reproduce import FIGURES, QUICK, SIMULATION_FILES, TVMS_FILES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert cli.main(["reproduce", "--quick", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def summary(study):
    # strict JSON: no NaN/Infinity literals
    return json.loads((study / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


@pytest.fixture(scope="module")
def signals(study):
    return xr.load_dataset(study / "signals.nc", engine="h5netcdf")


def _cf(x):
    return np.max(np.abs(x), axis=-1) / np.sqrt(np.mean(x**2, axis=-1))


def _kurt(x):
    d = x - x.mean(axis=-1, keepdims=True)
    return np.mean(d**4, axis=-1) / np.mean(d**2, axis=-1) ** 2


def _indicators(x):
    return {
        "rms": np.sqrt(np.mean(x**2, axis=-1)),
        "kurtosis": _kurt(x),
        "crest_factor": _cf(x),
        "variance": np.var(x, axis=-1),
    }


def test_every_figure_is_a_png_with_its_data_beside_it(study, summary):
    for name in TVMS_FILES:
        assert (study / name).stat().st_size > 0
    for fig, png in FIGURES.items():
        p = study / png
        assert p.read_bytes()[:8] == PNG_MAGIC, png
        data = [p.with_suffix(s) for s in (".csv", ".nc") if p.with_suffix(s).exists()]
        assert data, f"no data beside {png}"
        assert summary["figures"][fig] == png
    for png in ("fig4_length.png", "fig5_width.png", "fig6_depth.png"):
        assert (study / png).read_bytes()[:8] == PNG_MAGIC


def test_simulations_succeeded_and_cover_the_quick_run(summary, signals):
    assert np.all(signals.status.values == 0)
    assert list(signals.spall_length_mm.values) == list(QUICK.lengths_mm)
    assert list(signals.track.values) == ["smooth", "irregular"]
    fs = summary["sample_rate_hz"]
    assert signals.sizes["time"] == round(QUICK.duration * fs) + 1
    v = signals.speed.values * 3.6
    # stable period at the start speed, then full traction accelerates the vehicle
    i_stable = int(0.9 * QUICK.stable_time * fs)
    assert np.allclose(v[..., :i_stable], QUICK.start_speed_kmh, atol=0.05)
    assert np.all(v[..., -1] > QUICK.start_speed_kmh + 2.0)
    assert np.allclose(summary["final_speed_kmh"], v[..., -1])
    # the smooth-track cases really ran on a level rail and the irregular ones did not
    z_smooth, z_rough = signals.acc_z.values[0], signals.acc_z.values[1]
    assert not np.allclose(z_smooth, z_rough)


def test_last_record_indicators_match_an_independent_recomputation(summary, signals):
    fs = summary["sample_rate_hz"]
    m = round(summary["last_record"]["seconds"] * fs)
    for direction, var in (("vertical", "acc_z"), ("longitudinal", "acc_x")):
        for ti, track in enumerate(("smooth", "irregular")):
            x = signals[var].values[ti, :, -m:]
            ref = _indicators(x)
            got = summary["last_record"][direction][track]
            for k, v in ref.items():
                np.testing.assert_allclose(got["values"][k], v, rtol=1e-9, err_msg=f"{direction} {track} {k}")
                # eq. (30) against the healthy case
                np.testing.assert_allclose(got["relative_change_percent"][k], 100 * (v - v[0]) / v[0], rtol=1e-7, atol=1e-9)


def test_fig8_csv_holds_the_summary_numbers(study, summary):
    rows = np.genfromtxt(study / "fig8_vertical_indicators.csv", delimiter=",", names=True, dtype=None, encoding=None)
    smooth = rows[rows["track"] == "smooth"]
    np.testing.assert_allclose(smooth["spall_length_mm"], QUICK.lengths_mm)
    np.testing.assert_allclose(smooth["crest_factor"], summary["last_record"]["vertical"]["smooth"]["values"]["crest_factor"], rtol=1e-8)


def test_windowed_crest_factor_matches_the_signal(study, summary, signals):
    """Fig. 9's CSV: windows of window_s aligned to the end of the run, CF of each."""
    fs = summary["sample_rate_hz"]
    L = round(QUICK.window_s * fs)
    z = signals.acc_z.values
    n_t = z.shape[-1]
    n_w = (n_t - round(QUICK.skip_s * fs)) // L
    rows = np.genfromtxt(study / "fig9_cf_vertical_run.csv", delimiter=",", names=True, dtype=None, encoding=None)
    for ti, track in enumerate(("smooth", "irregular")):
        for li, length in enumerate(QUICK.lengths_mm):
            sel = rows[(rows["track"] == track) & (rows["spall_length_mm"] == length)]
            assert sel.size == n_w
            for j in range(n_w):
                start = n_t - (n_w - j) * L
                seg = z[ti, li, start : start + L]
                assert sel["crest_factor"][j] == pytest.approx(_cf(seg), rel=1e-8)
                assert sel["window_centre_s"][j] == pytest.approx((start + (L - 1) / 2) / fs, abs=1e-9)


def test_filtered_indicators_match_scipy(study, summary, signals):
    """Fig. 14: 4th-order 350 Hz Butterworth high-pass, zero phase (scipy.signal.sosfiltfilt)."""
    fs = summary["sample_rate_hz"]
    sos = scipy.signal.butter(4, 350.0, btype="highpass", fs=fs, output="sos")
    zf = scipy.signal.sosfiltfilt(sos, signals.acc_z.values[1], axis=-1)
    L = round(QUICK.window_s * fs)
    n_t = zf.shape[-1]
    n_w = (n_t - round(QUICK.skip_s * fs)) // L
    rows = np.genfromtxt(study / "fig14_filtered_indicators.csv", delimiter=",", names=True, dtype=None, encoding=None)
    for li, length in enumerate(QUICK.lengths_mm):
        sel = rows[rows["spall_length_mm"] == length]
        segs = np.stack([zf[li, n_t - (n_w - j) * L : n_t - (n_w - j - 1) * L] for j in range(n_w)])
        ref = _indicators(segs)
        for k in ("rms", "kurtosis", "crest_factor", "variance"):
            np.testing.assert_allclose(sel[f"highpass_{k}"], ref[k], rtol=1e-6, err_msg=k)
    # Fig. 13's filtered trace is the same filter on the same signal
    h = xr.load_dataset(study / "fig13_time_histories.nc", engine="h5netcdf")
    i = QUICK.lengths_mm.index(QUICK.fig13_length_mm)
    np.testing.assert_allclose(h.highpass_irregular.values, zf[i], atol=1e-6 * np.abs(zf[i]).max())
    np.testing.assert_array_equal(h.raw_smooth.values, signals.acc_z.values[0, i])


def test_spectrogram_data_is_the_hann_stft_of_the_signal(study, summary, signals):
    fs = summary["sample_rate_hz"]
    sp = xr.load_dataset(study / "fig12_spectrograms.nc", engine="h5netcdf")
    L = round(QUICK.stft_window_s * fs)
    H = round(QUICK.stft_hop_s * fs)
    z = signals.acc_z.values[0, -1]  # smooth track, largest spall
    j = sp.sizes["frame_time"] // 2
    frame = z[j * H : j * H + L] * scipy.signal.get_window("hann", L)
    amp = np.abs(np.fft.rfft(frame)) / np.sum(scipy.signal.get_window("hann", L))
    amp[1:-1] *= 2
    np.testing.assert_allclose(sp.amplitude.values[-1, j], amp, rtol=1e-8, atol=1e-12)
    assert sp.frame_time.values[j] == pytest.approx((j * H + L / 2) / fs)


def test_tvms_numbers_are_those_of_the_tvms_study(study, summary):
    table = json.loads((study / "tvms_loss_table.json").read_text())
    assert summary["tvms"] == table
    # the paper's Fig. 4 finding, from the stored curves: the loss deepens with spall length
    fig4 = [r["max_loss_N_per_m"] for r in table if r["study"] == "fig4_length"]
    assert np.all(np.diff(fig4) > 0)


def test_second_run_reuses_the_finished_stages(study, capsys):
    before = (study / "signals.nc").stat().st_mtime_ns
    assert cli.main(["reproduce", "--quick", "--out", str(study)]) == 0
    err = capsys.readouterr().err
    assert "stage 1/3 tvms (Figs. 4-6): already done" in err
    assert "stage 2/3 simulation: already done" in err
    assert (study / "signals.nc").stat().st_mtime_ns == before
    assert json.loads((study / "summary.json").read_text())["timings_s"]["simulation_s"] < 30.0


def test_reproduce_results_go_to_fallback_when_out_fails_midway(study, tmp_path, monkeypatch, capsys):
    """A resumed run (stages 1-2 reused from --out) whose disk fills after Fig. 8 and its CSV:
    Fig. 9 onwards and summary.json are in one fresh temporary folder, the bytes a normal
    write gives; stderr and the last line name it; nothing half-written stays in --out."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    out.mkdir()
    tmp.mkdir()
    for name in ("stages.json", *TVMS_FILES, *SIMULATION_FILES):
        shutil.copy2(study / name, out / name)
    kept = sorted(p.name for p in out.iterdir())
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    capsys.readouterr()
    fill_disk_after(monkeypatch, out, 2)
    assert cli.main(["reproduce", "--quick", "--out", str(out)]) == 0
    monkeypatch.undo()
    captured = capsys.readouterr()
    assert "stage 1/3 tvms (Figs. 4-6): already done" in captured.err
    assert "stage 2/3 simulation: already done" in captured.err
    (fallback,) = tmp.iterdir()
    assert fallback.name.startswith("railgear-reproduce-")
    fig8 = [FIGURES["fig8"], FIGURES["fig8"].replace(".png", ".csv")]
    assert sorted(p.name for p in out.iterdir()) == sorted(kept + fig8)
    moved = sorted(p.name for p in fallback.iterdir())
    assert "summary.json" in moved
    for png in list(FIGURES.values())[1:]:
        assert png in moved
    for name in moved:
        if name != "summary.json":
            assert (fallback / name).read_bytes() == (study / name).read_bytes(), name
    s = json.loads((fallback / "summary.json").read_text())
    assert s["tvms"] == json.loads((study / "tvms_loss_table.json").read_text())
    assert s["headline"] == json.loads((study / "summary.json").read_text())["headline"]
    (warning,) = [line for line in captured.err.splitlines() if "warning" in line]
    assert str(out / FIGURES["fig9"]) in warning and "No space left" in warning and str(fallback) in warning
    last = captured.out.splitlines()[-1]
    assert f"to {fallback}/" in last and f"{out}/" in last, last


def test_quick_run_is_at_speeds_where_the_mesh_clears_the_highpass(summary, signals):
    """f_m = z_g v / (2 pi r_w) (133 teeth, r_w = 0.42 m) above 1.25 x 350 Hz over the whole run."""
    f_mesh = 133 * signals.speed.values / (2 * np.pi * 0.42)
    assert f_mesh.min() > 1.25 * 350.0
    assert all(summary["windows"]["mesh_above_cutoff"])


def test_quick_run_states_the_papers_fig8_finding(summary, signals):
    """Paper, Fig. 8: at 20 mm the crest factor rises by about 8 %, RMS, kurtosis and variance by
    less than 1 % (last record, smooth track, vertical), recomputed from the signal; the printed
    verdicts are the findings registry's."""
    fs = summary["sample_rate_hz"]
    m = round(summary["last_record"]["seconds"] * fs)
    x = signals.acc_z.values[0, :, -m:]  # smooth track: healthy, 10 mm, 20 mm
    ref = _indicators(x)
    change = {k: 100 * (v[-1] - v[0]) / v[0] for k, v in ref.items()}
    assert change["crest_factor"] > 2.0, change
    for k in ("rms", "kurtosis", "variance"):
        assert abs(change[k]) < 1.0, (k, change)
    # monotonic in spall length, as the paper finds for all four
    assert np.all(np.diff(ref["crest_factor"]) > 0)
    # the printed lines give these numbers, and their verdicts are the findings registry's
    # predicates of them: the paper's "about +8 %" is 6-10 %, "below 1 %" is below 1 %
    lines, findings = summary["headline"], summary["findings"]
    assert f"crest factor {change['crest_factor']:+.3f} %" in lines[0]
    cf_holds = bool(abs(change["crest_factor"] - 8.0) <= 0.25 * 8.0)
    others_holds = bool(max(abs(change[k]) for k in ("rms", "kurtosis", "variance")) < 1.0)
    assert findings["cf_change_20mm"]["value"] == pytest.approx(change["crest_factor"], rel=1e-9)
    assert findings["cf_change_20mm"]["holds"] is cf_holds
    assert findings["others_below_1pct"]["holds"] is others_holds
    assert "about +8 % at 20 mm" in lines[1] and ("NOT reproduced" in lines[1]) is not cf_holds
    assert "less than 1 %" in lines[2] and ("NOT reproduced" in lines[2]) is not others_holds
    # the quick form spans 69-74 km/h: the speed trends of the full run are not measured
    v = signals.speed.values[0, 0]
    assert v.max() / v.min() < 2.0
    for key in ("cf_speed_slope", "longitudinal_cf_oscillates_more", "highpass_loses_speed_dependence"):
        assert findings[key]["holds"] is None and findings[key]["value"] is None
    # the last line counts every finding's verdict
    counts = [sum(f["holds"] is h for f in findings.values()) for h in (True, False, None)]
    assert lines[3].startswith(f"all {len(findings)} findings: {counts[0]} reproduced, {counts[1]} NOT reproduced, {counts[2]} not measurable")


TINY = dataclasses.replace(
    QUICK, lengths_mm=(0.0, 20.0), stable_time=0.1, traction_time=0.1, last_s=0.1, window_s=0.05, skip_s=0.05,
    stft_window_s=0.02, stft_hop_s=0.01,
)


@pytest.mark.slow
def test_reproduce_studies_the_vehicle_it_is_given(tmp_path, summary):
    """A wider face (0.07 -> 0.10 m, by a vehicle spec): the same 4-20 mm spalls remove a smaller
    fraction of the contact line, so the TVMS stage's relative losses fall; the simulation is
    redone for the new vehicle (its fingerprint differs)."""
    from railgear_jax.study.reproduce import reproduce, vehicle_from_spec

    spec = tmp_path / "wide.toml"
    spec.write_text("[gear]\nface_width = 0.10\n")
    vehicle = vehicle_from_spec(spec)
    s = reproduce(tmp_path / "wide", TINY, vehicle=vehicle, progress=False)
    wide = {(r["study"], r["length_mm"]): r["max_loss_percent"] for r in s["tvms"] if r["study"] == "fig4_length"}
    default = {(r["study"], r["length_mm"]): r["max_loss_percent"] for r in summary["tvms"] if r["study"] == "fig4_length"}
    assert wide.keys() == default.keys()
    assert all(wide[k] < default[k] for k in wide), (wide, default)
    assert s["vehicle_fingerprint"] != summary["vehicle_fingerprint"]
    assert all(st == 0 for row in s["status"] for st in row)
