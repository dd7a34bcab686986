"""Measured records: construction, validation and the tacho-less shaft angle.

A record is an `xarray.Dataset` as `railgear simulate` writes it:

* `gearbox_acc_z` (time, wheelset), m/s^2: vertical housing acceleration of one or more
  housings (the `wheelset` coordinate numbers them 1..4, paper numbering);
* `gearbox_acc_x` (time, wheelset), m/s^2, optional;
* `speed` (time), m/s: the vehicle speed (only a first guess of the shaft speed: the
  wheels creep, so the shaft speed is taken from the record's mesh line);
* `tacho` (time), optional: a once-per-pinion-revolution pulse train (not required);
* `time` coordinate, s, uniform.

Validation happens here, in numpy, before anything is compiled; every failure is a
`RecordError` (a ValueError) naming the channel, the value and what is allowed.
"""

from __future__ import annotations

import math

import numpy as np

from .._units import KMH

MIN_REVOLUTIONS = 8
"""Fewest whole pinion revolutions a record must hold: the TSA's noise is estimated from
the revolution-to-revolution scatter (n - 1 degrees of freedom per order)."""

ACC_UNITS = ("m/s^2", "m/s2", "m s-2", "m/s**2")
SPEED_UNITS = ("m/s", "m s-1")

CSV_COLUMNS = {
    "time_s": "time, s (uniform)",
    "acc_z_<w>_m_s2": "vertical housing acceleration of housing w (1..4), m/s^2 (at least one)",
    "acc_x_<w>_m_s2": "longitudinal housing acceleration of housing w, m/s^2 (optional)",
    "speed_m_s": "vehicle speed, m/s",
    "tacho": "once-per-revolution pulse (optional)",
}
"""Columns of a record CSV (header row required; `#` lines are comments)."""


class RecordError(ValueError):
    """A record that cannot be identified: the message names the channel and the problem."""


