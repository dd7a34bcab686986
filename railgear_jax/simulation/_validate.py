"""Every check `simulate` makes before anything is compiled (docs/design.md sec. 7), the
track extent the wheels need, and the step's stability limit from the model's highest
natural frequency."""

from __future__ import annotations

import functools
import math
import numbers

import jax
import jax.numpy as jnp
import numpy as np

from ..track._profile import TrackProfile
from ..vehicle._scenario import AbstractScenario
from ..vehicle._bodies import GRAVITY, N_BODIES, N_WHEELSETS
from ..vehicle._vehicle import Vehicle, mesh_frequency
from ._batching import batch_info, check_batch_rank
from .._defaults import DEFAULT_POINTS_PER_MESH, MAX_SEED, MIN_POINTS_PER_MESH, RK4_STABILITY_LIMIT
from .._defaults import DTYPES as DTYPES
from .._defaults import effective_step as effective_step
from .._defaults import SMOOTH_TRACK_WORDS
from .._units import KMH

TRACK_MARGIN = 8.0
"""m: track beyond the outermost wheelset at each end, for the wheels' longitudinal
perturbations and the interpolant's stencil."""

TRACK_RUN_OUT = 100.0
"""m: extra sampled track before the start and after the end, so that a sampled profile is
at least as long as the longest wavelength of the default band (100 m)."""

MEASURED_TRACK_MARGIN = 1.0
"""m: how far a measured (non-periodic) profile must reach beyond the wheels' path."""

_TRACK_WORDS = SMOOTH_TRACK_WORDS


def track_extent(vehicle: Vehicle, scenario: AbstractScenario) -> tuple[float, float]:
    """(length_m, start_m): the track a sampled profile must cover for this run.

    The wheels run from start_m + TRACK_RUN_OUT to at most v_max * duration + reach, with
    v_max the scenario's speed bound and reach the outermost wheelset's distance from the car
    centre plus TRACK_MARGIN.
    """
    reach = TRACK_MARGIN + float(np.max(np.abs(vehicle.wheelset_positions)))
    v_max = scenario.max_speed_bound(vehicle)
    length = v_max * scenario.duration + 2 * reach + 2 * TRACK_RUN_OUT
    return length, -reach - TRACK_RUN_OUT


def wheel_path(vehicle: Vehicle, scenario: AbstractScenario) -> tuple[float, float]:
    """(first, last) distance under any wheel during the run, m (speed bound, no margin)."""
    pos = np.asarray(vehicle.wheelset_positions)
    return float(np.min(pos)), scenario.max_speed_bound(vehicle) * scenario.duration + float(np.max(pos))


def check_track_name(track: str) -> None:
    """A smooth-track word (`SMOOTH_TRACK_WORDS`) or a registered spectrum's name, case and
    surrounding blanks ignored; else the ValueError of `track_spectrum`, listing the names."""
    from ..track._spectra import track_spectrum

    if track.strip().lower() not in _TRACK_WORDS:
        track_spectrum(track)


def make_track(track, seed: int, length: float, start: float):
    """A TrackProfile from a name in TRACK_SPECTRA ("none" or None: smooth), or a profile as is."""
    from ..track._sampling import sample_track

    if track is None or (isinstance(track, str) and track.lower() in _TRACK_WORDS):
        return None
    if isinstance(track, str):
        check_track_name(track)
        return sample_track(track, jax.random.PRNGKey(seed), length, start=start)
    return track


