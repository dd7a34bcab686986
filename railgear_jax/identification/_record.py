"""Measured records: construction and validation.

A record is an `xarray.Dataset` as `railgear simulate` writes it:

* `gearbox_acc_z` (time, wheelset), acceleration: vertical housing acceleration of one or
  more housings (the `wheelset` coordinate numbers them 1..N_WHEELSETS, paper numbering);
* `gearbox_acc_x` (time, wheelset), acceleration, optional;
* `speed` (time), speed: the vehicle speed (only a first guess of the shaft speed: the
  wheels creep, so the shaft speed is taken from the record's mesh line);
* `tacho` (time), optional: a once-per-pinion-revolution pulse train (not required);
* `time` coordinate, uniform.

Each channel's `units` attribute names one of `UNITS` (SI factors; `UNIT_SPELLINGS` maps
other spellings); the checks convert to SI. Validation happens here, in numpy, before
anything is compiled; every failure is a `RecordError` (a ValueError) naming the channel,
the value and what is allowed. The plausibility limits (`MAX_SPEED`, `MAX_ACC_RMS`,
`MIN_SAMPLE_RATE`, `MAX_SAMPLE_RATE`) name the likely unit mistake.
"""

from __future__ import annotations

import math

import numpy as np

from .._units import KMH, MM
from ..vehicle._bodies import N_WHEELSETS
from ._spectral_line import LINE_PROMINENCE, line_prominence, steady_stretch

MIN_REVOLUTIONS = 8
"""Fewest whole pinion revolutions a record must hold: the TSA's noise is estimated from
the revolution-to-revolution scatter (n - 1 degrees of freedom per order)."""

STANDARD_GRAVITY = 9.80665
"""m/s^2 in one g (standard gravity, ISO 80000-3), the unit of accelerometer data sheets."""

UNITS = {
    "acceleration": {"m/s^2": 1.0, "mm/s^2": MM, "g": STANDARD_GRAVITY},
    "speed": {"m/s": 1.0, "km/h": KMH},
    "time": {"s": 1.0, "ms": 1e-3},
}
"""The accepted units of each quantity and their SI factors (SI value = value * factor): the one
table both readers use (netCDF `units` attributes, CSV column suffixes `_csv.SUFFIXES`)."""

UNIT_SPELLINGS = {
    "m/s2": "m/s^2", "m s-2": "m/s^2", "m/s**2": "m/s^2", "m.s-2": "m/s^2",
    "mm/s2": "mm/s^2", "mm s-2": "mm/s^2", "mm/s**2": "mm/s^2",
    "m s-1": "m/s", "m.s-1": "m/s", "km h-1": "km/h", "kmh": "km/h", "kph": "km/h",
    "seconds": "s", "second": "s", "sec": "s", "milliseconds": "ms", "millisecond": "ms",
}
"""Other spellings of the units of `UNITS` (CF/UDUNITS forms), whitespace collapsed."""

MAX_SPEED = 100.0
"""m/s (360 km/h): above the service speed of every wheel-rail vehicle (the fastest lines run
at 350 km/h); a faster record most likely holds km/h in a m/s channel (3.6 times larger)."""

MAX_ACC_RMS = 500.0
"""m/s^2 (about 51 g), the largest RMS of a housing acceleration: gearbox accelerometers span
about +-500 g (4900 m/s^2) and a spalled gear's impacts have crest factors of about 10, so a
larger RMS would saturate the sensor; it is also above the largest housing RMS the model reaches
on a valid input (wheels lifting off a rough track, `ACC_RMS_BOUND` in tests/test_property.py).
mm/s^2 in a m/s^2 channel reads 1000 times larger: any housing vibration above 0.5 m/s^2 RMS
then exceeds this limit (docs/identification.md, "Units")."""

MIN_SAMPLE_RATE = 200.0
"""Hz: below twice the mesh frequency of the vehicle at a walking pace (140 Hz at 10 km/h for
`Vehicle()`), useless for vibration; time in ms in a s channel reads a rate 1000 times lower
(a 10 kHz record: 10 Hz)."""

MAX_SAMPLE_RATE = 500.0e3
"""Hz: above every vibration acquisition (typically 10-200 kHz); time in s in a ms channel
reads a rate 1000 times higher (a 1 kHz record: 1 MHz)."""

SPEED_TOLERANCE = 0.05
"""Largest relative speed change, (max - min) / mean, of a record fitted at one constant speed;
a record whose speed changes more is fitted in speed bands (`_bands`)."""

_HOUSINGS = f"integers 1..{N_WHEELSETS} (paper numbering)"
_HOUSING = f"an integer 1..{N_WHEELSETS} (paper numbering)"


class RecordError(ValueError):
    """A record that cannot be identified: the message names the channel and the problem."""


