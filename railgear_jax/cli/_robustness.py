"""`railgear robustness`: which findings survive the assumptions (sensitivities, calibration, global study, comparison)."""

from __future__ import annotations

import argparse
import pathlib

from ._common import check_output_dir


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "robustness",
        help="local sensitivities of the findings, the calibration against the paper, the comparison at both",
        description="How the paper's findings depend on the assumptions the paper does not give: the local "
        "sensitivities of the findings the short forms measure (sensitivities.csv, tornado_<finding>.png), "
        "the calibration of the leading assumptions to the paper's sizes (calibration.json, calibration.csv), a global "
        "study of the leading six through the sweep engine (global.csv, global_indices.png) and every "
        "finding's verdict at the defaults and at the calibrated values with whether it holds across the plausible "
        "ranges to first order, one at a time and globally (comparison.csv). Finished stages found in --out are reused, "
        "so an interrupted run resumes. Progress goes to stderr.",
    )
    p.add_argument("--out", type=pathlib.Path, default=None,
                   help="output folder (default: results/robustness, or results/robustness-quick with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="short form: the six leading assumptions, the stored calibration, 8 global design points and "
                   "reproduce's quick form at the defaults and at the calibrated values (the full form: every physical "
                   "Vehicle assumption, the calibration run again, 64 global design points and the paper's full run at both)")
    p.add_argument("--force", action="store_true", help="recompute every stage even if its files are in --out")
    p.set_defaults(func=main, check=check_arguments)


def _out(args) -> pathlib.Path:
    return args.out if args.out is not None else pathlib.Path("results/robustness-quick" if args.quick else "results/robustness")


def check_arguments(args: argparse.Namespace) -> None:
    """The output folder (can be made and written); no JAX."""
    check_output_dir(_out(args), "--out")


def main(args: argparse.Namespace) -> int:
    from .._io import OutputDir
    from ..study.robustness import FULL, QUICK, robustness

    out = OutputDir(_out(args), "railgear-robustness-")
    result = robustness(out, QUICK if args.quick else FULL, force=args.force, progress=True)
    for r in result["comparison"]:
        print(f"#{r['row']} {r['finding']}: defaults {r['verdict_defaults']}, calibrated {r['verdict_calibrated']}; "
              f"across the ranges (first order): {r['holds across the plausible ranges? (first order)']}; "
              f"at every range end (one at a time): {r['holds at every range end? (one at a time)']}; "
              f"global: {r['holds across the plausible ranges? (global)']}")
    print(f"wrote sensitivities, tornado plots, calibration, global study and comparison to {out.where()}")
    return 0