def _real(name: str, value, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def check_int(name: str, value, lo: int, hi: int | None = None, why: str = "") -> int:
    """An integer in [lo, hi] (hi None: unbounded), else a TypeError / ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise ValueError(f"{name} must be {rng}{why}, got {value!r}")
    return int(value)


def check_seed(seed) -> int:
    """A track seed: an integer in 0 .. MAX_SEED (jax.random.PRNGKey's range)."""
    return check_int("seed", seed, 0, MAX_SEED)


def check_solver(solver):
    """An `Integrator` from itself or its name ("diffrax", "scan"); else ValueError naming `solver`."""
    from ._solvers import as_integrator

    return as_integrator(solver)


"""The floating-point types a simulation computes in."""


def check_dtype(dtype):
    """jnp.float32 or jnp.float64 (also given as a numpy dtype or its name) -> numpy dtype; else
    ValueError naming `dtype`."""
    try:
        d = np.dtype(dtype)
    except TypeError:
        d = None
    if d is None or d.name not in DTYPES:
        raise ValueError(f"dtype must be jnp.float32 or jnp.float64, got {dtype!r}")
    return d


# ---- the stability limit of the step ----------------------------------------------------------
def _omega_max(vehicle: Vehicle, points_per_mesh: int) -> float:
    """Highest undamped natural angular frequency, rad/s, of the model linearised at rest.

    K: the linear elements, the mesh at the healthy table's largest stiffness
    (`healthy_stiffness_peak`, nothing compiled; a spall only lowers it) and the Hertz
    contacts linearised at the static wheel load,
    dN/dz = 1.5 N^(1/3) / G per wheel; omega_max^2 the largest eigenvalue of M^-1/2 K M^-1/2.
    """
    from ..gear._tvms import healthy_stiffness_peak
    from ..vehicle._forces import W_Z, mesh_rows

    K, _ = vehicle.elements().assemble(N_BODIES)
    K = np.asarray(K)
    k_mesh = healthy_stiffness_peak(vehicle.gear, points_per_mesh)
    rows = np.asarray(mesh_rows(vehicle))
    K = K + k_mesh * rows.T @ rows
    load = float(vehicle.total_mass) * GRAVITY / (2 * N_WHEELSETS)
    k_hertz = 1.5 * load ** (1.0 / 3.0) / float(vehicle.hertz_constant)
    K[W_Z, W_Z] += 2.0 * k_hertz
    s = 1.0 / np.sqrt(np.asarray(vehicle.mass_vector))
    w2 = np.linalg.eigvalsh(s[:, None] * (0.5 * (K + K.T)) * s[None, :])
    return float(np.sqrt(max(w2[-1], 0.0)))


@functools.lru_cache(maxsize=1024)
def _omega_max_cached(treedef, values: tuple, points_per_mesh: int) -> float:
    vehicle = jax.tree.unflatten(treedef, [np.float64(v) for v in values])
    return _omega_max(vehicle, points_per_mesh)


def highest_natural_frequency(vehicle: Vehicle, points_per_mesh: int = DEFAULT_POINTS_PER_MESH) -> float:
    """The model's highest natural angular frequency omega_max, rad/s (largest over a batch).

    Cached by the vehicle's static structure and leaf values: a repeated vehicle costs a
    dictionary look-up; a new one one 81 x 81 symmetric eigenvalue problem.
    """
    leaves, treedef = jax.tree.flatten(vehicle)
    arrays = [np.asarray(x, dtype=float) for x in leaves]
    sizes = {a.shape[0] for a in arrays if a.ndim == 1}
    n = sizes.pop() if sizes else None
    cases = range(n) if n is not None else [None]
    best = 0.0
    for i in cases:
        vals = tuple(float(a if a.ndim == 0 else a[i]) for a in arrays)
        best = max(best, _omega_max_cached(treedef, vals, int(points_per_mesh)))
    return best


def max_stable_step(vehicle: Vehicle, points_per_mesh: int = DEFAULT_POINTS_PER_MESH) -> float:
    """RK4's largest stable step for the model, s: RK4_STABILITY_LIMIT / omega_max."""
    return RK4_STABILITY_LIMIT / highest_natural_frequency(vehicle, points_per_mesh)


# ---- the inputs --------------------------------------------------------------------------------
def _check_track(track, vehicle, scenario) -> None:
    from ..track._spectra import TRACK_SPECTRA

    if track is None:
        return
    if isinstance(track, str):
        check_track_name(track)
        return
    if not isinstance(track, TrackProfile):
        raise TypeError(
            f"track must be a spectrum name ({sorted(TRACK_SPECTRA)}), 'none', None or a TrackProfile, "
            f"got {track!r} ({type(track).__name__})"
        )
    if not bool(jnp.all(jnp.isfinite(track.values))):
        raise ValueError("track: the profile's elevations must be finite")
    if track.periodic:
        return
    first, last = wheel_path(vehicle, scenario)
    need = (first - MEASURED_TRACK_MARGIN, last + MEASURED_TRACK_MARGIN)
    given = (float(track.start), float(track.start + track.dx * (track.values.shape[-1] - 1)))
    if given[0] > need[0] or given[1] < need[1]:
        raise ValueError(
            f"track: the measured profile covers {given[0]:.2f} .. {given[1]:.2f} m, but the wheels run over "
            f"{need[0]:.2f} .. {need[1]:.2f} m (distance from the car centre's start, speed bound "
            f"{scenario.max_speed_bound(vehicle) / KMH:.1f} km/h); give a longer profile or a shorter run"
        )


def check_step(vehicle, sample_rate, dt, points_per_mesh=DEFAULT_POINTS_PER_MESH) -> None:
    """The step, rounded to the output rate, inside RK4's stability limit for `vehicle`;
    else ValueError naming dt, the limit and the highest natural frequency."""
    _, dt_used = effective_step(sample_rate, dt)
    limit = max_stable_step(vehicle, points_per_mesh)
    if dt_used > limit:
        raise ValueError(
            f"dt {dt_used:.4g} s (after rounding to the output rate) exceeds RK4's stability limit "
            f"{limit:.4g} s for this vehicle (dt * omega_max <= {RK4_STABILITY_LIMIT}, highest natural "
            f"frequency {highest_natural_frequency(vehicle, points_per_mesh) / (2 * math.pi):.0f} Hz); "
            f"use dt <= {limit:.3g} s"
        )


def check_sample_rate(vehicle, sample_rate, v_max) -> None:
    """The output rate at least twice the highest mesh frequency the run reaches (speed
    bound `v_max`, m/s); else ValueError naming the rate, the mesh frequency and the speed."""
    f_mesh = float(np.max(mesh_frequency(vehicle, v_max)))
    if sample_rate < 2 * f_mesh:
        raise ValueError(
            f"sample_rate {sample_rate:g} Hz is below twice the highest mesh frequency "
            f"({f_mesh:.0f} Hz at {v_max / KMH:.1f} km/h); use at least {2 * f_mesh:.0f} Hz"
        )


def validate_inputs(
    vehicle,
    scenario,
    spalls=None,
    *,
    sample_rate,
    dt,
    track=None,
    spall_wheelset: int = 1,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
) -> float:
    """Every check `simulate` makes before compiling; returns the speed bound v_max, m/s.

    Raises:
        TypeError, ValueError: naming the parameter, the value and what is allowed.
    """
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a railgear_jax.Vehicle, got {type(vehicle).__name__}")
    if not isinstance(scenario, AbstractScenario):
        from ..vehicle._scenario import SCENARIOS

        names = [c.__name__ for c in SCENARIOS.values()]
        raise TypeError(f"scenario must be a scenario ({', '.join(names)}), got {type(scenario).__name__}")
    check_batch_rank("vehicle", vehicle)
    check_batch_rank("scenario", scenario)
    dt = _real("dt (s)", dt)
    sample_rate = _real("sample_rate (Hz)", sample_rate)
    check_int(
        "spall_wheelset", spall_wheelset, 1, N_WHEELSETS, f" (wheelsets are numbered 1..{N_WHEELSETS} from the front)"
    )
    check_int(
        "points_per_mesh", points_per_mesh, MIN_POINTS_PER_MESH, None,
        " (the table must resolve the double-contact steps of one mesh cycle)",
    )
    if sample_rate * dt > 1.0 + 1e-12:
        raise ValueError(f"sample_rate {sample_rate:g} Hz exceeds the integration rate 1/dt = {1 / dt:g} Hz")
    scenario.validate(vehicle)
    v_max = scenario.max_speed_bound(vehicle)
    check_sample_rate(vehicle, sample_rate, v_max)
    _check_track(track, vehicle, scenario)
    batch_info(vehicle, scenario, spalls, track if isinstance(track, TrackProfile) else None)
    if spalls is not None:
        from ..gear._spall import as_spall_tuple
        from ..gear._tvms import validate_spalls

        with jax.ensure_compile_time_eval():
            validate_spalls(vehicle.gear, as_spall_tuple(spalls))
    check_step(vehicle, sample_rate, dt, points_per_mesh)
    return v_max
