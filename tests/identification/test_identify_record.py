"""Record construction and validation for `identify`, and the feature statistics (fast).

Bad records must be refused with a RecordError naming the problem before anything
compiles; the CLI turns them into one line on stderr and exit code 2.
"""

import argparse
import json
import math

import numpy as np
import pytest

from railgear_jax import KMH
from railgear_jax.identification import RecordError, check_record, read_record_csv, record_from_arrays
from railgear_jax.identification import _features as F
from railgear_jax.identification import mesh_line

from _shared import VEHICLE as VEH
from _shared import record as _good

V = 60.0 * KMH
FS = 10_000.0




def test_good_record_passes():
    rec = check_record(_good(), VEH, 1)
    assert rec.acc.shape[1] == 1 and abs(rec.sample_rate - FS) < 1e-6


def _without(name):
    return _good().drop_vars(name)


def _units(name, unit):
    ds = _good()
    ds[name].attrs["units"] = unit
    return ds


def _nan():
    ds = _good()
    ds["gearbox_acc_z"].values[100, 0] = np.nan
    return ds


def _nonuniform():
    ds = _good()
    t = ds.time.values.copy()
    t[50:] += 0.3 / FS
    return ds.assign_coords(time=("time", t, {"units": "s"}))


def _speed(values):
    ds = _good()
    ds["speed"].values[:] = values
    return ds


def _speed_ramp():
    ds = _good()
    ds["speed"].values[:] = np.linspace(0.8 * V, 1.2 * V, ds.time.size)
    return ds


