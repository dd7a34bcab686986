"""`railgear sweep SPEC --out STORE`: run or resume a sweep of cases into a store.

The spec is a TOML file (see docs/sweeps.md and examples/sweep_small.toml); flags
add to it or replace its entries, or make a whole spec without a file:

    railgear sweep examples/sweep_small.toml --out results/small
    railgear sweep --set duration_s=0.1 --grid spall_length_mm=0,4,8 --grid speed_kmh=40,60 --out results/flags

Started again with the same spec and --out, a killed sweep resumes where it stopped.

On many cores or machines (dask.distributed; each chunk one task, this process writes the store):

    railgear sweep spec.toml --out results/big --workers 8            # a LocalCluster of 8 processes
    railgear sweep spec.toml --out results/big --scheduler tcp://node1:8786   # an existing cluster

The workers share a persistent XLA compilation cache (--jax-cache, default STORE/.jax_cache),
so a program is compiled once. See docs/sweeps_cluster.md for SLURM.
Exit status: 0 done (failed cases are recorded in the store, and counted on stderr),
1 every case of the sweep was refused as invalid (the store holds no result), 2 spec or
store error (an --out that is a file or not writable is refused before any work; a full
disk stops the run with the completed chunks kept), 128 + signal when interrupted.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from ._common import CliError, check_input_file, check_output_dir, int_in


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="run (or resume) a sweep of cases into a store of indicators",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("spec", nargs="?", type=pathlib.Path, help="TOML sweep spec (optional when flags give the whole spec)")
    p.add_argument("--out", type=pathlib.Path, required=True, help="store directory (created; resumed if it holds this sweep)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE", help="a [sweep] setting, e.g. chunk_size=16")
    p.add_argument("--fixed", action="append", default=[], metavar="KEY=VALUE", help="a [fixed] parameter, e.g. spall_width_mm=4")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2", help="a [grid] axis, e.g. speed_kmh=40,60 (replaces a [[case]] list)")
    p.add_argument("--max-chunks", type=int, default=None, help="stop after computing this many chunks")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int_in(1), default=None, metavar="N", help="compute on a local Dask cluster of N single-threaded worker processes"
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="compute on the Dask cluster of this scheduler: its address (tcp://node1:8786) or its scheduler file",
    )
    p.add_argument(
        "--jax-cache", type=pathlib.Path, default=None, metavar="DIR", help="the workers' shared XLA compilation cache (default STORE/.jax_cache)"
    )
    p.set_defaults(func=run, check=check_arguments)


def check_arguments(args) -> None:
    """The spec file, the spec itself (checked by the library's own validators, before
    anything is compiled) and the store path."""
    if args.spec is not None:
        check_input_file(args.spec, "SPEC")
    check_output_dir(args.out, "--out")
    if args.jax_cache is not None:
        check_output_dir(args.jax_cache, "--jax-cache")
    from ..study.sweep._runner import check_run_options  # imports JAX: after the JAX-free checks

    try:
        check_run_options(args.max_chunks, args.workers, args.scheduler)
    except ValueError as e:
        raise CliError(None, str(e).removeprefix("run_sweep: ")) from None
    _spec(args)


def _spec(args):
    """The spec of the SPEC file and the flags. Raises CliError ("spec error: ...")."""
    from ..study.sweep import (
        SweepSpec,
        SweepSpecError,
        load_sweep_spec,
        spec_from_flags,
    )

    try:
        flags = spec_from_flags(args.grid, args.fixed, args.settings)
        if args.spec is not None:
            return load_sweep_spec(args.spec, overrides=flags)
        if flags:
            return SweepSpec.from_dict(flags)
        raise SweepSpecError("give a SPEC file or flags (--set, --fixed, --grid)")
    except SweepSpecError as e:
        raise CliError(None, f"spec error: {e}") from None


def run(args) -> int:
    from ..study.sweep import (
        SweepClusterError,
        SweepInterrupted,
        SweepStoreError,
        run_sweep,
    )

    spec = _spec(args)
    if not args.quiet:
        print(f"railgear sweep: {spec.n_cases} cases in {spec.n_chunks} chunks of up to {spec.lanes} -> {args.out}", file=sys.stderr)
    try:
        rep = run_sweep(
            spec,
            args.out,
            progress=not args.quiet,
            max_chunks=args.max_chunks,
            workers=args.workers,
            scheduler=args.scheduler,
            compilation_cache=args.jax_cache,
        )
    except SweepStoreError as e:
        print(f"railgear sweep: store error: {e}", file=sys.stderr)
        return 2
    except SweepClusterError as e:
        print(f"railgear sweep: cluster error: {e}", file=sys.stderr)
        return 2
    except SweepInterrupted as e:
        return 128 + e.signum
    if not args.quiet:
        state = "complete" if rep.complete else "incomplete (run again to continue)"
        print(
            f"railgear sweep: {state}; computed {len(rep.computed)} chunks, skipped {len(rep.skipped)} already done"
            f"{f', repaired {len(rep.repaired)}' if rep.repaired else ''}; {rep.n_failed} failed case(s); "
            f"{rep.wall_s:.1f} s -> {rep.store}",
            file=sys.stderr,
        )
    if rep.all_invalid:
        print(
            f"railgear sweep: every case ({rep.n_cases}) is invalid (status -10), nothing was simulated; first: {rep.first_invalid}",
            file=sys.stderr,
        )
        return 1
    return 0
