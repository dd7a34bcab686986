"""The `railgear` command line: sub-commands are added by the modules that own them.

Exit status: 0 success, 2 a usage or input error (one line on stderr naming the
parameter), 130 interrupted; `railgear sweep` documents its own further codes.
"""

from __future__ import annotations

import sys

from ._common import EXIT_USAGE, Parser, report, run_command
from ._common import CliError as CliError

# Each entry is a module with `register(subparsers)`: one sub-command per owning module.
# These modules import only argparse and the standard library at module level, so that
# `railgear --help` and argument errors cost no JAX import of their own.
_COMMAND_MODULES: tuple[str, ...] = ("._tvms", "._simulate", "._sweep", "._reproduce", "._robustness", "._identify")


def build_parser() -> Parser:
    import importlib

    parser = Parser(prog="railgear", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in _COMMAND_MODULES:
        importlib.import_module(name, __package__).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run `railgear` with `argv` (default sys.argv[1:]); returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2), already printed
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    prog = f"railgear {args.command}"
    # A command's `check` (combinations of arguments, output paths) needs no JAX: such a
    # refused command answers without importing it.
    check = getattr(args, "check", None)
    if check is not None:
        rc = run_command(prog, check, args)
        if rc != 0:
            return rc
    # The command owns its process: float64 for the model (the library itself never
    # changes a global setting), enabled only once the arguments have parsed; and one CPU
    # device per usable core, over which a batch of cases is split (simulation._sharding).
    # Both are set before any array exists.
    import jax

    from ..simulation._sharding import usable_cores

    jax.config.update("jax_enable_x64", True)
    try:
        jax.config.update("jax_num_cpu_devices", usable_cores())
    except RuntimeError:  # JAX already started in this process (main called from a program): its devices stay
        pass
    # A command's `validate`: its values through the library's own validators, on the objects
    # the command will run, before anything is compiled.
    validate = getattr(args, "validate", None)
    if validate is not None:
        rc = run_command(prog, validate, args)
        if rc != 0:
            return rc
    try:
        return run_command(prog, args.func, args)
    except SystemExit as e:
        if isinstance(e.code, str):  # a command's own message
            msg = e.code[len(prog) + 2 :] if e.code.startswith(prog + ": ") else e.code
            return report(prog, msg)
        return 0 if e.code is None else int(e.code)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
