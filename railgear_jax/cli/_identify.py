"""`railgear identify`: spall size from a gearbox-housing vibration record (mm at this edge only)."""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys

from ._common import (
    PLOT_SUFFIXES,
    CliError,
    check_output_dir,
    check_output_file,
    check_track_name,
    int_in,
    write_with_fallback,
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify",
        help="identify the spall size from gearbox vibration records",
        description="Fit the simulator to constant-speed records of gearbox-housing acceleration "
        "(netCDF as written by 'railgear simulate', or CSV with columns time_s, acc_z_<w>_m_s2, "
        "speed_m_s; units from the name suffixes: _ms, _mm_s2, _g, _km_h; docs/identification.md) "
        "and report the spall length (and width, depth) with 95 % intervals. One record with "
        "--out RESULT.json; many (files, directories, glob patterns) with --out DIR: DIR/<record>.json "
        "per record and DIR/summary.csv, resumed by the same command (records done are skipped). "
        "Exit status 0, or 1 when a record failed (its row says why), 2 for a usage or input error.",
    )
    p.add_argument("records", nargs="+", metavar="RECORD", help="record files (.nc or .csv), directories of them, or glob patterns")
    p.add_argument("--unknowns", default="length", help="comma-separated subset of length,width,depth (default length)")
    p.add_argument("--wheelset", default="auto", help="'auto' (default): test every drive whose housing the record holds "
                   "and report the spalled one; or the suspected drive 1..4, numbered from the front as in the paper")
    p.add_argument("--housings", default=None, help="'all' to use every housing in the record (default: each tested drive's own)")
    p.add_argument("--track-class", default=None, help="track class of the line (informative: the track's response is "
                   "estimated from the record's own revolution-to-revolution scatter)")
    p.add_argument("--vehicle-nuisance", default="", metavar="NAMES",
                   help="comma-separated ASSUMPTIONS entries of the Vehicle to estimate with the spall, each within its "
                   "plausible range (e.g. coupling_torsional_stiffness; `vehicle_sensitivity` ranks them for a record), "
                   "or 'leading': the four that move the features most (LEADING_VEHICLE_NUISANCE)")
    p.add_argument("--iterations", type=int, default=10, help="Levenberg-Marquardt iterations (default 10)")
    p.add_argument("--model-drift", action="store_true", help="also weigh each feature by the model's own drift "
                   "(the other drives' beating cross-talk; see docs/identification.md)")
    p.add_argument("--out", required=True, help="RESULT.json (one record) or a directory (many)")
    p.add_argument("--plot", nargs="?", const=True, default=None, metavar="FIG",
                   help="one record: figure FIG (measured vs fitted features, the length's profile); with --out DIR: "
                   "the estimates with their intervals per record, DIR/summary.png (or FIG)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int_in(1), default=None, metavar="N",
                       help="with --out DIR: identify on a local Dask cluster of N single-threaded worker processes")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="with --out DIR: identify on the Dask cluster of this scheduler (tcp://host:8786 or its scheduler file)")
    p.add_argument("--batch", type=int_in(1), default=None, metavar="N",
                   help="with --out DIR: records per program call (default 4 here, 1 on workers)")
    p.add_argument("--jax-cache", default=None, metavar="DIR",
                   help="with --out DIR: the persistent XLA compilation cache (default $JAX_COMPILATION_CACHE_DIR, else OUT/.jax_cache)")
    p.add_argument("--quiet", action="store_true", help="with --out DIR: no progress on stderr")
    p.set_defaults(func=main, check=check_arguments)


_MANY_ONLY = ("workers", "scheduler", "batch", "jax_cache")


def _parse(args):
    unknowns = tuple(u.strip() for u in args.unknowns.split(",") if u.strip())
    from ..identification._identify import UNKNOWNS

    bad = [u for u in unknowns if u not in UNKNOWNS]
    if bad or "length" not in unknowns:
        raise CliError("--unknowns", f"{args.unknowns!r}: give a comma-separated subset of {','.join(UNKNOWNS)} including length")
    from ..identification._drives import check_wheelset

    try:
        wheelset = check_wheelset(args.wheelset)
    except ValueError as e:
        raise CliError("--wheelset", str(e)) from None
    if args.housings not in (None, "all"):
        raise CliError("--housings", f"must be 'all' or omitted, got {args.housings!r}")
    if args.iterations < 1:
        raise CliError("--iterations", f"must be >= 1, got {args.iterations}")
    if args.track_class is not None:
        check_track_name(args.track_class, "--track-class")
    from ..identification._priors import DEFAULT_NUISANCE, check_nuisance, parse_vehicle_nuisance

    extra = parse_vehicle_nuisance(args.vehicle_nuisance)
    args.nuisance = DEFAULT_NUISANCE + extra
    if extra:
        from ..vehicle._vehicle import Vehicle

        try:
            check_nuisance(args.nuisance, Vehicle())
        except ValueError as e:
            raise CliError("--vehicle-nuisance", str(e)) from None
    return unknowns, wheelset


def single(args) -> bool:
    """One record into RESULT.json (today's form), or many into a directory: --out's suffix says."""
    return pathlib.Path(args.out).suffix.lower() == ".json"


