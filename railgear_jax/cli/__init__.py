"""The `railgear` command line: sub-commands are added by the modules that own them."""

from __future__ import annotations

import argparse
import sys


# Each entry is a module with `register(subparsers)`: one sub-command per owning module.
_COMMAND_MODULES: tuple[str, ...] = ("._tvms", "._simulate", "._sweep", "._reproduce")


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = argparse.ArgumentParser(prog="railgear", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in _COMMAND_MODULES:
        importlib.import_module(name, __package__).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # The command owns its process: float64 for the model (the library itself never
    # changes a global setting), enabled only once the arguments have parsed.
    import jax

    jax.config.update("jax_enable_x64", True)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
