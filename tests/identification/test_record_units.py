"""Units read from a record (netCDF attributes, CSV column suffixes), every CSV column used or
refused, plausibility limits that name the likely unit mistake, and housing labels 1..4."""

import numpy as np
import pytest

from railgear_jax import KMH
from railgear_jax.identification import RecordError, check_record, read_record_csv, record_from_arrays
from railgear_jax.identification import MAX_ACC_RMS, MAX_SPEED, STANDARD_GRAVITY

from _shared import VEHICLE as VEH
from _shared import record as _good

V = 60.0 * KMH
FS = 10_000.0


def _csv(path, names, columns):
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(names), comments="")
    return path


def _speed(values):
    ds = _good()
    ds["speed"].values[:] = values
    return ds


def _si_columns(n_h=2):
    ds = _good(n_h=n_h)
    return ds.time.values, ds.gearbox_acc_z.values, ds.speed.values


def test_csv_units_come_from_the_column_suffix(tmp_path):
    """`_g` is g (9.80665 m/s^2), `_mm_s2` mm/s^2, `_km_h`/`_kmh` km/h, `_ms` ms: converted to SI."""
    t, z, v = _si_columns()
    ref = read_record_csv(_csv(tmp_path / "si.csv", ["time_s", "acc_z_1_m_s2", "acc_z_2_m_s2", "speed_m_s"], [t, z[:, 0], z[:, 1], v]))
    g = STANDARD_GRAVITY
    assert g == 9.80665
    for names, cols in (
        (["time_ms", "acc_z_1_g", "acc_z_2_g", "speed_km_h"], [t * 1e3, z[:, 0] / g, z[:, 1] / g, v / KMH]),
        (["time_s", "acc_z_1_mm_s2", "acc_z_2_mm_s2", "speed_kmh"], [t, z[:, 0] * 1e3, z[:, 1] * 1e3, v / KMH]),
    ):
        rec = read_record_csv(_csv(tmp_path / "u.csv", names, cols))
        np.testing.assert_allclose(rec.gearbox_acc_z.values, ref.gearbox_acc_z.values, rtol=1e-12)
        np.testing.assert_allclose(rec.speed.values, ref.speed.values, rtol=1e-12)
        np.testing.assert_allclose(rec.time.values, ref.time.values, rtol=1e-12, atol=1e-15)
    # the g column is the m/s^2 column divided by g, read back times g
    rec = read_record_csv(_csv(tmp_path / "g.csv", ["time_s", "acc_z_1_g", "speed_m_s"], [t, z[:, 0], v]))
    np.testing.assert_allclose(rec.gearbox_acc_z.values[:, 0], z[:, 0] * g, rtol=1e-12)
    with pytest.raises(RecordError, match=r"'speed_mph': unknown unit suffix '_mph'; allowed for speed: _m_s, _km_h, _kmh"):
        read_record_csv(_csv(tmp_path / "b.csv", ["time_s", "acc_z_1_m_s2", "speed_mph"], [t, z[:, 0], v]))
    with pytest.raises(RecordError, match=r"'acc_z_1_m_s': unknown unit suffix '_m_s'; allowed for acceleration: _m_s2, _mm_s2, _g"):
        read_record_csv(_csv(tmp_path / "b.csv", ["time_s", "acc_z_1_m_s", "speed_m_s"], [t, z[:, 0], v]))


def test_csv_and_netcdf_give_the_same_numbers(tmp_path):
    """The same data in g, km/h and ms: a CSV by its suffixes and a netCDF by its `units`
    attributes check to the same SI arrays as the SI record."""
    t, z, v = _si_columns()
    g = STANDARD_GRAVITY
    ref = check_record(record_from_arrays(t, z, v), VEH, 1)
    csv_rec = read_record_csv(_csv(tmp_path / "r.csv", ["time_ms", "acc_z_1_g", "acc_z_2_g", "speed_km_h"], [t * 1e3, z[:, 0] / g, z[:, 1] / g, v / KMH]))
    ds = record_from_arrays(t * 1e3, z / g, v / KMH)
    ds["gearbox_acc_z"].attrs["units"] = "g"
    ds["speed"].attrs["units"] = "km/h"
    ds["time"].attrs["units"] = "ms"
    ds.to_netcdf(tmp_path / "r.nc")
    import xarray as xr

    nc_rec = xr.open_dataset(tmp_path / "r.nc").load()
    for rec in (check_record(csv_rec, VEH, 1), check_record(nc_rec, VEH, 1)):
        np.testing.assert_allclose(rec.acc, ref.acc, rtol=1e-12)
        np.testing.assert_allclose(rec.speed, ref.speed, rtol=1e-12)
        np.testing.assert_allclose(rec.time, ref.time, rtol=1e-12, atol=1e-15)
        assert abs(rec.sample_rate - ref.sample_rate) < 1e-6 * FS


