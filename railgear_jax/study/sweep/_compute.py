"""One chunk of a sweep, a pure function of the spec and the chunk's number (it writes nothing):
inputs built and checked, simulated, reduced to indicators and per-case status. `ChunkContext`
caches what the chunks of one sweep share (the track extent of each group)."""

from __future__ import annotations

import functools
import json
import math
import os
import socket
import time
from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..._status import Status, status_message
from ._schema import (
    PARAMS,
    VEHICLE_PREFIX,
    SweepSettings,
    channel_units,
    default_vehicle,
)
from ._spec import SweepSpec

#: Cases per block when the track extent of a group is found (bounds the memory of that pass).
_EXTENT_BLOCK = 4096

STATUS_DOC = "; ".join(f"{int(c)}: {status_message(c)}" for c in Status)


def case_message(code: int) -> str:
    """The stored message of a status code ("" for success)."""
    return "" if code == Status.OK else f"status {int(code)}: {status_message(code)}"


# ---- inputs -------------------------------------------------------------------------------------
def build_inputs(s: SweepSettings, cols: Mapping[str, np.ndarray], static: Mapping[str, str], swept: frozenset = frozenset()):
    """(vehicle, scenario, spalls, track name) for a batch of cases given as SI columns (B,).

    Speed and the spall sizes always carry the batch axis (so every sweep is a batch); a
    vehicle leaf only when it is swept (in `swept`): a fixed one stays a scalar, shared by
    the batch, which keeps the vehicle's matrices one product for all cases.
    """
    from ...gear._spall import Spall

    col = lambda k: jnp.asarray(cols[k], dtype=float) if k in cols else None
    vehicle = default_vehicle()
    vpaths = [k for k in cols if k.startswith(VEHICLE_PREFIX)]
    if vpaths:
        # a swept leaf has the batch axis in every chunk (even one whose values happen to be
        # equal), so one compiled program serves the sweep
        vehicle = vehicle.replace({k[len(VEHICLE_PREFIX) :]: col(k) if k in swept else jnp.asarray(float(cols[k][0])) for k in vpaths})
    scenario = s.scenario(static.get("scenario", "constant"), col("speed"), col("motor_torque"))
    spalls = None
    if "spall_length" in cols:
        on = static.get("spall_on", "pinion")
        spalls = Spall(col("spall_length"), col("spall_width"), col("spall_depth"), col("spall_position"), jnp.asarray(cols["spall_tooth"]), on)
    return vehicle, scenario, spalls, static.get("track", "none")


def _run_settings(s: SweepSettings) -> dict:
    """The settings that `simulate` and `validate_inputs` both take."""
    return {"sample_rate": s.sample_rate_hz, "dt": s.dt_s, "spall_wheelset": s.spall_wheelset, "points_per_mesh": s.points_per_mesh}


# ---- the context shared by the chunks of one sweep ---------------------------------------------
class ChunkContext:
    """What the chunks of one sweep share: settings, swept vehicle leaves, track extents."""

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        self.s = spec.settings
        self.swept = frozenset(k for k in spec.swept_keys if k.startswith(VEHICLE_PREFIX))
        self.static_names = [p.name for p in PARAMS.values() if p.static]
        self._extent: dict[tuple, tuple[float, float]] = {}

    def take(self, idx) -> dict[str, np.ndarray]:
        return self.spec.cases(np.asarray(idx, dtype=np.int64))

    def static_of(self, cols: Mapping[str, np.ndarray], j: int = 0) -> dict[str, str]:
        return {name: str(cols[name][j]) for name in self.static_names if name in cols}

    def find_invalid(self, members: list[int], static: Mapping[str, str], out: dict[int, str]) -> None:
        """Record in `out` why each case of `members` that the simulation layer's own checks
        (`validate_inputs`) refuse is refused: one vectorised check of the batch, bisected only
        where it fails, so the few invalid cases are named at O(k log n) checks."""
        from ...simulation import validate_inputs

        try:
            vehicle, scenario, spalls, _ = build_inputs(self.s, self.take(members), static, self.swept)
            validate_inputs(vehicle, scenario, spalls, **_run_settings(self.s))
        except (ValueError, TypeError) as e:
            if len(members) == 1:
                out[members[0]] = f"invalid input: {e}"
                return
            half = len(members) // 2
            self.find_invalid(members[:half], static, out)
            self.find_invalid(members[half:], static, out)

    def extent(self, chunk_id: int, static: Mapping[str, str]) -> tuple[float, float]:
        """(length, start) of the track profiles of chunk `chunk_id`'s group: one for all its cases.

        The cover of `track_extent` over every case of the group (blocks of _EXTENT_BLOCK
        cases), so a seed gives the same profile in every chunk, whichever chunk asks first.
        """
        key = tuple(sorted(static.items()))
        if key not in self._extent:
            from ...simulation import track_extent

            members = [i for k in self.spec.plan.group_chunks(chunk_id) for i in self.spec.chunk(k)]
            start, end = math.inf, -math.inf
            for b in range(0, len(members), _EXTENT_BLOCK):
                vehicle, scenario, _, _ = build_inputs(self.s, self.take(members[b : b + _EXTENT_BLOCK]), static, self.swept)
                length, x0 = track_extent(vehicle, scenario)
                start, end = min(start, x0), max(end, x0 + length)
            self._extent[key] = (end - start, start)
        return self._extent[key]