def si_factor(unit, quantity: str, name: str) -> float:
    """The SI factor of `unit` (a `units` attribute) for `quantity` of `UNITS`; channel `name` in errors."""
    table = UNITS[quantity]
    u = None if unit is None else " ".join(str(unit).split())
    u = UNIT_SPELLINGS.get(u, u)
    if u not in table:
        raise RecordError(f"channel {name!r} has units {unit!r}; allowed for {quantity}: {', '.join(table)}")
    return table[u]


def check_label(label, what: str) -> int:
    """One housing / wheelset number: an integer 1..N_WHEELSETS (an integral float is taken)."""
    ok = isinstance(label, (int, np.integer, float, np.floating)) and not isinstance(label, (bool, np.bool_))
    if not ok or not float(label).is_integer() or not 1 <= int(label) <= N_WHEELSETS:
        raise RecordError(f"{what} must be {_HOUSING}, got {label!r}")
    return int(label)


def check_labels(labels, what: str) -> tuple[int, ...]:
    """Housing / wheelset numbers: at least one, each an integer 1..N_WHEELSETS, distinct."""
    items = list(np.asarray(labels, dtype=object).ravel()) if not isinstance(labels, str) else None
    if items is None or np.ndim(labels) != 1:
        raise RecordError(f"{what} must be a list of housing numbers, {_HOUSINGS}; got {labels!r}")
    if not items:
        raise RecordError(f"{what} is empty: give at least one housing number, {_HOUSINGS}")
    out = tuple(check_label(x, f"{what}: each housing number") for x in items)
    twice = sorted({h for h in out if out.count(h) > 1})
    if twice:
        raise RecordError(f"{what} names housing {', '.join(map(str, twice))} more than once ({list(out)}); each housing once")
    return out


def select_housings(housings, wheelset: int, present) -> tuple[int, ...]:
    """The housings a selection names: None (the spalled drive's, `wheelset`), "all" (every
    housing of the record, `present`), one number or a list of distinct numbers, each present."""
    present = [int(w) for w in present]
    if housings is None:
        hs = (check_label(wheelset, "wheelset"),)
    elif isinstance(housings, str):
        if housings != "all":
            raise RecordError(f"housings must be None, 'all' or a list of housing numbers ({_HOUSINGS}), got {housings!r}")
        hs = tuple(present)
    elif np.ndim(housings) == 0:
        hs = (check_label(housings, "housings"),)
    else:
        hs = check_labels(housings, "housings")
    missing = [h for h in hs if h not in present]
    if missing:
        raise RecordError(f"housings: the record holds housings {present}, not {', '.join(map(str, missing))}")
    return hs


