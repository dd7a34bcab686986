"""`railgear simulate`: one run of the vehicle to a netCDF file (km/h and mm at this edge only).

Order of the checks: the arguments (type, finiteness, range: while parsing), their
combinations and the output paths (`check_arguments`, without JAX), then the library's own
validation (`validate_inputs`) of the vehicle, scenario and spall the run will simulate,
before anything is compiled (`validate_arguments`); only then the run. Any failure is one
line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse

from .._defaults import (
    DEFAULT_SAMPLE_RATE,
    DEFAULT_SOLVER,
    DEFAULT_SPALL_SIZE,
    DEFAULT_STEP,
    DTYPES,
    MAX_SEED,
    SOLVERS,
    TRACTION_STABLE_TIME,
    TRACTION_TIME,
)
from .._units import KMH, MM
from ._common import (
    NETCDF_SUFFIXES,
    PLOT_SUFFIXES,
    CliError,
    check_output_file,
    finite_float,
    int_in,
    nonnegative_float,
    positive_float,
    spall_flag,
    write_with_fallback,
)

#: A constant-speed run's duration when none is given, s.
CONSTANT_SPEED_DURATION_S = 1.0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate the vehicle and write the signals to a netCDF file",
        description="Simulate the railway vehicle with its traction gear drives (paper Section 2) and "
        "write gearbox accelerations, wheel-rail and mesh forces, speed and torque to netCDF. "
        "Negative values may be written '--flag -1e-3' or '--flag=-1e-3'.",
    )
    p.add_argument("--spall-length-mm", type=nonnegative_float, default=None, help="spall length along the face width, mm (0 or absent: healthy gear)")
    p.add_argument("--spall-width-mm", type=positive_float, default=DEFAULT_SPALL_SIZE / MM, help=f"spall width along the profile, mm (default {DEFAULT_SPALL_SIZE / MM:g})")
    p.add_argument("--spall-depth-mm", type=positive_float, default=DEFAULT_SPALL_SIZE / MM, help=f"spall depth, mm (default {DEFAULT_SPALL_SIZE / MM:g})")
    p.add_argument("--spall-on", choices=("pinion", "gear"), default="pinion")
    p.add_argument("--spall-tooth", type=int_in(0), default=0, help="index of the spalled tooth (0-based, as `railgear tvms --tooth`)")
    p.add_argument("--spall-wheelset", type=int_in(1), default=1, help="gearbox carrying the spall, numbered from the front as in the paper (default 1)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--speed-kmh", type=positive_float, default=None, help="constant speed, km/h")
    mode.add_argument("--traction", action="store_true", help="the paper's traction run (default)")
    p.add_argument("--start-speed-kmh", type=positive_float, default=None, help="traction run start speed, km/h (default: TractionRun's)")
    p.add_argument(
        "--motor-torque-nm",
        "--motor-torque",
        dest="motor_torque_nm",
        type=finite_float,
        default=None,
        help="constant-speed run only: torque per motor, N m (default: the motor curve at that speed)",
    )
    p.add_argument("--duration-s", "--duration", dest="duration_s", type=positive_float, default=None, help="simulated time, s (traction: stable 5 s + rest)")
    p.add_argument("--track", default="none", help="track spectrum name in railgear_jax.TRACK_SPECTRA ('none', the default: smooth track)")
    p.add_argument("--seed", type=int_in(0, MAX_SEED), default=0, help="random seed of the track sample")
    p.add_argument("--sample-rate-hz", "--sample-rate", dest="sample_rate_hz", type=positive_float, default=DEFAULT_SAMPLE_RATE, help=f"output rate, Hz (default {DEFAULT_SAMPLE_RATE:g})")
    p.add_argument("--dt-s", "--dt", dest="dt_s", type=positive_float, default=DEFAULT_STEP, help=f"integration step, s (default {DEFAULT_STEP:g})")
    p.add_argument("--solver", choices=SOLVERS, default=DEFAULT_SOLVER)
    p.add_argument("--dtype", choices=DTYPES, default=DTYPES[0], help=f"floating-point precision (default {DTYPES[0]})")
    p.add_argument("--plot", default=None, metavar="IMAGE", help=f"also write a quick-look plot ({', '.join(PLOT_SUFFIXES)})")
    p.add_argument("--out", required=True, help=f"output netCDF file ({', '.join(NETCDF_SUFFIXES)})")
    p.set_defaults(func=main, check=check_arguments, validate=validate_arguments)


def check_arguments(args: argparse.Namespace) -> None:
    """Combinations the parser cannot see and the output paths; no JAX, no model built."""
    if args.speed_kmh is None:
        if args.motor_torque_nm is not None:
            raise CliError(
                "--motor-torque-nm",
                f"applies to a constant-speed run (--speed-kmh) only; a traction run drives the motors along "
                f"their curve, so {args.motor_torque_nm:g} N m would be ignored",
            )
    elif args.start_speed_kmh is not None:
        raise CliError("--start-speed-kmh", "applies to a traction run only; a constant-speed run holds --speed-kmh")
    if args.spall_length_mm is None:
        for flag, given in (("--spall-tooth", args.spall_tooth != 0), ("--spall-on", args.spall_on != "pinion")):
            if given:
                raise CliError(flag, "describes a spall: give --spall-length-mm too")
    check_output_file(args.out, "--out", NETCDF_SUFFIXES)
    if args.plot is not None:
        check_output_file(args.plot, "--plot", PLOT_SUFFIXES)
        if str(args.plot) == str(args.out):
            raise CliError("--plot", "is the same file as --out")


#: The flag of a library message, by the parameter it starts with (first match).
_MESSAGE_FLAGS = (
    ("ConstantSpeed.motor_torque", "--motor-torque-nm"),
    ("ConstantSpeed.speed", "--speed-kmh"),
    ("ConstantSpeed.duration", "--duration-s"),
    ("TractionRun.start_speed", "--start-speed-kmh"),
    ("TractionRun", "--duration-s"),
    ("spall_wheelset", "--spall-wheelset"),
    ("sample_rate", "--sample-rate-hz"),
    ("dt", "--dt-s"),
    ("unknown track spectrum", "--track"),
    ("track", "--track"),
)
_SPALL_FLAGS = {
    "length": "--spall-length-mm",
    "width": "--spall-width-mm",
    "depth": "--spall-depth-mm",
    "tooth": "--spall-tooth",
    "active flank": "--spall-width-mm",
}


def _flag_of(message: str) -> str | None:
    if message.startswith(("spall ", "Spall.")):
        return spall_flag(message, _SPALL_FLAGS)
    return next((flag for head, flag in _MESSAGE_FLAGS if message.startswith(head)), None)


def validate_arguments(args: argparse.Namespace) -> None:
    """The vehicle, scenario, spall and run settings `main` simulates, through the library's
    own checks (`validate_inputs`): a refusal is the library's message under the flag it
    names. Nothing is compiled but the healthy stiffness table the step's stability limit
    needs (`max_stable_step`)."""
    from ..simulation._validate import validate_inputs

    try:
        vehicle, scenario, spall = _model(args)
        validate_inputs(
            vehicle, scenario, spall, sample_rate=args.sample_rate_hz, dt=args.dt_s, track=args.track,
            spall_wheelset=args.spall_wheelset,
        )
    except (ValueError, TypeError) as e:
        raise CliError(_flag_of(str(e)), str(e)) from None


def _model(args):
    """(Vehicle(), the scenario, the spall or None) of the run."""
    from ..vehicle._vehicle import Vehicle

    return Vehicle(), _scenario(args), _spall(args)


def _scenario(args):
    from ..vehicle._scenario import ConstantSpeed, TractionRun

    if args.speed_kmh is not None:
        duration = CONSTANT_SPEED_DURATION_S if args.duration_s is None else args.duration_s
        return ConstantSpeed(speed=args.speed_kmh * KMH, duration=duration, motor_torque=args.motor_torque_nm)
    start = {} if args.start_speed_kmh is None else {"start_speed": args.start_speed_kmh * KMH}
    stable, traction = _traction_periods(args)
    return TractionRun(**start, stable_time=stable, traction_time=traction)


def _traction_periods(args) -> tuple[float, float]:
    """(stable, full-traction) periods of the traction run, s: the paper's without --duration-s;
    with it, the paper's stable period (or the whole run if shorter) and the rest."""
    if args.duration_s is None:
        return TRACTION_STABLE_TIME, TRACTION_TIME
    stable = min(TRACTION_STABLE_TIME, args.duration_s)
    return stable, args.duration_s - stable


