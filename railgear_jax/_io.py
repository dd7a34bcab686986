"""Writing finished results so that a failing disk does not lose them at the end of a long run.

`write_redirected(target, write, fallback, what)` is the one place that decides what happens
when `write(target)` fails with OSError (the disk filled, the folder went away or lost its
permission after the check at the start): what the failed attempt left is removed, the
result is written to `fallback()` instead, and stderr says where. `OutputDir` applies it to
a folder of results: after the first failure every later file goes to the same fresh folder
in the system's temporary directory (`tempfile.mkdtemp`), so the results stay together.
`atomic_write` writes one file so that it is whole or absent.
"""

from __future__ import annotations

import os
import pathlib
import sys
import tempfile
from collections.abc import Callable

from ._paths import PathError


def atomic_write(path, write: Callable[[pathlib.Path], object]) -> None:
    """Write `path` through `write(tmp)`, flush it to disk and move it into place with
    `os.replace`: a reader (or a resumed run) finds the old file or the whole new one.

    The temporary file is `.{name}.{pid}.tmp` beside `path` (so a store can find and remove
    what a killed process left); a failure removes it and raises, leaving `path` untouched.
    """
    path = pathlib.Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class OutputLost(OSError):
    """Neither the requested place nor the fallback could be written; the message names both."""


def _stats(target: pathlib.Path) -> dict[pathlib.Path, tuple[int, int]]:
    """(mtime ns, size) of the target and of the files beside it with the same stem (a
    figure's data file), to tell afterwards what a failed write created or changed."""
    found = {}
    try:
        with os.scandir(target.parent) as entries:
            for entry in entries:
                if entry.name == target.name or pathlib.Path(entry.name).stem == target.stem:
                    s = entry.stat()
                    found[target.parent / entry.name] = (s.st_mtime_ns, s.st_size)
    except OSError:
        pass
    return found


def _attempt(target: pathlib.Path, write: Callable[[pathlib.Path], object]) -> OSError | None:
    """write(target); on OSError remove the files it created or changed (a half-written
    file must not pass for a finished one when a run resumes) and return the error."""
    before = _stats(target)
    try:
        write(target)
        return None
    except OSError as e:
        error = e
    for p, stat in _stats(target).items():
        if before.get(p) != stat:
            try:
                p.unlink()
            except OSError:
                pass
    return error


def _reason(e: OSError) -> str:
    return str(e.strerror or e)


def write_redirected(target, write, fallback: Callable[[], pathlib.Path], what: str, then: str = "") -> tuple[pathlib.Path, OSError | None]:
    """Write `what` with `write(path)` to `target`, or, if that fails with OSError, to the
    path `fallback()` returns, with one warning on stderr naming both (and `then`, what
    happens next). Returns (the path written, the error of the first try or None).

    Raises OutputLost when the fallback cannot be written either.
    """
    target = pathlib.Path(target)
    first = _attempt(target, write)
    if first is None:
        return target, None
    try:
        other = pathlib.Path(fallback())
        second = _attempt(other, write)
    except OSError as e:
        other, second = None, e
    if second is not None:
        where = "a temporary file" if other is None else repr(str(other))
        raise OutputLost(first.errno, f"cannot write the {what} to {str(target)!r} ({_reason(first)}) nor to {where} ({_reason(second)})")
    print(f"railgear: warning: cannot write the {what} to {str(target)!r} ({_reason(first)}); wrote it to {str(other)!r} instead{then}", file=sys.stderr, flush=True)
    return other, first


class OutputDir:
    """A folder of results that moves to a fresh temporary folder when writing into it fails.

    Attributes:
        requested: the folder asked for (finished files of an earlier run are read here).
        path: where files are written now: `requested`, or after a failed write the folder
            made by `tempfile.mkdtemp(prefix=prefix)`.
    """

    def __init__(self, path, prefix: str = "railgear-"):
        self.requested = pathlib.Path(path)
        self.path = self.requested
        self.prefix = prefix

    @property
    def redirected(self) -> bool:
        """Whether a write failed and the files now go to a temporary folder."""
        return self.path != self.requested

    def where(self) -> str:
        """The folder the results went to, for a final message (with `requested` when the
        files written before a failure stayed there)."""
        if not self.redirected:
            return f"{self.path}/"
        return f"{self.path}/ (the files written or reused before the failure are in {self.requested}/)"

    def write(self, name: str, write: Callable[[pathlib.Path], object]) -> pathlib.Path:
        """`write(path)` for the file `name` in the current folder; returns the path written.

        The first write that fails with OSError switches the folder (see the class); a
        failure in the fallback folder raises OutputLost.
        """
        if self.redirected:
            error = _attempt(self.path / name, write)
            if error is not None:
                raise OutputLost(error.errno, f"cannot write {name} into {str(self.path)!r} ({_reason(error)})")
            return self.path / name

        def fallback() -> pathlib.Path:
            return pathlib.Path(tempfile.mkdtemp(prefix=self.prefix)) / name

        then = f"; the files after it go there too (those written before are in {str(self.requested)!r})"
        written, error = write_redirected(self.path / name, write, fallback, f"file {name}", then)
        if error is not None:
            self.path = written.parent
        return written


def output_dir(out, prefix: str = "railgear-") -> OutputDir:
    """`out` as an OutputDir (an OutputDir is passed through), its folder created."""
    if not isinstance(out, OutputDir):
        out = OutputDir(out, prefix)
    out.path.mkdir(parents=True, exist_ok=True)
    return out


def write_with_fallback(path, write, what: str) -> pathlib.Path:
    """Write a finished result to `path` with `write(path)`; if that fails (the disk filled, the
    directory went away or lost its permission during a long run), write it instead to a file
    of the same name in the system's temporary directory and say so on stderr.

    The result of a long computation is never lost at its end: returns the path written.
    Raises PathError only when the fallback cannot be written either.
    """
    p = pathlib.Path(path)

    def fallback() -> pathlib.Path:
        fd, name = tempfile.mkstemp(prefix=f"railgear-{p.stem}-", suffix=p.suffix)
        os.close(fd)
        return pathlib.Path(name)

    try:
        return write_redirected(p, write, fallback, what)[0]
    except OutputLost as e:
        raise PathError(None, str(e)) from None