def record_from_arrays(time, acc_z, speed, acc_x=None, tacho=None, *, wheelsets=None):
    """Build a record Dataset from arrays (SI units).

    Args:
        time: (n,) s, uniform.
        acc_z: (n,) or (n, H) m/s^2, vertical housing acceleration(s).
        speed: (n,) or scalar, m/s, vehicle speed.
        acc_x: optional, like acc_z.
        tacho: optional (n,) once-per-revolution pulse train.
        wheelsets: the housings' numbers, H distinct integers 1..N_WHEELSETS (default 1..H).
    """
    import xarray as xr

    t = np.asarray(time, dtype=float)
    if t.ndim != 1:
        raise RecordError(f"time must be a 1-D array of seconds, got shape {t.shape}")
    z = np.asarray(acc_z, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    if z.ndim != 2 or z.shape[0] != t.shape[0]:
        raise RecordError(f"acc_z must have shape (n,) or (n, H) with n = len(time) = {t.shape[0]}, got {z.shape}")
    H = z.shape[1]
    if wheelsets is None and H == 0:
        raise RecordError(f"acc_z has no housing column (shape {z.shape}); give at least one")
    ws = check_labels(range(1, H + 1) if wheelsets is None else wheelsets, "wheelsets")
    if len(ws) != H:
        raise RecordError(f"wheelsets must list {H} housing numbers (one per acc_z column), got {list(ws)}")
    v = np.broadcast_to(np.asarray(speed, dtype=float), t.shape)
    data = {
        "gearbox_acc_z": (("time", "wheelset"), z, {"units": "m/s^2"}),
        "speed": (("time",), np.array(v), {"units": "m/s"}),
    }
    if acc_x is not None:
        x = np.asarray(acc_x, dtype=float)
        x = x[:, None] if x.ndim == 1 else x
        if x.shape != z.shape:
            raise RecordError(f"acc_x must have the shape of acc_z {z.shape}, got {x.shape}")
        data["gearbox_acc_x"] = (("time", "wheelset"), x, {"units": "m/s^2"})
    if tacho is not None:
        data["tacho"] = (("time",), np.asarray(tacho, dtype=float), {"units": "1"})
    return xr.Dataset(data, coords={"time": ("time", t, {"units": "s"}), "wheelset": np.array(ws)})


class CheckedRecord:
    """A validated record as numpy arrays in SI units (what `identify` works on)."""

    def __init__(self, time, acc, speed, wheelsets, sample_rate):
        self.time = time  # (n,) s
        self.acc = acc  # (n, H) m/s^2, vertical
        self.speed = speed  # (n,) m/s
        self.wheelsets = wheelsets  # (H,) 1-based
        self.sample_rate = sample_rate  # Hz


def _finite(name, x):
    bad = ~np.isfinite(x)
    if bad.any():
        raise RecordError(f"channel {name!r} has {int(bad.sum())} NaN or infinite samples (first at index {int(np.argmax(bad.ravel()))})")


def acceleration(record, name: str, wheelsets) -> np.ndarray:
    """(n, H) m/s^2: acceleration channel `name` of the housings `wheelsets`, its units converted
    (`UNITS`); refused when not finite, constant (a dead sensor) or above `MAX_ACC_RMS`."""
    var = record[name]
    factor = si_factor(var.attrs.get("units"), "acceleration", name)
    if set(var.dims) == {"time", "wheelset"}:
        a = var.transpose("time", "wheelset").values
    elif var.dims == ("time",):
        a = var.values[:, None]
    else:
        raise RecordError(f"{name} must have dims (time, wheelset) or (time,), got {var.dims}")
    a = np.asarray(a, dtype=float) * factor
    _finite(name, a)
    for j, h in enumerate(wheelsets):
        col = a[:, j]
        if col.size and np.ptp(col) == 0:
            raise RecordError(
                f"channel {name!r} of housing {h} is constant ({col[0]:g} m/s^2 throughout): a dead or "
                "unconnected sensor carries no vibration; leave the channel out"
            )
        rms = float(np.std(col)) if col.size else 0.0
        if rms > MAX_ACC_RMS:
            raise RecordError(
                f"channel {name!r} of housing {h} has an RMS of {rms:.4g} m/s^2, above {MAX_ACC_RMS:g} m/s^2 "
                f"({MAX_ACC_RMS / STANDARD_GRAVITY:.0f} g): looks like mm/s^2 in a m/s^2 channel (CSV: a column "
                "suffix _mm_s2; netCDF: units = 'mm/s^2')"
            )
    return a


def _time(record) -> np.ndarray:
    """The time coordinate in s (units `UNITS['time']`, default s; a decoded timedelta is taken)."""
    tc = record["time"]
    if np.issubdtype(tc.dtype, np.timedelta64):
        return np.asarray(tc.values / np.timedelta64(1, "s"), dtype=float)
    factor = si_factor(tc.attrs.get("units", "s"), "time", "time")
    return np.asarray(tc.values, dtype=float) * factor


def check_record(record, vehicle, wheelset: int, varying: bool = False) -> CheckedRecord:
    """Validate a record Dataset for identification of drive `wheelset` (1..N_WHEELSETS).

    Checks (each a RecordError naming it): the channels exist with units of `UNITS`
    (converted to SI), the `wheelset` coordinate holds distinct housing numbers, no NaN/inf,
    no constant acceleration channel, uniform time, positive speed, the plausibility limits,
    the housing of `wheelset` is present, the sample rate is at least twice the mesh
    frequency, the record holds at least `MIN_REVOLUTIONS` pinion revolutions, and its mesh
    line is not at `KMH` times the speed channel's (km/h in a m/s channel, `LINE_PROMINENCE`;
    at varying speed looked for on `steady_stretch`).
    The speed is constant within `SPEED_TOLERANCE` unless `varying`; a varying record must not
    decelerate (the model's windows run at full traction torque).
    """
    try:
        import xarray as xr
    except ImportError:  # pragma: no cover
        xr = None
    if xr is not None and not isinstance(record, xr.Dataset):
        raise RecordError(f"record must be an xarray.Dataset (see record_from_arrays), got {type(record).__name__}")
    for name in ("gearbox_acc_z", "speed"):
        if name not in record:
            raise RecordError(f"record has no channel {name!r} (channels: {', '.join(map(str, record.data_vars)) or 'none'})")
    if "time" not in record.coords:
        raise RecordError("record has no 'time' coordinate (s)")
    wheelset = check_label(wheelset, "wheelset")
    acc = record["gearbox_acc_z"]
    if "wheelset" in acc.dims:
        ws = np.array(check_labels(record["wheelset"].values, "coordinate 'wheelset'"))
    else:
        ws = np.array([wheelset])
    speed_factor = si_factor(record["speed"].attrs.get("units"), "speed", "speed")
    t = _time(record)
    a = acceleration(record, "gearbox_acc_z", ws)
    if wheelset not in ws:
        raise RecordError(f"the record holds housings {list(ws)}, not housing {wheelset} (wheelset={wheelset})")
    v = np.asarray(record["speed"].values, dtype=float) * speed_factor
    if t.ndim != 1 or t.size < 16:
        raise RecordError(f"time must be 1-D with at least 16 samples, got shape {t.shape}")
    _finite("time", t)
    _finite("speed", v)
    dt = np.diff(t)
    if not (dt > 0).all():
        raise RecordError("time must increase strictly")
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean() + 1e-12:
        raise RecordError(f"time is not uniform: steps range {dt.min():.6g}..{dt.max():.6g} s (resample the record first)")
    fs = 1.0 / dt.mean()
    if fs < MIN_SAMPLE_RATE:
        raise RecordError(
            f"sample rate {fs:.6g} Hz is below {MIN_SAMPLE_RATE:g} Hz, implausible for vibration: time looks like ms "
            "in a s channel (CSV: a column time_ms; netCDF: units = 'ms')"
        )
    if fs > MAX_SAMPLE_RATE:
        raise RecordError(
            f"sample rate {fs:.6g} Hz is above {MAX_SAMPLE_RATE:g} Hz, implausible for vibration: time looks like s "
            "in a ms channel (CSV: a column time_s; netCDF: units = 's')"
        )
    if not (v > 0).all():
        raise RecordError(f"speed must be > 0 m/s throughout, got a minimum of {v.min():.6g} m/s")
    if v.max() > MAX_SPEED:
        raise RecordError(
            f"speed reaches {v.max():.6g} m/s ({v.max() / KMH:.0f} km/h), above {MAX_SPEED:g} m/s "
            f"({MAX_SPEED / KMH:.0f} km/h): looks like km/h in a m/s channel (CSV: a column speed_km_h; "
            "netCDF: units = 'km/h')"
        )
    r_w = float(np.min(np.asarray(vehicle.wheel_radius)))
    v_max = float(v.max())
    f_mesh = vehicle.gear.gear_teeth * v_max / (2 * math.pi * r_w)
    if fs < 2 * f_mesh:
        raise RecordError(
            f"sample rate {fs:.6g} Hz is below twice the mesh frequency ({f_mesh:.1f} Hz at {v_max / KMH:.1f} km/h); "
            f"at least {2 * f_mesh:.0f} Hz is needed"
        )
    revs = float(np.mean(v)) * (t[-1] - t[0]) * vehicle.ratio / (2 * math.pi * r_w)
    if revs < MIN_REVOLUTIONS:
        raise RecordError(
            f"the record holds {revs:.1f} pinion revolutions ({t[-1] - t[0]:.4g} s at {np.mean(v) / KMH:.1f} km/h); "
            f"at least {MIN_REVOLUTIONS} are needed"
        )
    rel = (v.max() - v.min()) / v.mean()
    if rel > SPEED_TOLERANCE and not varying:
        raise RecordError(
            f"speed varies by {100 * rel:.1f} % over the record; this step needs a constant-speed record "
            f"(within {100 * SPEED_TOLERANCE:g} %): `identify` fits a record at varying speed in speed bands"
        )
    if rel > SPEED_TOLERANCE and np.polyfit(t - t[0], v, 1)[0] < 0:
        raise RecordError(
            f"speed falls from {v[0] / KMH:.1f} to {v[-1] / KMH:.1f} km/h over the record: the model's windows run at full "
            "traction torque; a decelerating (coasting or braking) record is not supported"
        )
    # the units check looks for a sharp mesh line: at varying speed the whole record's line is
    # smeared over the speed range, so it is looked for where the speed is steady
    steady = steady_stretch(v) if rel > SPEED_TOLERANCE else slice(None)
    f_guess = vehicle.gear.gear_teeth * float(np.mean(v[steady])) / (2 * math.pi * r_w)
    x = a[steady, list(ws).index(wheelset)]
    if line_prominence(x, fs, f_guess) < LINE_PROMINENCE <= line_prominence(x, fs, f_guess * KMH):
        raise RecordError(
            f"the record's mesh line is near {f_guess * KMH:.1f} Hz, the mesh frequency at {np.mean(v) * KMH:.4g} m/s, "
            f"and none is near {f_guess:.1f} Hz ({np.mean(v):.4g} m/s): the speed looks like km/h in a m/s channel "
            "(CSV: a column speed_km_h; netCDF: units = 'km/h')"
        )
    return CheckedRecord(time=t, acc=a, speed=v, wheelsets=ws, sample_rate=fs)
