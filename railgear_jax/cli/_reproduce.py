"""`railgear reproduce`: the paper's Section 4 study (Figs. 4-6, 8-14, summary.json) in one command."""

from __future__ import annotations

import argparse
import pathlib

from ._common import CliError, check_output_dir, check_toml_file


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="the paper's study: Figs. 4-6 and 8-14 (PNG + data) and summary.json",
        description="Reproduce the paper's Section 4: the TVMS study (Figs. 4-6) and the traction-run study "
        "(Figs. 8-14: indicators vs spall length, crest factor through the run with and without track "
        "irregularity, spectrograms, time histories, high-pass filtered indicators), each figure as PNG with "
        "its data beside it, and summary.json with every number behind them. Finished stages found in --out "
        "(same configuration and vehicle) are reused, so an interrupted run resumes. Progress goes to stderr; "
        "the last lines say whether the paper's headline finding (Fig. 8) holds. If writing into --out fails during the run "
        "(the disk filled, the folder went away), that file and all after it go to a fresh folder railgear-reproduce-* in "
        "the system's temporary directory; stderr and the last line name it.",
    )
    p.add_argument("--out", type=pathlib.Path, default=None, help="output folder (default: results/reproduce, or results/reproduce-quick with --quick)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="short form: spall lengths 0, 10, 20 mm, 0.5 s stable at 68 km/h + 2.5 s traction (the end of the "
        "paper's run), 10 kHz output (about 70 s of CPU on a 2-core machine; the full study, from 10 km/h, "
        "takes 6-12 minutes there)",
    )
    p.add_argument(
        "--vehicle-spec",
        type=pathlib.Path,
        default=None,
        metavar="FILE.toml",
        help="study another vehicle: a TOML table of dotted Vehicle parameter paths -> values in SI "
        "(e.g. kzp = 1.2e6, \"gear.face_width\" = 0.03), applied to Vehicle()",
    )
    p.add_argument("--force", action="store_true", help="recompute every stage even if its files are in --out")
    p.set_defaults(func=main, check=check_arguments, validate=validate_arguments)


def _out(args) -> pathlib.Path:
    return args.out if args.out is not None else pathlib.Path("results/reproduce-quick" if args.quick else "results/reproduce")


def check_arguments(args: argparse.Namespace) -> None:
    """The spec file (exists, is TOML) and the output folder (can be made and written); no JAX."""
    if args.vehicle_spec is not None:
        check_toml_file(args.vehicle_spec, "--vehicle-spec")
    check_output_dir(_out(args), "--out")


def _vehicle(args: argparse.Namespace):
    """The spec's vehicle (None: `Vehicle()`), built and checked by the library
    (`vehicle_from_spec`); a refusal is its message under --vehicle-spec."""
    if args.vehicle_spec is None:
        return None
    from ..study.reproduce import vehicle_from_spec

    try:
        return vehicle_from_spec(args.vehicle_spec)
    except (ValueError, TypeError) as e:
        raise CliError("--vehicle-spec", str(e)) from None


def validate_arguments(args: argparse.Namespace) -> None:
    """The vehicle spec's values, by the library, before anything is compiled."""
    _vehicle(args)


def main(args: argparse.Namespace) -> int:
    vehicle = _vehicle(args)
    from .._io import OutputDir
    from ..study.reproduce import FULL, QUICK, reproduce

    out = OutputDir(_out(args), "railgear-reproduce-")
    summary = reproduce(out, QUICK if args.quick else FULL, vehicle=vehicle, force=args.force, progress=True)
    for line in summary["headline"]:
        print(line)
    print(f"wrote {len(summary['figures'])} figures, their data and summary.json to {out.where()} in {summary['timings_s']['total_s']:.0f} s")
    return 0