def test_unknown_column_names_the_nearest_known_one(tmp_path):
    t, z, v = _si_columns()
    with pytest.raises(RecordError, match=r"unknown column 'acc_z_l': did you mean acc_z_1_m_s2\?"):
        read_record_csv(_csv(tmp_path / "a.csv", ["time_s", "acc_z_1_m_s2", "acc_z_l", "speed_m_s"], [t, z[:, 0], z[:, 1], v]))
    # the suggestion in the file's own acceleration unit
    with pytest.raises(RecordError, match=r"unknown column 'acc_z_l_g': did you mean acc_z_1_g\?"):
        read_record_csv(_csv(tmp_path / "a.csv", ["time_s", "acc_z_2_g", "acc_z_l_g", "speed_m_s"], [t, z[:, 0], z[:, 1], v]))
    with pytest.raises(RecordError, match=r"unknown column 'sped_m_s': did you mean speed_m_s\?"):
        read_record_csv(_csv(tmp_path / "a.csv", ["time_s", "acc_z_1_m_s2", "sped_m_s"], [t, z[:, 0], v]))
    # acc_x for only some of the acc_z housings would be dropped: refused
    with pytest.raises(RecordError, match=r"acc_x columns for housings \[1\] but acc_z columns for housings \[1, 2\]"):
        read_record_csv(_csv(tmp_path / "a.csv", ["time_s", "acc_z_1_m_s2", "acc_z_2_m_s2", "acc_x_1_m_s2", "speed_m_s"], [t, z[:, 0], z[:, 1], z[:, 0], v]))


def test_duplicated_column_is_refused(tmp_path):
    t, z, v = _si_columns()
    with pytest.raises(RecordError, match=r"column 'acc_z_1_m_s2' appears 2 times \(columns 2, 3\)"):
        read_record_csv(_csv(tmp_path / "d.csv", ["time_s", "acc_z_1_m_s2", "acc_z_1_m_s2", "speed_m_s"], [t, z[:, 0], z[:, 0], v]))
    with pytest.raises(RecordError, match=r"columns 'speed_m_s' and 'speed_km_h' hold the same channel"):
        read_record_csv(_csv(tmp_path / "d.csv", ["time_s", "acc_z_1_m_s2", "speed_m_s", "speed_km_h"], [t, z[:, 0], v, v / KMH]))
    with pytest.raises(RecordError, match=r"columns 'acc_z_1_m_s2' and 'acc_z_1_g' hold the same channel"):
        read_record_csv(_csv(tmp_path / "d.csv", ["time_s", "acc_z_1_m_s2", "acc_z_1_g", "speed_m_s"], [t, z[:, 0], z[:, 0], v]))


def test_speed_in_kmh_in_a_m_s_column_is_refused_naming_the_unit(tmp_path):
    t, z, v = _si_columns(n_h=1)
    v_kmh = np.full(t.size, 120.0)  # 120 km/h written in a m/s column
    assert v_kmh[0] > MAX_SPEED
    p = _csv(tmp_path / "s.csv", ["time_s", "acc_z_1_m_s2", "speed_m_s"], [t, z[:, 0], v_kmh])
    with pytest.raises(RecordError, match=r"speed reaches 120 m/s \(432 km/h\), above 100 m/s \(360 km/h\): looks like km/h in a m/s channel"):
        check_record(read_record_csv(p), VEH, 1)
    # a metro at 60 km/h in a m/s column (216 km/h) is below MAX_SPEED: told by its mesh line
    ds = _speed(V / KMH)
    with pytest.raises(RecordError, match=r"mesh line is near 840.0 Hz, the mesh frequency at 16.67 m/s, and none is near "
                       r"3023.9 Hz \(60 m/s\): the speed looks like km/h in a m/s channel"):
        check_record(ds, VEH, 1)
    ds["speed"].attrs["units"] = "km/h"
    np.testing.assert_allclose(check_record(ds, VEH, 1).speed, V)
    # the same numbers in a km/h column are a record at 120 km/h
    p = _csv(tmp_path / "s.csv", ["time_s", "acc_z_1_m_s2", "speed_km_h"], [t, z[:, 0], v_kmh])
    np.testing.assert_allclose(read_record_csv(p).speed.values, 120.0 * KMH)


