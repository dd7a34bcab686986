"""The validation layer of the `railgear` command line (imports nothing heavy at module level).

Every error a command reports is one line on stderr, `railgear <command>: error: ...`,
naming the parameter, and exit status 2; never a traceback:

- `Parser` (the parser class of every command) reports argument errors in that form and
  accepts negative numbers in every notation as values (`--dt -1e-4` as well as `--dt=-1e-4`);
- the argparse `type=` functions below check type, finiteness and range while parsing;
- `check_output_file` / `check_output_dir` check output paths before any computation, and
  `write_with_fallback` keeps a finished result when writing it fails at the end (both the
  library's, `railgear_jax._paths` and `railgear_jax._io`; `CliError` is `_paths.PathError`);
- a bad value of the model is refused by the library's own validators (`check_track_name`,
  `spall_flag` name the flag of their messages) before anything is compiled;
- `run_command` turns `CliError` and the library's ValueError/TypeError into that line.
"""

from __future__ import annotations

import argparse
import math
import re
import sys

from .._io import OutputLost
from .._io import write_with_fallback as write_with_fallback
from .._paths import JSON_SUFFIXES as JSON_SUFFIXES
from .._paths import NETCDF_SUFFIXES as NETCDF_SUFFIXES
from .._paths import PLOT_SUFFIXES as PLOT_SUFFIXES
from .._paths import PathError as CliError
from .._paths import check_input_file as check_input_file
from .._paths import check_output_dir as check_output_dir
from .._paths import check_output_file as check_output_file

#: Exit status of every usage or input error (argparse's convention).
EXIT_USAGE = 2


# A negative number in any notation argparse's float() accepts: -5, -.5, -1e-4, -1E+3, -inf, -nan.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and negative numbers as values in every notation."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)  # "--speed" must not silently mean "--speed-kmh"
        super().__init__(*args, **kwargs)
        # argparse only takes "-5" and "-.5" as values, so "--dt -1e-4" would read as an option
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def report(prog: str, message: str) -> int:
    """Print `prog: error: message` on one line of stderr; returns EXIT_USAGE."""
    line = " ".join(str(message).split())  # one line, whatever the library's message holds
    print(f"{prog}: error: {line}", file=sys.stderr)
    return EXIT_USAGE


def run_command(prog: str, func, args) -> int:
    """Run a command's body; input errors become one line on stderr and EXIT_USAGE.

    ValueError and TypeError are what the library raises for bad input (naming the
    parameter); they are reported the same way as the CLI's own `CliError`, and so is
    `OutputLost` (a result that could be written neither where asked nor to the fallback).
    """
    try:
        return int(func(args) or 0)
    except CliError as e:
        return report(prog, str(e))
    except OutputLost as e:  # a finished result that could be written nowhere
        return report(prog, str(e))
    except (ValueError, TypeError) as e:
        return report(prog, str(e) or type(e).__name__)


# ---- argparse types: each names what it accepts --------------------------------------------------


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def finite_float(text: str) -> float:
    x = _float(text)
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def positive_float(text: str) -> float:
    x = _float(text)
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return x


def nonnegative_float(text: str) -> float:
    x = _float(text)
    if not (math.isfinite(x) and x >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return x


def int_in(lo: int, hi: int | None = None):
    """An argparse type for integers lo <= n (<= hi)."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if n < lo or (hi is not None and n > hi):
            allowed = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            raise argparse.ArgumentTypeError(f"expected an integer {allowed}, got {text!r}")
        return n

    parse.__name__ = "integer"
    return parse


# ---- output paths, checked before any work ---------------------------------------------------------


def check_toml_file(path, flag: str) -> dict:
    """An existing readable TOML file; returns its table."""
    import tomllib

    p = check_input_file(path, flag)
    try:
        with open(p, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise CliError(flag, f"{str(p)!r} is not valid TOML: {e}") from None


def check_track_name(name: str, flag: str) -> str:
    """A track argument the library accepts (`simulation.check_track_name`: a smooth-track word
    or a registered spectrum's name), as given; else CliError with the library's message."""
    from ..simulation._validate import check_track_name as library_check

    try:
        library_check(name)
    except (ValueError, TypeError) as e:
        raise CliError(flag, str(e)) from None
    return name


def spall_flag(message: str, flags: dict[str, str]) -> str:
    """The flag a library message about a spall refers to: the field named first after the
    spall's tag ("spall 0 (on the pinion): depth ...") or by the field ("Spall.depth must
    ..."), looked up in `flags` (field -> flag; "active flank" for a spall off the flank);
    all the flags when it names none of them."""
    head = message.split("): ", 1)[1] if "): " in message else message.removeprefix("Spall.")
    word = head.split(" ", 1)[0].rstrip(",.:")
    if word in flags:
        return flags[word]
    if "active flank" in message and "active flank" in flags:
        return flags["active flank"]
    return "/".join(dict.fromkeys(flags.values()))
