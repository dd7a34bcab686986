"""The validation layer of the `railgear` command line (imports nothing heavy at module level).

Every error a command reports is one line on stderr, `railgear <command>: error: ...`,
naming the parameter, and exit status 2; never a traceback:

- `Parser` (the parser class of every command) reports argument errors in that form and
  accepts negative numbers in every notation as values (`--dt -1e-4` as well as `--dt=-1e-4`);
- the argparse `type=` functions below check type, finiteness and range while parsing;
- `check_output_file` / `check_output_dir` check output paths before any computation, and
  `write_with_fallback` keeps a finished result when writing it fails at the end;
- a bad value of the model is refused by the library's own validators (`check_track_name`,
  `spall_flag` name the flag of their messages) before anything is compiled;
- `run_command` turns `CliError` and the library's ValueError/TypeError into that line.
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import re
import sys
import tempfile

from .._io import OutputLost, write_redirected

#: Exit status of every usage or input error (argparse's convention).
EXIT_USAGE = 2

#: Suffixes matplotlib writes without extra packages (for `--plot`).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")
#: Suffix of a netCDF output file.
NETCDF_SUFFIXES = (".nc",)
#: Suffix of a JSON output file.
JSON_SUFFIXES = (".json",)

# A negative number in any notation argparse's float() accepts: -5, -.5, -1e-4, -1E+3, -inf, -nan.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class CliError(Exception):
    """An input error of a command: `parameter` (the flag) and what is wrong with it."""

    def __init__(self, parameter: str | None, message: str):
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}" if parameter else message)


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


def _probe_write(directory: pathlib.Path, flag: str) -> None:
    try:
        fd, name = tempfile.mkstemp(prefix=".railgear-probe-", dir=directory)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        raise CliError(flag, f"cannot write into directory {str(directory)!r} ({e.strerror or e})") from None


def check_toml_file(path, flag: str) -> dict:
    """An existing readable TOML file; returns its table."""
    import tomllib

    p = check_input_file(path, flag)
    try:
        with open(p, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise CliError(flag, f"{str(p)!r} is not valid TOML: {e}") from None


def check_output_file(path, flag: str, suffixes: tuple[str, ...] | None = None) -> pathlib.Path:
    """A file path that can be written: not a directory, in an existing writable directory.

    suffixes: the allowed file name endings (case-insensitive), None for any.
    """
    p = pathlib.Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise CliError(flag, f"expected a file path, got {str(path)!r}")
    if p.is_dir():
        raise CliError(flag, f"{str(p)!r} is a directory; give a file path")
    if p.exists() and not p.is_file():
        raise CliError(flag, f"{str(p)!r} exists and is not a regular file")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise CliError(flag, f"{str(p)!r} has suffix {p.suffix!r}; allowed: {', '.join(suffixes)}")
    parent = p.parent
    if not parent.exists():
        raise CliError(flag, f"directory {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise CliError(flag, f"{str(parent)!r} is not a directory")
    _probe_write(parent, flag)
    return p


def check_output_dir(path, flag: str) -> pathlib.Path:
    """A directory that exists or can be created, and can be written; nothing is created here.

    The nearest existing ancestor must be a writable directory (a probe file is made and
    removed in it).
    """
    p = pathlib.Path(path)
    if str(path) == "":
        raise CliError(flag, "expected a directory path, got ''")
    if p.exists() and not p.is_dir():
        raise CliError(flag, f"{str(p)!r} exists and is not a directory")
    ancestor = p
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise CliError(flag, f"cannot create {str(p)!r}: {str(ancestor)!r} is not a directory")
    if ancestor != p:
        try:
            _probe_write(ancestor, flag)
        except CliError as e:
            raise CliError(flag, f"cannot create {str(p)!r}: {str(e)[len(flag) + 2 :]}") from None
    else:
        _probe_write(ancestor, flag)
    return p


def write_with_fallback(path, write, what: str) -> pathlib.Path:
    """Write a finished result to `path` with `write(path)`; if that fails (the disk filled, the
    directory went away or lost its permission during a long run), write it instead to a file
    of the same name in the system's temporary directory and say so on stderr.

    The result of a long computation is never lost at its end: returns the path written.
    Raises CliError only when the fallback cannot be written either.
    """
    p = pathlib.Path(path)

    def fallback() -> pathlib.Path:
        fd, name = tempfile.mkstemp(prefix=f"railgear-{p.stem}-", suffix=p.suffix)
        os.close(fd)
        return pathlib.Path(name)

    try:
        return write_redirected(p, write, fallback, what)[0]
    except OutputLost as e:
        raise CliError(None, str(e)) from None


def check_input_file(path, flag: str) -> pathlib.Path:
    """An existing readable regular file."""
    p = pathlib.Path(path)
    if not p.is_file():
        raise CliError(flag, f"{str(p)!r} is not a file" if p.exists() else f"{str(p)!r} does not exist")
    if not os.access(p, os.R_OK):
        raise CliError(flag, f"{str(p)!r} cannot be read")
    return p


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
