"""`railgear tvms`: the paper's TVMS study (Figs. 4-6), or one spall's summary as JSON."""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

from .._defaults import DEFAULT_SPALL_SIZE, MIN_POINTS_PER_MESH

_DEFAULT_MM = DEFAULT_SPALL_SIZE * 1e3


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tvms",
        help="mesh stiffness of a spalled gear pair (paper Figs. 4-6, or one case)",
        description=__doc__,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--out", type=pathlib.Path, help="folder for the study's PNG, netCDF and CSV files")
    p.add_argument("--spall-length-mm", type=float, help="one case: spall length along the face width, mm")
    p.add_argument("--spall-width-mm", type=float, default=_DEFAULT_MM, help="one case: spall width along the profile, mm")
    p.add_argument("--spall-depth-mm", type=float, default=_DEFAULT_MM, help="one case: spall depth, mm")
    p.add_argument("--spall-position-mm", type=float, default=None, help="radius of the spall centre, mm (default: pitch circle)")
    p.add_argument("--tooth", type=int, default=0, help="index of the spalled tooth")
    p.add_argument("--on", choices=("pinion", "gear"), default="pinion", help="which gear carries the spall")
    p.add_argument("--json", type=pathlib.Path, help="one case: write the summary and the curve here")
    p.add_argument("--points-per-mesh", type=int, default=64, help="samples per mesh period")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..study import _tvms_study as study
    from ..gear._spall import Spall

    if args.points_per_mesh < MIN_POINTS_PER_MESH:
        raise SystemExit(
            f"railgear tvms: --points-per-mesh must be >= {MIN_POINTS_PER_MESH}, got {args.points_per_mesh} "
            "(the table must resolve the switches between double and single tooth contact)"
        )
    if args.spall_length_mm is not None or args.json is not None:
        if args.spall_length_mm is None or args.json is None:
            raise SystemExit("one case needs both --spall-length-mm and --json FILE")
        pos = None if args.spall_position_mm is None else args.spall_position_mm * 1e-3
        try:
            spall = Spall(args.spall_length_mm * 1e-3, args.spall_width_mm * 1e-3, args.spall_depth_mm * 1e-3, pos, args.tooth, args.on)
            res = study.one_case(spall, points_per_mesh=args.points_per_mesh)
        except (ValueError, TypeError) as e:
            raise SystemExit(f"railgear tvms: {e}")
        res["spall_mm"] = dict(length=args.spall_length_mm, width=args.spall_width_mm, depth=args.spall_depth_mm, position=args.spall_position_mm, tooth=args.tooth, on=args.on)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res))
        print(
            f"mean {res['mean']:.4e} N/m, min {res['min']:.4e}, max {res['max']:.4e}; loss at the spall "
            f"{res['max_loss']:.4e} N/m ({100 * res['max_relative_loss']:.3f} %) over {math.degrees(res['loss_extent']):.2f} deg"
            f" -> {args.json}"
        )
        return 0
    out = args.out or pathlib.Path("results/tvms")
    t0 = time.perf_counter()
    print(f"railgear tvms: paper Figs. 4-6 -> {out}/", file=sys.stderr)
    rows = study.run_study(out, points_per_mesh=args.points_per_mesh)
    print(f"{'study':<12} {'L mm':>5} {'W mm':>5} {'D mm':>5} {'max loss N/m':>13} {'loss %':>7} {'extent deg':>10}")
    for r in rows:
        print(
            f"{r['study']:<12} {r['length_mm']:5.1f} {r['width_mm']:5.1f} {r['depth_mm']:5.1f} "
            f"{r['max_loss_N_per_m']:13.4e} {r['max_loss_percent']:7.3f} {r['loss_extent_deg']:10.2f}"
        )
    print(f"wrote fig4_length.png fig5_width.png fig6_depth.png tvms_study.nc tvms_loss_table.csv in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