def _checked(args):
    """(unknowns, wheelset, record files) after the flags, every output path (suffix, writability) and the
    records' existence are checked: all before anything compiles."""
    from ..identification._files import expand_records
    from ..identification._record import RecordError

    unknowns, wheelset = _parse(args)
    out = pathlib.Path(args.out)
    if single(args):
        if len(args.records) != 1 or not os.path.isfile(args.records[0]):
            try:
                records = expand_records(args.records)
            except RecordError as e:
                raise CliError(None, str(e)) from None
            if len(records) != 1:
                raise CliError("--out", f"{args.out!r} is one file; {len(records)} records need a directory (--out DIR)")
        for flag in _MANY_ONLY:
            if getattr(args, flag) is not None:
                raise CliError(f"--{flag.replace('_', '-')}", "needs --out DIR (many records); --out is one RESULT.json")
        check_output_file(out, "--out", (".json",))
        if args.plot is True:
            raise CliError("--plot", "give the figure's file (FIG.png) for one record")
        if args.plot is not None:
            check_output_file(args.plot, "--plot", PLOT_SUFFIXES)
        try:
            return unknowns, wheelset, expand_records(args.records)
        except RecordError as e:
            raise CliError(None, str(e)) from None
    if out.suffix and not out.is_dir():
        raise CliError("--out", f"{args.out!r} has suffix {out.suffix!r}; give RESULT.json (one record) or a directory (many records)")
    check_output_dir(out, "--out")
    if args.plot not in (None, True):
        check_output_file(args.plot, "--plot", PLOT_SUFFIXES)
    if args.jax_cache is not None:
        check_output_dir(args.jax_cache, "--jax-cache")
    try:
        return unknowns, wheelset, expand_records(args.records)
    except RecordError as e:
        raise CliError(None, str(e)) from None


def check_arguments(args: argparse.Namespace) -> None:
    """`_checked` before anything is compiled; the records' contents are checked in `main`."""
    _checked(args)


def main(args: argparse.Namespace) -> int:
    try:
        unknowns, wheelset, records = _checked(args)  # again, for a caller of main itself
        if not single(args):
            return _many(args, unknowns, wheelset, records)
    except (CliError, ValueError) as e:  # RecordError is a ValueError
        print(f"railgear identify: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    from ..identification._drives import drives_to_test
    from ..identification._files import load_record, sha256_file
    from ..identification._record import RecordError, check_record

    try:
        record = load_record(records[0])
        from ..vehicle._vehicle import Vehicle

        vehicle = Vehicle()
        for k in drives_to_test(record, wheelset):  # before anything compiles
            check_record(record, vehicle, k, varying=True)
    except (RecordError, ValueError) as e:
        print(f"railgear identify: {e}", file=sys.stderr)
        return 2
    from ..identification._identify import identify

    try:
        res = identify(record, vehicle, wheelset=wheelset, unknowns=unknowns, nuisance=args.nuisance, housings=args.housings,
                       iterations=args.iterations, model_drift=args.model_drift)
    except (RecordError, ValueError) as e:
        print(f"railgear identify: {e}", file=sys.stderr)
        return 2
    from ..identification._summary import result_json

    out = result_json(res, record=args.records[0], track_class=args.track_class,
                      model_drift=args.model_drift, sha256=sha256_file(records[0]))

    def write(p):
        with open(p, "w") as fh:
            json.dump(out, fh, indent=2)

    write_with_fallback(args.out, write, "result")
    from ..identification._drives import detection_threshold

    c = detection_threshold(len(res.drives))
    for k, t in out["drives"].items():
        lo, hi = t["interval_95_mm"]["length"]
        print(f"drive {k}: length {t['estimate_mm']['length']:.2f} mm [{lo:.2f}, {hi:.2f}], "
              f"{'detected' if t['detected'] else 'not detected'} (D(0) = {t['detection_statistic']:.1f}, threshold {c:.2f})")
    print("spalled drive: " + ("none detected" if res.wheelset is None else str(res.wheelset)))
    for u in res.unknowns:
        lo, hi = out["interval_95_mm"][u]
        print(f"{u}: {out['estimate_mm'][u]:.2f} mm, 95 % interval [{lo:.2f}, {hi:.2f}] mm")
    print(f"status: {res.status}; {'detected' if res.detected else 'not detected'}; {res.wall_s:.1f} s")
    if args.plot:
        write_with_fallback(args.plot, lambda p: plot(res, p), "figure")
    return 0


def _many(args, unknowns, wheelset, records) -> int:
    from .._cluster import ClusterError
    from ..identification._many import identify_many

    try:
        rep = identify_many(records, args.out, workers=args.workers, scheduler=args.scheduler, jax_cache=args.jax_cache,
                            batch=args.batch, progress=not args.quiet, plot=args.plot or False, track_class=args.track_class,
                            wheelset=wheelset, unknowns=unknowns, nuisance=args.nuisance, housings=args.housings,
                            iterations=args.iterations,
                            model_drift=args.model_drift)
    except ClusterError as e:
        print(f"railgear identify: cluster error: {e}", file=sys.stderr)
        return 2
    st = [r["status"] for r in rep.rows]
    n_id = sum(s not in ("refused", "error", "pending") for s in st)
    n_det = sum(r["detected"] is True for r in rep.rows)
    print(f"{len(st)} records: {n_id} identified ({n_det} detected), {st.count('refused')} refused, {rep.n_failed} failed; "
          f"{len(rep.computed)} computed, {len(rep.skipped)} already done; {rep.wall_s:.1f} s")
    print(f"summary: {rep.summary}" + (f"; figure: {rep.plot}" if rep.plot else ""))
    return 1 if rep.n_failed else 0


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
