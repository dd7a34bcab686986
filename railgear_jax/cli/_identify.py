"""`railgear identify`: spall size from a gearbox-housing vibration record (mm at this edge only)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from ._common import CliError, check_track_name


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify",
        help="identify the spall size from a gearbox vibration record",
        description="Fit the simulator to a constant-speed record of gearbox-housing acceleration "
        "(netCDF as written by 'railgear simulate', or CSV with columns time_s, acc_z_<w>_m_s2, "
        "speed_m_s; units from the name suffixes: _ms, _mm_s2, _g, _km_h; docs/identification.md) "
        "and report the spall length (and width, depth) with 95 % intervals.",
    )
    p.add_argument("record", help="record file (.nc or .csv)")
    p.add_argument("--unknowns", default="length", help="comma-separated subset of length,width,depth (default length)")
    p.add_argument("--wheelset", type=int, default=1, help="suspected drive, numbered from the front as in the paper (default 1)")
    p.add_argument("--housings", default=None, help="'all' to use every housing in the record (default: the suspected drive's)")
    p.add_argument("--track-class", default=None, help="track class of the line (informative: the track's response is "
                   "estimated from the record's own revolution-to-revolution scatter)")
    p.add_argument("--iterations", type=int, default=10, help="Levenberg-Marquardt iterations (default 10)")
    p.add_argument("--model-drift", action="store_true", help="also weigh each feature by the model's own drift "
                   "(the other drives' beating cross-talk; see docs/identification.md)")
    p.add_argument("--out", required=True, help="RESULT.json")
    p.add_argument("--plot", default=None, metavar="PNG", help="figure: measured vs fitted features and the length's profile")
    p.set_defaults(func=main, check=check_arguments)


class _Refused(Exception):
    pass


def _writable(path: str, what: str) -> None:
    d = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise _Refused(f"{what} {path!r} is a directory; give a file name")
    if not os.path.isdir(d) or not os.access(d, os.W_OK):
        raise _Refused(f"{what} {path!r}: directory {d!r} does not exist or is not writable")


def _load(path: str):
    from ..identification._csv import read_record_csv
    from ..identification._record import RecordError

    if not os.path.isfile(path):
        raise _Refused(f"record {path!r} does not exist")
    if path.lower().endswith(".csv"):
        return read_record_csv(path)
    import xarray as xr

    try:
        return xr.open_dataset(path).load()
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad record file
        first = " ".join(str(e).split())[:120]
        raise RecordError(f"record {path!r} cannot be read as netCDF ({type(e).__name__}: {first})") from None


def _parse(args):
    unknowns = tuple(u.strip() for u in args.unknowns.split(",") if u.strip())
    from ..identification._identify import UNKNOWNS

    bad = [u for u in unknowns if u not in UNKNOWNS]
    if bad or "length" not in unknowns:
        raise _Refused(f"--unknowns {args.unknowns!r}: give a comma-separated subset of {','.join(UNKNOWNS)} including length")
    from ..vehicle._bodies import N_WHEELSETS

    if not 1 <= args.wheelset <= N_WHEELSETS:
        raise _Refused(f"--wheelset must be 1..{N_WHEELSETS}, got {args.wheelset}")
    if args.housings not in (None, "all"):
        raise _Refused(f"--housings must be 'all' or omitted, got {args.housings!r}")
    if args.iterations < 1:
        raise _Refused(f"--iterations must be >= 1, got {args.iterations}")
    if args.track_class is not None:
        check_track_name(args.track_class, "--track-class")
    return unknowns


def _checked(args) -> tuple[str, ...]:
    """The unknowns, after the flags, the output paths and the record's existence are checked."""
    unknowns = _parse(args)
    _writable(args.out, "--out")
    if args.plot:
        _writable(args.plot, "--plot")
    if not os.path.isfile(args.record):
        raise _Refused(f"record {args.record!r} does not exist")
    return unknowns


def check_arguments(args: argparse.Namespace) -> None:
    """`_checked` before JAX is imported; the record's contents are checked in `main`, before
    anything is compiled."""
    try:
        _checked(args)
    except _Refused as e:
        raise CliError(None, str(e)) from None


def main(args: argparse.Namespace) -> int:
    from ..identification._record import RecordError, check_record

    try:
        unknowns = _checked(args)  # again, for a caller of main itself
        record = _load(args.record)
        from ..vehicle._vehicle import Vehicle

        vehicle = Vehicle()
        check_record(record, vehicle, args.wheelset)  # before anything compiles
    except (_Refused, CliError, RecordError, ValueError) as e:
        print(f"railgear identify: {e}", file=sys.stderr)
        return 2
    from ..identification._identify import identify

    try:
        res = identify(record, vehicle, wheelset=args.wheelset, unknowns=unknowns, housings=args.housings,
                       iterations=args.iterations, model_drift=args.model_drift)
    except (RecordError, ValueError) as e:
        print(f"railgear identify: {e}", file=sys.stderr)
        return 2
    out = res.to_json()
    out["record"] = os.path.abspath(args.record)
    out["wheelset"] = args.wheelset
    out["track_class"] = args.track_class
    out["model_drift"] = args.model_drift
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)
    for u in res.unknowns:
        lo, hi = out["interval_95_mm"][u]
        print(f"{u}: {out['estimate_mm'][u]:.2f} mm, 95 % interval [{lo:.2f}, {hi:.2f}] mm")
    print(f"status: {res.status}; {'detected' if res.detected else 'not detected'} "
          f"(D(0) = {res.detection_statistic:.1f}, threshold 2.71); {res.wall_s:.1f} s")
    if args.plot:
        plot(res, args.plot)
    return 0


def plot(res, path: str) -> None:
    """Measured vs fitted features (with 2-sigma bars) and the length's profile likelihood."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    k = np.arange(len(res.feature_names))
    a.errorbar(k, res.measured, yerr=2 * res.sigma, fmt="o", ms=3, label="record (±2σ)")
    a.plot(k, res.fitted, "x", label="model at the estimate")
    a.set_yscale("log")
    step = max(len(k) // 12, 1)
    a.set_xticks(k[::step], [n.split(" ", 1)[1] for n in res.feature_names[::step]], rotation=45, fontsize=7)
    a.set_ylabel("TSA amplitude, m/s²")
    a.set_title("features")
    a.legend(fontsize=8)
    b.plot(1e3 * res.profile_length, res.profile_deviance, "o-")
    b.axhline(3.84, color="grey", ls="--", lw=0.8, label="95 % (3.84)")
    lo, hi = res.interval_95["length"]
    b.axvspan(1e3 * lo, 1e3 * hi, color="C1", alpha=0.2, label="95 % interval")
    b.set_xlabel("spall length, mm")
    b.set_ylabel("D(L) = loss - loss_min")
    b.set_title(f"profile likelihood; status {res.status}")
    b.set_ylim(0, max(10.0, min(float(np.max(res.profile_deviance)), 60.0)))
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
