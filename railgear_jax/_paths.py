"""Input and output paths checked before any work: a file that can be written, with the suffix
of what is written there; a folder that exists or can be made, and written; a readable input
file. Each refusal is a `PathError` naming the parameter (the command line's flag, or the
API's argument), the path and what is allowed."""

from __future__ import annotations

import os
import pathlib
import tempfile

#: Suffixes matplotlib writes without extra packages (for `--plot`).
PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")
#: Suffix of a netCDF output file.
NETCDF_SUFFIXES = (".nc",)
#: Suffix of a JSON output file.
JSON_SUFFIXES = (".json",)


class PathError(Exception):
    """A bad input or output path (or another input error of a command): `parameter` (the flag
    or argument) and what is wrong with it. The command line's `PathError` is this class."""

    def __init__(self, parameter: str | None, message: str):
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}" if parameter else message)


def _probe_write(directory: pathlib.Path, flag: str) -> None:
    try:
        fd, name = tempfile.mkstemp(prefix=".railgear-probe-", dir=directory)
        os.close(fd)
        os.unlink(name)
    except OSError as e:
        raise PathError(flag, f"cannot write into directory {str(directory)!r} ({e.strerror or e})") from None


def check_output_file(path, flag: str, suffixes: tuple[str, ...] | None = None) -> pathlib.Path:
    """A file path that can be written: not a directory, in an existing writable directory.

    suffixes: the allowed file name endings (case-insensitive), None for any.
    """
    p = pathlib.Path(path)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise PathError(flag, f"expected a file path, got {str(path)!r}")
    if p.is_dir():
        raise PathError(flag, f"{str(p)!r} is a directory; give a file path")
    if p.exists() and not p.is_file():
        raise PathError(flag, f"{str(p)!r} exists and is not a regular file")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise PathError(flag, f"{str(p)!r} has suffix {p.suffix!r}; allowed: {', '.join(suffixes)}")
    parent = p.parent
    if not parent.exists():
        raise PathError(flag, f"directory {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise PathError(flag, f"{str(parent)!r} is not a directory")
    _probe_write(parent, flag)
    return p


def check_output_dir(path, flag: str) -> pathlib.Path:
    """A directory that exists or can be created, and can be written; nothing is created here.

    The nearest existing ancestor must be a writable directory (a probe file is made and
    removed in it).
    """
    p = pathlib.Path(path)
    if str(path) == "":
        raise PathError(flag, "expected a directory path, got ''")
    if p.exists() and not p.is_dir():
        raise PathError(flag, f"{str(p)!r} exists and is not a directory")
    ancestor = p
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise PathError(flag, f"cannot create {str(p)!r}: {str(ancestor)!r} is not a directory")
    if ancestor != p:
        try:
            _probe_write(ancestor, flag)
        except PathError as e:
            raise PathError(flag, f"cannot create {str(p)!r}: {str(e)[len(flag) + 2 :]}") from None
    else:
        _probe_write(ancestor, flag)
    return p


def check_input_file(path, flag: str) -> pathlib.Path:
    """An existing readable regular file."""
    p = pathlib.Path(path)
    if not p.is_file():
        raise PathError(flag, f"{str(p)!r} is not a file" if p.exists() else f"{str(p)!r} does not exist")
    if not os.access(p, os.R_OK):
        raise PathError(flag, f"{str(p)!r} cannot be read")
    return p
