"""`identify`: the spall's size from a gearbox-housing vibration record (docs/identification.md).

    record --`build_problem`--> a Problem per drive tested (features, settings, priors; `_drives`)
           --`fit_program`--> Levenberg-Marquardt from every start (`_lm`)
           --`profile_program`--> the length's profile likelihood (`_profile`)
           --> Laplace covariance and identifiability (`_laplace`)
           --> the drives' tests (`_drives.combine`) --> `Identification`

A single record is a batch of one: one vmapped program serves every record and every drive
tested of a batch (the drive and the housings are data).
"""

from __future__ import annotations

import time as _time

import numpy as np

from .._defaults import DEFAULT_POINTS_PER_MESH, DEFAULT_STEP
from ._drives import AUTO, check_wheelset, combine, drives_to_test
from ._laplace import laplace, status
from ._priors import DEFAULT_NUISANCE, UNKNOWNS, is_vehicle_nuisance, to_physical
from ._result import Identification


def identify(
    record,
    vehicle=None,
    *,
    wheelset=AUTO,
    unknowns=("length",),
    nuisance=DEFAULT_NUISANCE,
    housings=None,
    channels=None,
    orders=None,
    fixed=None,
    starts=(8.0e-3,),
    iterations: int = 10,
    profile_points: int = 13,
    dt: float = DEFAULT_STEP,
    points_per_mesh: int = DEFAULT_POINTS_PER_MESH,
    dtype=None,
    model_drift: bool = False,
):
    """Identify the spalled drive and its spall from a gearbox-housing vibration record.

    Args:
        record: an xarray.Dataset (`railgear simulate` output, `record_from_arrays`,
            `read_record_csv`); or a sequence of them: a batch, identified by one vmapped
            program (records of the same length and sample rate).
        vehicle: the Vehicle (default `Vehicle()`).
        wheelset: "auto" (default): every drive whose housing the record holds is fitted as
            the spalled one, and the result names the drive found (`Identification.wheelset`,
            `drives`; the detection calibrated for the drives tested, `_drives`); or the drive
            whose pinion is suspected, 1..4 (paper numbering), fitted alone.
        unknowns: subset of ("length", "width", "depth"), "length" required; the others
            are held at `fixed` (default 4 mm).
        nuisance: subset of NUISANCE estimated jointly (weak priors PRIORS), default
            DEFAULT_NUISANCE; the rest held at the vehicle's values. It may also name physical
            ASSUMPTIONS entries of the Vehicle (e.g. "coupling_torsional_stiffness"): each is
            estimated within its plausible range under a weak prior (`_priors.VEHICLE_PRIOR_SPAN_SD`).
        housings: housings whose features enter (default: the spalled drive's, for each drive
            tested); "all" or a list: the same housings for every drive tested.
        channels: signals used (default gearbox_acc_z, and gearbox_acc_x when recorded).
        orders: pinion orders of the TSA amplitudes (default `default_orders`).
        fixed: {name: value} SI for parameters not estimated.
        starts: initial lengths (m); with the eccentricity phase estimated each is run
            from every phase of PHASE_STARTS; all starts are one vmapped batch.
        iterations: Levenberg-Marquardt iterations (each: one forward-mode Jacobian).
        profile_points: points of the length's profile likelihood (0 included).
        dt, points_per_mesh: the model's step (s) and stiffness table.
        dtype: the fit's precision, jnp.float64 (None, the default) or jnp.float32 (the
            fit's simulations and their Jacobians; the quiet start, the Gauss-Newton algebra,
            the profile likelihood and the summary stay float64).
        model_drift: also weigh each feature by the model's own drift over DRIFT_WINDOWS
            successive windows (the other drives' beating cross-talk, docs/identification.md):
            features the beat moves weigh less. Off by default (measured trade-off there).

    A record whose speed changes by more than `SPEED_TOLERANCE` (a traction run) is fitted in
    speed bands, one model window per band (`_joint`, docs/identification.md "Records at
    varying speed"); it is identified alone, not in a batch.

    Returns:
        An `Identification` (a list of them for a batch); a `BandedIdentification` (with
        `speed_bands`) for a record at varying speed.

    Raises:
        RecordError (a ValueError) for a record that cannot be identified, before compiling.
    """
    from .._precision import require_x64

    require_x64("identify")
    vehicle, build, run = prepare(vehicle, wheelset=wheelset, unknowns=unknowns, nuisance=nuisance, housings=housings,
                                  channels=channels, orders=orders, fixed=fixed, starts=starts, iterations=iterations,
                                  profile_points=profile_points, dt=dt, points_per_mesh=points_per_mesh, dtype=dtype,
                                  model_drift=model_drift)
    batch = isinstance(record, (list, tuple))
    records = list(record) if batch else [record]
    if batch and not records:
        from ._record import RecordError

        raise RecordError("record: an empty batch; give at least one record Dataset")
    t0 = _time.perf_counter()
    from ._joint import is_varying

    varying = [i for i, r in enumerate(records) if is_varying(r, vehicle, drives_to_test(r, build["wheelset"])[0])]
    if varying and batch:
        from ._record import RecordError

        raise RecordError(f"record {varying[0]} of the batch changes speed: a record at varying speed is identified alone")
    if varying:
        return identify_varying_drives(records[0], vehicle, build, **run, t0=t0)
    sets = [build_problems(r, vehicle, build) for r in records]
    results = identify_drives(sets, vehicle, given=build["wheelset"] != AUTO, **run, t0=t0)
    return results if batch else results[0]