# ---- the simulator and the analysis programs ---------------------------------------------------
def simulate_batch(s: SweepSettings, cols, static, swept, extent) -> tuple[dict[str, np.ndarray], np.ndarray, float]:
    """Simulate a batch of B cases: ({signal: (B, time, 4)}, status (B,), output rate Hz)."""
    from ...simulation import simulate
    from ...track import sample_track

    vehicle, scenario, spalls, track = build_inputs(s, cols, static, swept)
    profile = None
    if track != "none":
        length, start = extent
        keys = jax.vmap(jax.random.PRNGKey)(jnp.asarray(cols["seed"]))
        profile = jax.vmap(lambda k: sample_track(track, k, length, start=start))(keys)
    ds = simulate(vehicle, scenario, spalls, track=profile, **_run_settings(s), solver=s.solver, dtype=s.dtype, progress=False)
    names = set(s.channels) | set(s.signals)
    sig = {n: ds[n].transpose("case", "time", "wheelset").values for n in names}
    return sig, ds["status"].values.astype(np.int64), float(ds.attrs["sample_rate_hz"])


@functools.cache
def analysis_program(indicators: tuple[str, ...], window: int):
    """A jitted (x (B, C, W, T), filter | None) -> (indicators (B, I, C, W), finite (B,)).

    The filter runs over the whole record (its end transients stay outside the window),
    then the indicators of `railgear_jax.signal` INDICATORS reduce over the last `window`
    samples. `finite` is False for a case with any non-finite sample of any channel.
    """
    from ...signal._registry import INDICATORS

    fns = tuple(INDICATORS[name].fn for name in indicators)

    def analyse(x, filt):
        finite = jnp.all(jnp.isfinite(x), axis=(1, 2, 3))
        y = x if filt is None else filt(x)
        w = y[..., y.shape[-1] - window :]
        return jnp.stack([fn(w) for fn in fns], axis=1), finite

    return eqx.filter_jit(analyse)


@functools.cache
def window_program(window: int, stride: int):
    """A jitted x (..., T) -> (the last `window` samples every `stride`-th, ending on the last; finite (B,))."""

    def take(x):
        w = x[..., x.shape[-1] - window :]
        w = jnp.flip(jnp.flip(w, axis=-1)[..., ::stride], axis=-1)
        return w, jnp.all(jnp.isfinite(x), axis=tuple(range(1, x.ndim)))

    return jax.jit(take)


# ---- one chunk ----------------------------------------------------------------------------------
class _ChunkResult:
    """The per-case arrays of one chunk, filled by the steps of `compute_chunk`."""

    def __init__(self, s, cases, window, n_sig, invalid):
        n, i_, c_, w_ = len(cases), len(s.indicators), len(s.channels), len(s.wheelsets)
        self.ind = np.full((n, i_, c_, w_), np.nan)
        self.sigs = {name: np.full((n, n_sig, w_), np.nan) for name in s.signals}
        self.status = np.full(n, int(Status.INVALID_INPUT), dtype=np.int64)
        self.message = np.array([invalid.get(i, "") for i in cases], dtype=object)


def _analyse(s, out, window, stride, fs_out):
    """(indicators (B, I, C, W), stored signals {name: (B, n_sig, W)}, finite (B,)) of a batch."""
    from ...signal._filters import ButterworthFilter

    wi = np.asarray(s.wheelsets) - 1
    x = np.moveaxis(np.stack([out[c][:, :, wi] for c in s.channels], axis=1), 2, -1)  # (B, C, W, T)
    filt = None
    if s.highpass_hz is not None:
        filt = ButterworthFilter(s.highpass_order, s.highpass_hz, fs_out, btype="highpass")
    ind, finite = analysis_program(tuple(s.indicators), window)(jnp.asarray(x), filt)
    stored = {}
    if s.signals:
        y = np.moveaxis(np.stack([out[c][:, :, wi] for c in s.signals], axis=1), 2, -1)  # (B, S, W, T)
        raw, fin2 = window_program(window, stride)(jnp.asarray(y))
        finite = jnp.logical_and(finite, fin2)
        stored = {c: np.moveaxis(np.asarray(raw[:, k]), -1, 1) for k, c in enumerate(s.signals)}
    return np.asarray(ind), stored, np.asarray(finite)


