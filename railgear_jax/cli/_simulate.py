"""`railgear simulate`: one run of the vehicle to a netCDF file (km/h and mm at this edge only)."""

from __future__ import annotations

import argparse

from ..simulation._simulate import DEFAULT_STEP


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate the vehicle and write the signals to a netCDF file",
        description="Simulate the railway vehicle with its traction gear drives (paper Section 2) and "
        "write gearbox accelerations, wheel-rail and mesh forces, speed and torque to netCDF.",
    )
    p.add_argument("--spall-length-mm", type=float, default=None, help="spall length along the face width, mm")
    p.add_argument("--spall-width-mm", type=float, default=4.0, help="spall width along the profile, mm (default 4)")
    p.add_argument("--spall-depth-mm", type=float, default=4.0, help="spall depth, mm (default 4)")
    p.add_argument("--spall-on", choices=("pinion", "gear"), default="pinion")
    p.add_argument("--spall-tooth", type=int, default=0)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--speed-kmh", type=float, default=None, help="constant speed, km/h")
    mode.add_argument("--traction", action="store_true", help="the paper's traction run (default)")
    p.add_argument("--start-speed-kmh", type=float, default=10.0, help="traction run start speed, km/h")
    p.add_argument("--motor-torque", type=float, default=None, help="constant-speed motor torque, N m (default: motor curve)")
    p.add_argument("--duration", type=float, default=None, help="simulated time, s (traction: stable 5 s + rest)")
    p.add_argument("--track", default="none", help="track spectrum name (see railgear_jax.TRACK_SPECTRA) or 'none'")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sample-rate", type=float, default=10_000.0, help="output rate, Hz")
    p.add_argument("--dt", type=float, default=DEFAULT_STEP, help="integration step, s")
    p.add_argument("--solver", choices=("scan", "diffrax"), default="scan")
    p.add_argument("--plot", default=None, metavar="PNG", help="also write a quick-look plot")
    p.add_argument("--out", required=True, help="output netCDF file")
    p.set_defaults(func=main)


def _scenario(args):
    from ..vehicle._scenario import ConstantSpeed, TractionRun

    if args.speed_kmh is not None:
        if not args.speed_kmh > 0:
            raise SystemExit(f"--speed-kmh must be > 0, got {args.speed_kmh}")
        return ConstantSpeed(
            speed=args.speed_kmh / 3.6, time=1.0 if args.duration is None else args.duration, motor_torque_set=args.motor_torque
        )
    if args.duration is None:
        return TractionRun(start_speed=args.start_speed_kmh / 3.6)
    stable = min(5.0, args.duration)
    return TractionRun(start_speed=args.start_speed_kmh / 3.6, stable_time=stable, traction_time=args.duration - stable)


def main(args: argparse.Namespace) -> int:
    from ..simulation._simulate import simulate
    from ..gear._spall import Spall
    from ..vehicle._vehicle import Vehicle

    if args.duration is not None and not args.duration > 0:
        raise SystemExit(f"--duration must be > 0 s, got {args.duration}")
    try:
        spall = None
        if args.spall_length_mm is not None and args.spall_length_mm > 0:
            spall = Spall(
                length=args.spall_length_mm * 1e-3,
                width=args.spall_width_mm * 1e-3,
                depth=args.spall_depth_mm * 1e-3,
                tooth=args.spall_tooth,
                on=args.spall_on,
            )
        ds = simulate(
            Vehicle(),
            _scenario(args),
            spall,
            track=args.track,
            seed=args.seed,
            sample_rate=args.sample_rate,
            dt=args.dt,
            solver=args.solver,
            progress=True,
        )
    except ValueError as err:
        raise SystemExit(f"railgear simulate: {err}") from None
    ds.attrs["spall_mm"] = "none" if spall is None else f"{args.spall_length_mm} x {args.spall_width_mm} x {args.spall_depth_mm}"
    ds.to_netcdf(args.out, engine="h5netcdf")
    print(f"wrote {args.out}: {ds.sizes['time']} samples, status {int(ds.status.max())}")
    if args.plot:
        quick_look(ds, args.plot)
        print(f"wrote {args.plot}")
    return 0


def quick_look(ds, path: str) -> None:
    """Speed, gearbox 1 accelerations and mesh force against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = ds.time.values
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, ds.speed.values * 3.6)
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
    plt.close(fig)