BAD = {
    "missing acc_z": (lambda: _without("gearbox_acc_z"), "gearbox_acc_z"),
    "missing speed": (lambda: _without("speed"), "speed"),
    "acc in ft/s^2": (lambda: _units("gearbox_acc_z", "ft/s^2"), "units 'ft/s\\^2'; allowed for acceleration: m/s\\^2, mm/s\\^2, g"),
    "acc no units": (lambda: _units("gearbox_acc_z", None), "units"),
    "speed in mph": (lambda: _units("speed", "mph"), "units 'mph'; allowed for speed: m/s, km/h"),
    "time in min": (lambda: _units("time", "min"), "units 'min'; allowed for time: s, ms"),
    "NaN sample": (_nan, "NaN"),
    "non-uniform time": (_nonuniform, "uniform"),
    "sample rate below 2 f_mesh": (lambda: _good(fs=1500.0), "twice the mesh frequency"),
    "too few revolutions": (lambda: _good(duration=0.1), "revolutions"),
    "zero speed": (lambda: _speed(0.0), "speed must be > 0"),
    "negative speed": (lambda: _speed(-V), "speed must be > 0"),
    "speed not constant": (_speed_ramp, "constant-speed"),
    "not a Dataset": (lambda: {"gearbox_acc_z": np.zeros(10)}, "xarray.Dataset"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_record_is_refused(case):
    make, words = BAD[case]
    with pytest.raises(RecordError, match=words):
        check_record(make(), VEH, 1)


def test_wheelset_not_in_record_and_out_of_range():
    with pytest.raises(RecordError, match="housing 3"):
        check_record(_good(), VEH, 3)
    with pytest.raises(RecordError, match="1..4"):
        check_record(_good(n_h=4), VEH, 5)


def test_record_from_arrays_shapes_refused():
    with pytest.raises(RecordError, match="acc_z"):
        record_from_arrays(np.arange(10.0), np.zeros((9, 1)), 1.0)
    with pytest.raises(RecordError, match="time"):
        record_from_arrays(np.zeros((3, 3)), np.zeros(3), 1.0)


def test_csv_round_trip_and_bad_csv(tmp_path):
    ds = _good(n_h=2)
    p = tmp_path / "rec.csv"
    z = ds.gearbox_acc_z.values
    cols = np.column_stack([ds.time.values, z[:, 0], z[:, 1], ds.speed.values])
    np.savetxt(p, cols, delimiter=",", header="time_s,acc_z_1_m_s2,acc_z_2_m_s2,speed_m_s", comments="")
    back = read_record_csv(p)
    np.testing.assert_allclose(back.gearbox_acc_z.values, z, rtol=1e-12, atol=1e-12)
    assert list(back.wheelset.values) == [1, 2]
    q = tmp_path / "bad.csv"
    q.write_text("time_s,acc_z_1_m_s2\n0,1\n1,2\n")
    with pytest.raises(RecordError, match="speed_m_s"):
        read_record_csv(q)
    q.write_text("time_s,acc_z_1_m_s2,speed_m_s\n0,abc,1\n")
    with pytest.raises(RecordError, match="non-numeric"):
        read_record_csv(q)


def test_mesh_line_recovers_a_known_frequency():
    """Independent truth: a tone of known frequency in noise, read within 3x the Cramer-Rao
    bound, sd(f) = fs / (2 pi) sqrt(24 s^2 / (A^2 N (N^2 - 1))) (Rife & Boorstyn 1974)."""
    n, s = 10_000, 0.5
    t = np.arange(n) / FS
    crb = FS / (2 * math.pi) * math.sqrt(24 * s**2 / (n * (n**2 - 1)))
    for seed, f0 in ((3, 843.217), (4, 611.9)):
        rng = np.random.default_rng(seed)
        x = np.cos(2 * math.pi * f0 * t + 0.4) + s * rng.standard_normal(t.size)
        assert abs(mesh_line(x, FS, f0 * 0.99) - f0) < 3 * crb


def test_rice_moments_match_monte_carlo():
    """E|Z| and Var|Z| of a complex Gaussian against 200,000 samples (independent method)."""
    import jax.numpy as jnp

    rng = np.random.default_rng(5)
    sigma = 0.7
    for A in (0.0, 0.3, 1.0, 4.0):
        z = A + sigma / math.sqrt(2) * (rng.standard_normal(200_000) + 1j * rng.standard_normal(200_000))
        m, v = F.rice_moments(jnp.asarray(A), jnp.asarray(sigma))
        assert abs(float(m) - np.abs(z).mean()) < 5e-3
        assert abs(float(v) - np.abs(z).var()) < 5e-3


def test_tsa_statistics_of_a_synchronous_tone_in_noise():
    """A tone at order 8 of amplitude 0.3 reads 0.3 at order 8; noise sigma_k ~ 2 s / sqrt(N n)."""
    import jax.numpy as jnp

    n_revs = 40
    ang = np.arange(n_revs * 300 + 10) * (2 * math.pi / 300)
    rng = np.random.default_rng(2)
    s = 0.2
    x = 0.3 * np.cos(8 * ang + 1.0) + s * rng.standard_normal(ang.size)
    a, sig = F.tsa_statistics(jnp.asarray(x), jnp.asarray(ang), n_revs, np.array([8, 13]))
    # white noise of variance s^2 at 300 samples/rev, interpolated to 256: per-revolution
    # complex variance of the DFT ~ 4 s^2 / 300 (order of magnitude: 0.7..1.3 of it)
    expect = 2 * s / math.sqrt(300 * n_revs)
    assert abs(float(a[0]) - 0.3) < 4 * float(sig[0])
    assert 0.6 * expect < float(sig[1]) < 1.4 * expect


def test_tsa_line_noise_is_the_tsa_spread_where_the_revolution_scatter_overstates_it():
    """White noise and a tone half-way between orders 10 and 11 (random phase), 200 records:
    the TSA at order 10 is the per-revolution DFTs' mean (the two estimators agree to
    rounding), its real mean square over the records (no line there) is the line estimate's
    mean sigma^2 within 20 %, and at least 5x below the revolution scatter's."""
    import jax.numpy as jnp

    n_revs, per_rev, n_rec = 40, 300, 200
    ang = np.arange(n_revs * per_rev + 10) * (2 * math.pi / per_rev)
    rng = np.random.default_rng(11)
    phase = rng.uniform(0.0, 2 * math.pi, (n_rec, 1))
    x = 0.5 * np.cos(10.5 * ang[None, :] + phase) + 0.2 * rng.standard_normal((n_rec, ang.size))
    orders = np.array([8, 10, 13])
    a_line, s_line = F.tsa_line_statistics(jnp.asarray(x), jnp.asarray(ang), n_revs, orders)
    a_rev, s_rev = F.tsa_statistics(jnp.asarray(x), jnp.asarray(ang), n_revs, orders)
    np.testing.assert_allclose(np.asarray(a_line), np.asarray(a_rev), rtol=1e-9, atol=1e-12)
    real = np.mean(np.asarray(a_line) ** 2, axis=0)
    line = np.mean(np.asarray(s_line) ** 2, axis=0)
    scatter = np.mean(np.asarray(s_rev) ** 2, axis=0)
    assert np.all(np.abs(real / line - 1.0) < 0.2), real / line
    assert np.all(real / scatter < 0.2), real / scatter


def _cli(argv):
    from railgear_jax.cli import _identify

    parser = argparse.ArgumentParser(prog="railgear")
    sub = parser.add_subparsers(dest="command", required=True)
    _identify.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_bad_records_exit_2_before_compiling(tmp_path, capsys, monkeypatch):
    from railgear_jax.identification import _fit as fit

    def boom(*a, **k):
        raise AssertionError("compiled for a bad record")

    monkeypatch.setattr(fit, "fit_program", boom)
    out = tmp_path / "r.json"
    cases = []
    p = tmp_path / "nan.nc"
    _nan().to_netcdf(p)
    cases.append(([str(p)], "NaN"))
    p = tmp_path / "short.nc"
    _good(duration=0.1).to_netcdf(p)
    cases.append(([str(p)], "revolutions"))
    p = tmp_path / "slow.nc"
    _good(fs=1500.0).to_netcdf(p)
    cases.append(([str(p)], "mesh frequency"))
    cases.append(([str(tmp_path / "missing.nc")], "does not exist"))
    p = tmp_path / "junk.nc"
    p.write_text("not a netcdf")
    cases.append(([str(p)], "cannot be read"))
    p = tmp_path / "typo.csv"
    ds = _good()
    cols = np.column_stack([ds.time.values, ds.gearbox_acc_z.values[:, 0], ds.speed.values])
    np.savetxt(p, cols, delimiter=",", header="time_s,acc_z_l,speed_m_s", comments="")
    cases.append(([str(p)], "did you mean acc_z_1_m_s2?"))
    p = tmp_path / "kmh.csv"
    np.savetxt(p, np.column_stack([cols[:, :2], np.full(len(cols), 200.0)]),  # 200 km/h in a m/s column
               delimiter=",", header="time_s,acc_z_1_m_s2,speed_m_s", comments="")
    cases.append(([str(p)], "looks like km/h in a m/s channel"))
    good = tmp_path / "good.nc"
    _good().to_netcdf(good)
    cases.append(([str(good), "--unknowns", "length,colour"], "--unknowns"))
    cases.append(([str(good), "--wheelset", "7"], "--wheelset"))
    cases.append(([str(good), "--track-class", "nosuch"], "--track-class"))
    for argv, words in cases:
        rc = _cli(["identify", *argv, "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2, (argv, err)
        assert words in err and err.count("\n") == 1 and "Traceback" not in err, err
    rc = _cli(["identify", str(good), "--out", str(tmp_path / "nodir" / "r.json")])
    assert rc == 2 and "--out" in capsys.readouterr().err
    assert not out.exists()
    json  # noqa: B018 - the CLI writes JSON only after a successful identification



def test_identify_refuses_bad_options_before_compiling(monkeypatch):
    from railgear_jax.identification import _fit as fit
    from railgear_jax.identification import identify

    def boom(*a, **k):
        raise AssertionError("compiled for a bad option")

    monkeypatch.setattr(fit, "fit_program", boom)
    rec = _good()
    for kwargs, err, words in (
        ({"model_drift": "yes"}, TypeError, "model_drift must be True or False, got 'yes'"),
        ({"profile_points": 3}, ValueError, "profile_points must be an integer >= 5, got 3"),
        ({"starts": (-1e-3,)}, ValueError, "starts must be positive"),
        ({"iterations": 0}, ValueError, "iterations must be an integer >= 1, got 0"),
    ):
        with pytest.raises(err, match=words):
            identify(rec, **kwargs)
