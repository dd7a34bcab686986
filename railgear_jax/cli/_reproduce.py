"""`railgear reproduce`: the paper's Section 4 study (Figs. 4-6, 8-14, summary.json) in one command."""

from __future__ import annotations

import argparse
import pathlib


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce",
        help="the paper's study: Figs. 4-6 and 8-14 (PNG + data) and summary.json",
        description="Reproduce the paper's Section 4: the TVMS study (Figs. 4-6) and the traction-run study "
        "(Figs. 8-14: indicators vs spall length, crest factor through the run with and without track "
        "irregularity, spectrograms, time histories, high-pass filtered indicators), each figure as PNG with "
        "its data beside it, and summary.json with every number behind them. Finished stages found in --out "
        "(same configuration) are reused, so an interrupted run resumes. Progress goes to stderr.",
    )
    p.add_argument("--out", type=pathlib.Path, default=None, help="output folder (default: results/reproduce, or results/reproduce-quick with --quick)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="short form: spall lengths 0, 10, 20 mm, 1 s stable + 3 s traction (to ~20 km/h), 5 kHz output "
        "(about a minute on a 2-core CPU; the full study takes 6-12 minutes there)",
    )
    p.add_argument("--force", action="store_true", help="recompute every stage even if its files are in --out")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..study.reproduce._reproduce import FULL, QUICK, reproduce

    config = QUICK if args.quick else FULL
    out = args.out or pathlib.Path("results/reproduce-quick" if args.quick else "results/reproduce")
    try:
        summary = reproduce(out, config, force=args.force, progress=True)
    except ValueError as err:
        raise SystemExit(f"railgear reproduce: {err}") from None
    v = summary["last_record"]["vertical"]["smooth"]["max_length_change_percent"]
    L = summary["spall_length_mm"][-1]
    print(
        f"last {summary['last_record']['seconds']:g} s, smooth track, vertical, {L:g} mm vs healthy: "
        + ", ".join(f"{k} {v[k]:+.3f} %" for k in ("rms", "kurtosis", "crest_factor", "variance"))
    )
    print(f"wrote {len(summary['figures'])} figures, their data and summary.json to {out}/ in {summary['timings_s']['total_s']:.0f} s")
    return 0