def _case_status(s, sim_code: int, finite: bool, ind: np.ndarray, stored: Mapping[str, np.ndarray]) -> tuple[int, str]:
    """A case's status and message: the simulator's, or NONFINITE where a number is not finite.

    No non-finite number enters a store under status 0: a non-finite signal, indicator or
    stored window (e.g. the kurtosis 0/0 of a constant signal) makes the case NONFINITE.
    """
    if sim_code != Status.OK:
        return sim_code, case_message(sim_code)
    if not finite:
        return int(Status.NONFINITE), case_message(Status.NONFINITE) + " (non-finite signal samples)"
    bad = [name for k, name in enumerate(s.indicators) if not np.all(np.isfinite(ind[k]))]
    bad += [name for name, v in stored.items() if not np.all(np.isfinite(v))]
    if bad:
        return int(Status.NONFINITE), case_message(Status.NONFINITE) + f" (non-finite {', '.join(bad)} of finite signals)"
    return int(Status.OK), ""


def compute_chunk(ctx: ChunkContext, chunk_id: int):
    """Check, simulate and analyse chunk `chunk_id`: an xarray.Dataset over its cases (dim "case").

    The batch has `spec.lanes` lanes: a chunk with fewer cases (or invalid ones) fills them
    with copies of its last valid case, so every chunk runs the same compiled program; the
    copies are dropped.
    """
    s = ctx.s
    cases = ctx.spec.chunk(chunk_id)
    cols = ctx.take(cases)
    static = ctx.static_of(cols)
    invalid: dict[int, str] = {}
    ctx.find_invalid(list(cases), static, invalid)
    valid = [i for i in cases if i not in invalid]
    window = ctx.spec.window_samples(static.get("scenario", "constant"))
    stride = s.stride
    n_sig = len(range(0, window, stride))
    res = _ChunkResult(s, cases, window, n_sig, invalid)
    if valid:
        lanes = [i if i in valid else valid[-1] for i in cases] + [valid[-1]] * (ctx.spec.lanes - len(cases))
        extent = ctx.extent(chunk_id, static) if static.get("track", "none") != "none" else None
        try:
            out, sim_status, fs_out = simulate_batch(s, ctx.take(lanes), static, ctx.swept, extent)
        except (ValueError, TypeError) as e:
            # validate_inputs runs the simulator's own checks, so this is not expected; the
            # chunk is recorded as refused rather than losing the sweep
            for j, i in enumerate(cases):
                if i not in invalid:
                    res.message[j] = f"invalid input (chunk {chunk_id} refused by the simulator): {e}"
            return _chunk_dataset(s, chunk_id, cases, res, window, stride, n_sig)
        ind, stored, finite = _analyse(s, out, window, stride, fs_out)
        for j, i in enumerate(cases):
            if i in invalid:
                continue
            code, msg = _case_status(s, int(sim_status[j]), bool(finite[j]), ind[j], {c: v[j] for c, v in stored.items()})
            res.status[j], res.message[j] = code, msg
            if code == Status.OK:
                res.ind[j] = ind[j]
                for c in s.signals:
                    res.sigs[c][j] = stored[c][j]
    return _chunk_dataset(s, chunk_id, cases, res, window, stride, n_sig)


_CONTEXTS: dict = {}


def chunk_task(spec: SweepSpec, chunk_id: int):
    """Compute one chunk as a Dask task: (chunk_id, dataset, compute wall time s, "host:pid").
    One context per sweep per worker process, so its track extents serve later chunks."""
    ctx = _CONTEXTS.get(spec.hash)
    if ctx is None:
        _CONTEXTS.clear()
        ctx = _CONTEXTS[spec.hash] = ChunkContext(spec)
    t0 = time.perf_counter()
    ds = compute_chunk(ctx, chunk_id)
    return chunk_id, ds, time.perf_counter() - t0, f"{socket.gethostname()}:{os.getpid()}"


def _chunk_dataset(s, chunk_id, cases, res: _ChunkResult, window, stride, n_sig):
    import xarray as xr

    from ...signal._registry import indicator_unit

    fs = s.sample_rate_hz
    units = channel_units()
    data = {}
    after = f" after a {s.highpass_hz:g} Hz high-pass" if s.highpass_hz else ""
    for k, name in enumerate(s.indicators):
        unit = {c: indicator_unit(name, units[c]) for c in s.channels}
        data[name] = xr.Variable(
            ("case", "channel", "wheelset"),
            res.ind[:, k],
            attrs={"long_name": f"{name} over the last {window / fs:g} s{after}", "units_by_channel": json.dumps(unit)},
        )
    for c in s.signals:
        data[c] = xr.Variable(("case", "signal_time", "wheelset"), res.sigs[c], attrs={"units": units[c]})
    data["status"] = xr.Variable(("case",), res.status, attrs={"meaning": STATUS_DOC})
    data["message"] = xr.Variable(("case",), res.message.astype(str))
    data["chunk"] = xr.Variable(("case",), np.full(len(cases), chunk_id, dtype=np.int64))
    coords = {
        "case": ("case", np.asarray(cases, dtype=np.int64)),
        "channel": ("channel", np.asarray(s.channels, dtype=str)),
        "wheelset": ("wheelset", np.asarray(s.wheelsets, dtype=np.int64)),
    }
    if s.signals:
        t = (np.arange(n_sig) * stride - (n_sig - 1) * stride) / fs
        coords["signal_time"] = ("signal_time", t, {"units": "s", "long_name": "time from the end of the record"})
    return xr.Dataset(data, coords=coords)
