"""`railgear tvms`: the paper's TVMS study (Figs. 4-6), or one spall's summary as JSON.

Order of the checks: the arguments (type, finiteness, range: while parsing), their
combinations and the output paths (without JAX), then the spall against the gear pair by
the library's own check (`validate_spalls`, nothing compiled); only then the computation.
Any failure is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

from .._defaults import DEFAULT_POINTS_PER_MESH, DEFAULT_SPALL_SIZE, MIN_POINTS_PER_MESH
from .._units import MM
from ._common import (
    JSON_SUFFIXES,
    CliError,
    check_output_dir,
    check_output_file,
    int_in,
    nonnegative_float,
    positive_float,
    spall_flag,
    write_with_fallback,
)

_DEFAULT_MM = DEFAULT_SPALL_SIZE / MM
#: The study's folder when --out is not given.
DEFAULT_OUT = pathlib.Path("results/tvms")
_ONE_CASE_FLAGS = ("--spall-width-mm", "--spall-depth-mm", "--spall-position-mm", "--tooth", "--on")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tvms",
        help="mesh stiffness of a spalled gear pair (paper Figs. 4-6, or one case)",
        description=__doc__,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--out", type=pathlib.Path, default=None, help=f"study: folder for the PNG, netCDF and CSV files (default {DEFAULT_OUT})")
    p.add_argument("--spall-length-mm", type=nonnegative_float, default=None, help="one case: spall length along the face width, mm (0: healthy)")
    p.add_argument("--spall-width-mm", type=positive_float, default=None, help=f"one case: spall width along the profile, mm (default {_DEFAULT_MM:g})")
    p.add_argument("--spall-depth-mm", type=positive_float, default=None, help=f"one case: spall depth, mm (default {_DEFAULT_MM:g})")
    p.add_argument("--spall-position-mm", type=positive_float, default=None, help="one case: radius of the spall centre, mm (default: pitch circle)")
    p.add_argument("--tooth", type=int_in(0), default=None, help="one case: index of the spalled tooth (default 0)")
    p.add_argument("--on", choices=("pinion", "gear"), default=None, help="one case: which gear carries the spall (default pinion)")
    p.add_argument("--json", type=pathlib.Path, default=None, help=f"one case: write the summary and the curve here ({', '.join(JSON_SUFFIXES)})")
    p.add_argument(
        "--points-per-mesh",
        type=int_in(MIN_POINTS_PER_MESH),
        default=DEFAULT_POINTS_PER_MESH,
        help=f"samples per mesh period (>= {MIN_POINTS_PER_MESH}: the table must resolve the switches "
        "between double and single tooth contact)",
    )
    p.set_defaults(func=run, check=check_arguments, validate=validate_arguments)


def _given(args, flag: str) -> bool:
    return getattr(args, flag.lstrip("-").replace("-", "_")) is not None


def check_arguments(args: argparse.Namespace) -> None:
    """Which mode, and its output path (writable, right kind); no JAX, nothing computed."""
    one_case = args.spall_length_mm is not None or args.json is not None
    if not one_case:
        for flag in _ONE_CASE_FLAGS:
            if _given(args, flag):
                raise CliError(flag, "describes one case: give --spall-length-mm and --json FILE too")
        check_output_dir(DEFAULT_OUT if args.out is None else args.out, "--out")
        return
    if args.spall_length_mm is None:
        raise CliError("--spall-length-mm", "one case needs it (with --json FILE)")
    if args.json is None:
        raise CliError("--json", "one case needs the output file (with --spall-length-mm)")
    if args.out is not None:
        raise CliError("--out", "is the study's folder; one case (--spall-length-mm) writes only --json")
    check_output_file(args.json, "--json", JSON_SUFFIXES)


def validate_arguments(args: argparse.Namespace) -> None:
    """One case's spall against `GearPair()`, by the library's check (`_spall`)."""
    if args.json is not None:
        _spall(args)


def _mm(size):
    """A spall size flag's value, mm: as given or the default."""
    return _DEFAULT_MM if size is None else size


_SPALL_FLAGS = {
    "length": "--spall-length-mm",
    "width": "--spall-width-mm",
    "depth": "--spall-depth-mm",
    "position": "--spall-position-mm",
    "tooth": "--tooth",
    "active flank": "--spall-width-mm/--spall-position-mm",
}


def _spall(args):
    """The one case's Spall (SI), its tooth and sizes checked against the gear pair by
    `validate_spalls`; a refusal is the library's message under the flag it names."""
    from ..gear._geometry import GearPair
    from ..gear._spall import Spall, validate_spalls

    on = args.on or "pinion"
    tooth = 0 if args.tooth is None else args.tooth
    pair = GearPair()
    width, depth = _mm(args.spall_width_mm), _mm(args.spall_depth_mm)
    pos = None if args.spall_position_mm is None else args.spall_position_mm * MM
    try:
        spall = Spall(args.spall_length_mm * MM, width * MM, depth * MM, pos, tooth, on)
        validate_spalls(pair, (spall,))
    except (ValueError, TypeError) as e:
        raise CliError(spall_flag(str(e), _SPALL_FLAGS), str(e)) from None
    return spall, dict(length=args.spall_length_mm, width=width, depth=depth, position=args.spall_position_mm, tooth=tooth, on=on)


def run(args) -> int:
    from ..study import _tvms_study as study

    if args.json is not None:
        spall, spall_mm = _spall(args)
        res = study.one_case(spall, points_per_mesh=args.points_per_mesh)
        res["spall_mm"] = spall_mm
        text = json.dumps(res)
        path = write_with_fallback(args.json, lambda p: p.write_text(text), "summary")
        print(
            f"mean {res['mean']:.4e} N/m, min {res['min']:.4e}, max {res['max']:.4e}; loss at the spall "
            f"{res['max_loss']:.4e} N/m ({100 * res['max_relative_loss']:.3f} %) over {math.degrees(res['loss_extent']):.2f} deg"
            f" -> {path}"
        )
        return 0
    from .._io import OutputDir

    out = OutputDir(DEFAULT_OUT if args.out is None else args.out, "railgear-tvms-")
    t0 = time.perf_counter()
    print(f"railgear tvms: paper Figs. 4-6 -> {out.path}/", file=sys.stderr)
    rows = study.run_study(out, points_per_mesh=args.points_per_mesh)
    print(f"{'study':<12} {'L mm':>5} {'W mm':>5} {'D mm':>5} {'max loss N/m':>13} {'loss %':>7} {'extent deg':>10}")
    for r in rows:
        print(
            f"{r['study']:<12} {r['length_mm']:5.1f} {r['width_mm']:5.1f} {r['depth_mm']:5.1f} "
            f"{r['max_loss_N_per_m']:13.4e} {r['max_loss_percent']:7.3f} {r['loss_extent_deg']:10.2f}"
        )
    print(
        f"wrote fig4_length.png fig5_width.png fig6_depth.png tvms_study.nc tvms_loss_table.csv/.json to {out.where()} "
        f"in {time.perf_counter() - t0:.1f} s",
        file=sys.stderr,
    )
    return 0