def record_from_arrays(time, acc_z, speed, acc_x=None, tacho=None, *, wheelsets=None):
    """Build a record Dataset from arrays (SI units).

    Args:
        time: (n,) s, uniform.
        acc_z: (n,) or (n, H) m/s^2, vertical housing acceleration(s).
        speed: (n,) or scalar, m/s, vehicle speed.
        acc_x: optional, like acc_z.
        tacho: optional (n,) once-per-revolution pulse train.
        wheelsets: the housings' numbers 1..4 (default 1..H).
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
    ws = np.arange(1, H + 1) if wheelsets is None else np.asarray(wheelsets, dtype=int)
    if ws.shape != (H,):
        raise RecordError(f"wheelsets must list {H} housing numbers, got {list(ws)}")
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
    return xr.Dataset(data, coords={"time": ("time", t, {"units": "s"}), "wheelset": ws})


def read_record_csv(path):
    """Read a record CSV (columns `CSV_COLUMNS`) into a record Dataset."""
    import csv

    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.lstrip().startswith("#")) if r]
    if len(rows) < 2:
        raise RecordError(f"{path}: a header row and data rows are required")
    head = [h.strip() for h in rows[0]]
    try:
        arr = np.array([[float(c) for c in r] for r in rows[1:]])
    except ValueError as e:
        raise RecordError(f"{path}: non-numeric value ({e})") from None
    if arr.shape[1] != len(head):
        raise RecordError(f"{path}: {arr.shape[1]} columns per row but {len(head)} names in the header")
    col = {h: arr[:, i] for i, h in enumerate(head)}
    for need in ("time_s", "speed_m_s"):
        if need not in col:
            raise RecordError(f"{path}: missing column {need!r} (columns: {', '.join(CSV_COLUMNS)})")
    zs = sorted((int(h.split("_")[2]), h) for h in head if h.startswith("acc_z_") and h.split("_")[2].isdigit())
    if not zs:
        raise RecordError(f"{path}: missing column 'acc_z_<w>_m_s2' (vertical housing acceleration, w = 1..4)")
    ws = [w for w, _ in zs]
    z = np.stack([col[h] for _, h in zs], axis=1)
    xs = [f"acc_x_{w}_m_s2" for w in ws]
    x = np.stack([col[h] for h in xs], axis=1) if all(h in col for h in xs) else None
    return record_from_arrays(col["time_s"], z, col["speed_m_s"], x, col.get("tacho"), wheelsets=ws)


class CheckedRecord:
    """A validated record as numpy arrays (what `identify` works on)."""

    def __init__(self, time, acc, speed, wheelsets, sample_rate):
        self.time = time  # (n,) s
        self.acc = acc  # (n, H) m/s^2, vertical
        self.speed = speed  # (n,) m/s
        self.wheelsets = wheelsets  # (H,) 1-based
        self.sample_rate = sample_rate  # Hz


def _units(var, allowed, name):
    u = var.attrs.get("units")
    if u is None or str(u).replace(" ", "") not in allowed:
        raise RecordError(f"channel {name!r} has units {u!r}; allowed: {', '.join(allowed)}")


def check_record(record, vehicle, wheelset: int) -> CheckedRecord:
    """Validate a record Dataset for identification of drive `wheelset` (1..4).

    Checks (each a RecordError naming it): the channels exist with SI units, no NaN/inf,
    uniform time, positive speed, the housing of `wheelset` is present, the sample rate
    is at least twice the mesh frequency, and the record holds at least
    `MIN_REVOLUTIONS` pinion revolutions.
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
    acc = record["gearbox_acc_z"]
    _units(acc, ACC_UNITS, "gearbox_acc_z")
    _units(record["speed"], SPEED_UNITS, "speed")
    tu = record["time"].attrs.get("units", "s")
    if str(tu) not in ("s", "seconds"):
        raise RecordError(f"coordinate 'time' has units {tu!r}; allowed: s")
    if "wheelset" in acc.dims:
        if acc.dims != ("time", "wheelset"):
            acc = acc.transpose("time", "wheelset")
        ws = np.asarray(record["wheelset"].values, dtype=int)
        a = np.asarray(acc.values, dtype=float)
    elif acc.dims == ("time",):
        ws = np.array([wheelset])
        a = np.asarray(acc.values, dtype=float)[:, None]
    else:
        raise RecordError(f"gearbox_acc_z must have dims (time, wheelset) or (time,), got {acc.dims}")
    if not isinstance(wheelset, (int, np.integer)) or isinstance(wheelset, bool) or not 1 <= wheelset <= 4:
        raise RecordError(f"wheelset must be an integer 1..4 (paper numbering), got {wheelset!r}")
    if wheelset not in ws:
        raise RecordError(f"the record holds housings {list(ws)}, not housing {wheelset} (wheelset={wheelset})")
    t = np.asarray(record["time"].values, dtype=float)
    v = np.asarray(record["speed"].values, dtype=float)
    if t.ndim != 1 or t.size < 16:
        raise RecordError(f"time must be 1-D with at least 16 samples, got shape {t.shape}")
    for name, x in (("time", t), ("gearbox_acc_z", a), ("speed", v)):
        bad = ~np.isfinite(x)
        if bad.any():
            raise RecordError(f"channel {name!r} has {int(bad.sum())} NaN or infinite samples (first at index {int(np.argmax(bad.ravel()))})")
    dt = np.diff(t)
    if not (dt > 0).all():
        raise RecordError("time must increase strictly")
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean() + 1e-12:
        raise RecordError(f"time is not uniform: steps range {dt.min():.6g}..{dt.max():.6g} s (resample the record first)")
    fs = 1.0 / dt.mean()
    if not (v > 0).all():
        raise RecordError(f"speed must be > 0 m/s throughout, got a minimum of {v.min():.6g} m/s")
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
    if rel > 0.05:
        raise RecordError(
            f"speed varies by {100 * rel:.1f} % over the record; identification needs a constant-speed record "
            "(within 5 %): cut it into constant-speed pieces"
        )
    return CheckedRecord(time=t, acc=a, speed=v, wheelsets=ws, sample_rate=fs)


def mesh_line(signal, sample_rate: float, f_guess: float, rel_band: float = 0.04) -> float:
    """The mesh frequency (Hz) of a record: its spectral peak within f_guess (1 +- rel_band).

    Hann window, zero padding x8 and a parabolic fit of the log-magnitude peak; then a
    phase-slope refinement: the record demodulated at the peak frequency, averaged over
    blocks, and a linear fit of the unwrapped block phases (accuracy ~1e-4 Hz on 1 s).
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean()
    n = x.size
    nfft = 1 << int(math.ceil(math.log2(8 * n)))
    X = np.abs(np.fft.rfft(x * np.hanning(n), nfft))
    f = np.fft.rfftfreq(nfft, 1.0 / sample_rate)
    band = (f > f_guess * (1 - rel_band)) & (f < f_guess * (1 + rel_band))
    if not band.any():
        raise RecordError(f"no spectral bin near the expected mesh frequency {f_guess:.1f} Hz")
    i = int(np.flatnonzero(band)[np.argmax(X[band])])
    y0, y1, y2 = np.log(X[i - 1 : i + 2] + 1e-300)
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    fm = f[i] + d * (f[1] - f[0])
    # phase slope over blocks of ~20 mesh periods
    t = np.arange(n) / sample_rate
    zc = x * np.exp(-2j * np.pi * fm * t)
    blk = max(int(20 * sample_rate / fm), 8)
    nb = n // blk
    if nb >= 4:
        zb = zc[: nb * blk].reshape(nb, blk).mean(axis=1)
        ph = np.unwrap(np.angle(zb))
        tb = (np.arange(nb) + 0.5) * blk / sample_rate
        slope = np.polyfit(tb, ph, 1)[0]
        fm = fm + slope / (2 * np.pi)
    return float(fm)