def test_acceleration_in_mm_s2_and_time_in_ms_in_si_channels_are_refused_naming_the_unit():
    ds = _good()
    ds["gearbox_acc_z"].values *= 1e3  # mm/s^2 in a m/s^2 channel
    assert float(ds.gearbox_acc_z.std()) > MAX_ACC_RMS
    with pytest.raises(RecordError, match=r"RMS of .* m/s\^2, above 500 m/s\^2 \(51 g\): looks like mm/s\^2 in a m/s\^2 channel"):
        check_record(ds, VEH, 1)
    ds["gearbox_acc_z"].attrs["units"] = "mm/s^2"
    check_record(ds, VEH, 1)
    ds = _good()
    ds = ds.assign_coords(time=("time", ds.time.values * 1e3, {"units": "s"}))  # ms in a s channel
    with pytest.raises(RecordError, match=r"sample rate 10 Hz is below 200 Hz, implausible for vibration: time looks like ms"):
        check_record(ds, VEH, 1)
    ds = _good()
    ds = ds.assign_coords(time=("time", ds.time.values, {"units": "ms"}))  # s in a ms channel
    with pytest.raises(RecordError, match=r"sample rate 1e\+07 Hz is above .* time looks like s in a ms channel"):
        check_record(ds, VEH, 1)


def test_all_zero_channel_is_refused():
    from railgear_jax.identification import build_problem

    for value in (0.0, 3.5):
        ds = _good(n_h=2)
        ds["gearbox_acc_z"].values[:, 1] = value
        with pytest.raises(RecordError, match=rf"'gearbox_acc_z' of housing 2 is constant \({value:g} m/s\^2 throughout\)"):
            check_record(ds, VEH, 1)
    ds = _good()
    ds["gearbox_acc_x"].values[:] = 0.0
    with pytest.raises(RecordError, match=r"'gearbox_acc_x' of housing 1 is constant"):
        build_problem(ds, VEH)


def test_housing_labels_outside_1_to_4_are_refused(tmp_path):
    from railgear_jax.identification import build_problem
    from railgear_jax.vehicle import N_WHEELSETS

    assert N_WHEELSETS == 4
    z = np.zeros((20, 4))
    with pytest.raises(RecordError, match=r"wheelsets: each housing number must be an integer 1..4 \(paper numbering\), got 0"):
        record_from_arrays(np.arange(20.0), z, 1.0, wheelsets=[0, 1, 2, 3])
    with pytest.raises(RecordError, match=r"wheelsets: each housing number must be an integer 1..4 .*got 5"):
        record_from_arrays(np.arange(20.0), np.zeros((20, 5)), 1.0)
    for bad in (5, 1.5, True):
        with pytest.raises(RecordError, match=r"must be an integer 1..4"):
            record_from_arrays(np.arange(20.0), z[:, :1], 1.0, wheelsets=[bad])
    ds = _good().assign_coords(wheelset=[5])
    with pytest.raises(RecordError, match=r"coordinate 'wheelset': each housing number must be an integer 1..4 .*got 5"):
        check_record(ds, VEH, 1)
    t, zz, v = _si_columns(n_h=1)
    with pytest.raises(RecordError, match=r"column 'acc_z_0_m_s2': the housing number must be an integer 1..4 .*got 0"):
        read_record_csv(_csv(tmp_path / "h.csv", ["time_s", "acc_z_0_m_s2", "speed_m_s"], [t, zz[:, 0], v]))
    for wheelset in (0, 5, 1.5, "1"):
        with pytest.raises(RecordError, match=r"wheelset must be an integer 1..4"):
            check_record(_good(), VEH, wheelset)
    with pytest.raises(RecordError, match=r"housings: each housing number must be an integer 1..4 .*got 0"):
        build_problem(_good(n_h=2), VEH, housings=[0, 1])
    with pytest.raises(RecordError, match=r"housings must be an integer 1..4 .*got 5"):
        build_problem(_good(n_h=2), VEH, housings=5)
    with pytest.raises(RecordError, match=r"housings must be None, 'all' or a list of housing numbers"):
        build_problem(_good(n_h=2), VEH, housings="both")