def identify_varying_drives(record, vehicle, build: dict, *, t0=None, **run):
    """A record at varying speed: each drive to test (`_drives.drives_to_test`) fitted in speed
    bands in turn (`_bands.band_problems`, `_joint.fit_bands`; the drive is Problem data, so the drives share the
    compiled programs), combined as `identify_drives` combines a batch's drives. Every drive's
    bands are built (and a RecordError raised) before anything compiles."""
    from ._bands import band_problems
    from ._joint import fit_bands

    bands = {k: band_problems(record, vehicle, {**build, "wheelset": k}) for k in drives_to_test(record, build["wheelset"])}
    results = {}
    for i, (k, b) in enumerate(bands.items()):
        # each drive's wall time from its own start (the first's from `t0`): combine sums them
        results[k] = fit_bands(b, vehicle, **run, t0=t0 if i == 0 else None)
    return combine(results, given=build["wheelset"] != AUTO)


def build_problems(record, vehicle, build: dict) -> dict:
    """{drive: Problem} of the drives to test in `record` (`_drives.drives_to_test`); `build`:
    `build_problem`'s keyword arguments, whose wheelset may be "auto"."""
    from ._problem import build_problem

    drives = drives_to_test(record, build["wheelset"])
    return {k: build_problem(record, vehicle, **{**build, "wheelset": k}) for k in drives}


def identify_drives(sets, vehicle, *, given: bool, windows=None, t0=None, **run):
    """One `Identification` per record from its {drive: Problem} (`build_problems`): every drive
    of every record one batch (`identify_problems`), then each record's drives combined
    (`_drives.combine`; `given`: the drive was named, wheelset=N)."""
    flat = [p for s in sets for p in s.values()]
    results = iter(identify_problems(flat, vehicle, **run, windows=windows, t0=t0))
    return [combine({k: next(results) for k in s}, given) for s in sets]


def prepare(vehicle, *, wheelset, unknowns, nuisance, housings, channels, orders, fixed, starts, iterations,
            profile_points, dt, points_per_mesh, dtype, model_drift):
    """`identify`'s options checked (before anything compiles): (vehicle, the keyword arguments of
    `build_problem`, those of `identify_problems`). Raises TypeError/ValueError naming the option."""
    from ..simulation._validate import check_dtype
    from ..vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a railgear_jax.Vehicle, got {type(vehicle).__name__}")
    wheelset = check_wheelset(wheelset)
    if isinstance(unknowns, str):
        unknowns = tuple(s.strip() for s in unknowns.split(","))
    starts = tuple(float(s) for s in np.atleast_1d(starts))
    if not starts or not all(np.isfinite(starts)) or min(starts) <= 0:
        raise ValueError(f"starts must be positive lengths in m, got {starts}")
    if not (isinstance(profile_points, int) and profile_points >= 5):
        raise ValueError(f"profile_points must be an integer >= 5, got {profile_points!r}")
    model_dtype = check_dtype(np.float64 if dtype is None else dtype).name
    if not isinstance(model_drift, bool):
        raise TypeError(f"model_drift must be True or False, got {model_drift!r}")
    build = {"wheelset": wheelset, "unknowns": tuple(unknowns), "nuisance": tuple(nuisance), "housings": housings,
             "channels": channels, "orders": orders, "fixed": fixed, "iterations": iterations, "dt": dt,
             "points_per_mesh": points_per_mesh}
    run = {"starts": starts, "profile_points": profile_points, "dtype": model_dtype, "model_drift": model_drift}
    return vehicle, build, run