def _spall(args):
    from ..gear._spall import Spall

    if args.spall_length_mm is None or args.spall_length_mm == 0:
        return None
    return Spall(
        length=args.spall_length_mm * MM,
        width=args.spall_width_mm * MM,
        depth=args.spall_depth_mm * MM,
        tooth=args.spall_tooth,
        on=args.spall_on,
    )


def main(args: argparse.Namespace) -> int:
    from ..simulation import simulate

    vehicle, scenario, spall = _model(args)
    ds = simulate(
        vehicle,
        scenario,
        spall,
        track=args.track,
        seed=args.seed,
        sample_rate=args.sample_rate_hz,
        dt=args.dt_s,
        spall_wheelset=args.spall_wheelset,
        solver=args.solver,
        dtype=args.dtype,
        progress=True,
    )
    ds.attrs["spall_mm"] = "none" if spall is None else f"{args.spall_length_mm} x {args.spall_width_mm} x {args.spall_depth_mm}"
    ds.attrs["spall_wheelset"] = args.spall_wheelset
    # a path checked before the run can still fail after it (disk full, directory gone)
    out = write_with_fallback(args.out, lambda p: ds.to_netcdf(p, engine="h5netcdf"), "netCDF result")
    print(f"wrote {out}: {ds.sizes['time']} samples, status {int(ds.status.max())}")
    if args.plot:
        plot = write_with_fallback(args.plot, lambda p: quick_look(ds, p), "plot")
        print(f"wrote {plot}")
    return 0


def quick_look(ds, path: str) -> None:
    """Speed, gearbox 1 accelerations and mesh force against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = ds.time.values
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    try:
        ax[0].plot(t, ds.speed.values / KMH)
        ax[0].set_ylabel("speed (km/h)")
        ax[1].plot(t, ds.gearbox_acc_z.isel(wheelset=0).values, lw=0.3)
        ax[1].set_ylabel("gearbox 1 acc z (m/s²)")
        ax[2].plot(t, ds.gearbox_acc_x.isel(wheelset=0).values, lw=0.3)
        ax[2].set_ylabel("gearbox 1 acc x (m/s²)")
        ax[3].plot(t, ds.mesh_force.isel(wheelset=0).values * 1e-3, lw=0.3)
        ax[3].set_ylabel("mesh force 1 (kN)")
        ax[3].set_xlabel("time (s)")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:  # a failed write is retried elsewhere (write_with_fallback): no figure left open
        plt.close(fig)