def test_repeated_housing_label_is_refused(tmp_path):
    from railgear_jax.identification import build_problem

    with pytest.raises(RecordError, match=r"wheelsets names housing 2 more than once \(\[2, 2\]\)"):
        record_from_arrays(np.arange(20.0), np.zeros((20, 2)), 1.0, wheelsets=[2, 2])
    ds = _good(n_h=2).assign_coords(wheelset=[1, 1])
    with pytest.raises(RecordError, match=r"coordinate 'wheelset' names housing 1 more than once"):
        check_record(ds, VEH, 1)
    with pytest.raises(RecordError, match=r"housings names housing 1 more than once"):
        build_problem(_good(n_h=2), VEH, housings=[1, 1])
    t, z, v = _si_columns(n_h=1)
    with pytest.raises(RecordError, match=r"columns 'acc_z_1_m_s2' and 'acc_z_01_m_s2' hold the same channel"):
        read_record_csv(_csv(tmp_path / "r.csv", ["time_s", "acc_z_1_m_s2", "acc_z_01_m_s2", "speed_m_s"], [t, z[:, 0], z[:, 0], v]))


def test_empty_selection_and_empty_batch_are_refused(monkeypatch):
    from railgear_jax.identification import _fit as fit
    from railgear_jax.identification import identify

    def boom(*a, **k):
        raise AssertionError("compiled for an empty selection")

    monkeypatch.setattr(fit, "fit_program", boom)
    with pytest.raises(RecordError, match=r"housings is empty: give at least one housing number"):
        identify(_good(n_h=2), housings=[])
    with pytest.raises(RecordError, match=r"record: an empty batch; give at least one record"):
        identify([])
    with pytest.raises(RecordError, match=r"wheelsets is empty"):
        record_from_arrays(np.arange(20.0), np.zeros((20, 0)), 1.0, wheelsets=[])
    with pytest.raises(RecordError, match=r"acc_z has no housing column"):
        record_from_arrays(np.arange(20.0), np.zeros((20, 0)), 1.0)


def _traction(v0, v1, duration=4.0, hum=None):
    """A traction run from v0 to v1 (m/s, linear): the default vehicle's mesh tone, its phase the
    integrated speed, in 10 % noise; plus a steady tone at `hum` Hz (a track or housing mode)."""
    t = np.arange(int(duration * FS)) / FS
    v = v0 + (v1 - v0) * t / duration
    s = v0 * t + 0.5 * (v1 - v0) * t**2 / duration
    z = np.sin(VEH.gear.gear_teeth * s / float(VEH.wheel_radius)) + 0.1 * np.random.default_rng(1).standard_normal(t.size)
    if hum is not None:
        z = z + 0.3 * np.sin(2 * np.pi * hum * t)
    return t, z, v


def test_a_traction_run_passes_the_units_check_and_one_in_kmh_is_refused():
    """At varying speed the whole record's mesh line is smeared over its speed range (40-60 km/h:
    +-20 %), so the units check looks for it where the speed is steady; a steady tone where the
    line would be were the speed in km/h (here a housing mode) does not make it refuse."""
    v0, v1 = 40.0 * KMH, 60.0 * KMH
    f_mean = VEH.gear.gear_teeth * 0.5 * (v0 + v1) / (2 * np.pi * float(VEH.wheel_radius))
    t, z, v = _traction(v0, v1, hum=f_mean * KMH)
    rec = check_record(record_from_arrays(t, z, v), VEH, 1, varying=True)
    np.testing.assert_allclose(rec.speed, v)
    # the same run with its speed written in km/h in the m/s channel (40-60 "m/s", below MAX_SPEED)
    assert v1 / KMH < MAX_SPEED
    with pytest.raises(RecordError, match=r"the speed looks like km/h in a m/s channel"):
        check_record(record_from_arrays(t, z, v / KMH), VEH, 1, varying=True)