def identify_problems(problems, vehicle, *, starts, profile_points, dtype="float64", model_drift=False, windows=None, t0=None):
    """The `Identification` of each of `problems` (built by `build_problem`, same sample rate,
    channels and orders), fitted as one vmapped batch.

    windows: {n_settle, n_window, n_profile_settle, n_cold} (output samples) in place of the
    batch's own longest (`_problem.windows_of`): the batches of a larger set of records then
    share one compiled program, and each record's result does not depend on its batch.
    t0: the perf_counter the wall time counts from (default: now); each record gets its share.
    """
    from ._problem import stack

    t0 = _time.perf_counter() if t0 is None else t0
    problem = stack(problems, **(windows or {}), dtype=dtype, model_drift=model_drift)
    results = _run(vehicle, problem, problems, starts, profile_points)
    wall = (_time.perf_counter() - t0) / len(problems)
    return [_summarise(p, fit, prof, wall) for p, (fit, prof) in zip(problems, results)]


def _run(vehicle, problem, problems, starts, profile_points):
    """[(host Fit, (grid, profile residuals))] per record: the fit and the profile programs."""
    import jax

    from ._fit import fit_program
    from ._profile import profile_grid, profile_program

    th0 = np.stack([p.start_coordinates(starts) for p in problems])
    fit = fit_program(problem.settings)(vehicle, problem, th0).host()
    fits = [fit.record(i) for i in range(len(problems))]
    best = [f.best() for f in fits]
    grids = np.stack([profile_grid(p, b, profile_points) for p, b in zip(problems, best)])
    stacked = jax.tree.map(lambda *x: np.stack(x), *best)
    prof = np.asarray(profile_program(problem.settings)(vehicle, problem, stacked, fit.speed, fit.drift, grids), dtype=np.float64)
    return [(f, (grids[i], prof[i])) for i, f in enumerate(fits)]


def _summarise(problem, fit, profile, wall_s) -> Identification:
    """Estimates, covariance, intervals, status and detection of one record (numpy)."""
    from ._drives import detection_threshold
    from ._profile import deviance, length_interval

    s = problem.settings
    free, nu = s.free, s.n_unknowns
    best = fit.best()
    theta, r, J = best.theta, best.residuals, best.jacobian
    idx = np.asarray(s.index)
    lo, hi = problem.lo[idx], problem.hi[idx]
    lap = laplace(theta, J, lo, hi, len(problem.feature_names), nu, np.array([is_vehicle_nuisance(nm) for nm in free]))
    est = {nm: float(lap.estimate[i]) for i, nm in enumerate(free)}
    interval = dict(zip(free, lap.interval_95))
    grid, dev, d0 = deviance(best, profile[1], profile[0])
    tail = to_physical(best.thetas[1 : s.iterations + 1][s.iterations // 2 :, 0], lo[0], hi[0])
    length = length_interval(grid, dev, est["length"], lo[0], hi[0], tail)
    if length is not None:
        interval["length"] = length
    cost = float(np.sum(r * r))
    finite = bool(np.all(np.isfinite(theta)) and np.isfinite(cost))
    return Identification(
        unknowns=tuple(nm for nm in free if nm in UNKNOWNS), nuisance=tuple(nm for nm in free if nm not in UNKNOWNS),
        estimate=est, interval_95=interval, covariance=lap.covariance, fisher=lap.fisher, fisher_names=tuple(free),
        condition_number=lap.condition_number, weakest={nm: float(lap.weakest[i]) for i, nm in enumerate(free[:nu])},
        weakest_spread=lap.weakest_spread, vehicle_widening=lap.vehicle_widening, status=status(finite, lap, nu),
        detected=bool(np.isfinite(d0) and d0 > detection_threshold(1)), detection_statistic=d0,
        profile_length=grid, profile_deviance=dev, loss_history=best.costs[1 : s.iterations + 1],
        starts=tuple(({nm: float(v) for nm, v in zip(free, to_physical(th, lo, hi))}, float(c)) for th, c in zip(fit.starts.theta, fit.costs)),
        feature_names=problem.feature_names, measured=problem.measured, fitted=best.amplitudes, sigma=problem.sigma,
        model_drift=np.asarray(fit.drift), loss=cost, shaft_speed=float(problem.shaft), model_speed=float(fit.speed), wall_s=wall_s,
    )
