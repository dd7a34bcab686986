"""Record files for `identify_many`: which files a list of paths, directories and globs names,
how each is read, and its checksum (the key by which a stored result is known to be its own)."""

from __future__ import annotations

import glob
import hashlib
import os
import pathlib

from ._record import RecordError

#: File name endings read as records (case-insensitive): netCDF as `railgear simulate` writes
#: it, CSV as `read_record_csv` reads it.
RECORD_SUFFIXES = (".nc", ".csv")


def expand_records(paths) -> list[pathlib.Path]:
    """The record files `paths` names, in the order given (a directory's and a glob's files sorted
    by name), each once.

    paths: a path or a sequence of them: record files (.nc, .csv), directories (their record
    files, not recursive) and glob patterns ("depot/*.nc").

    Raises:
        RecordError: a path that does not exist, a file or pattern match of another suffix, a
            directory or pattern that names no record, nothing at all, or two records whose
            file names share a stem (their results would be one file).
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    found: list[pathlib.Path] = []
    allowed = ", ".join(RECORD_SUFFIXES)
    for given in paths:
        text = os.fspath(given)
        p = pathlib.Path(text)
        if p.is_dir():
            files = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in RECORD_SUFFIXES)
            if not files:
                raise RecordError(f"records: directory {text!r} holds no record file ({allowed})")
        elif p.exists():
            if p.suffix.lower() not in RECORD_SUFFIXES:
                raise RecordError(f"records: {text!r} has suffix {p.suffix!r}; allowed: {allowed}")
            files = [p]
        elif glob.has_magic(text):
            files = sorted(pathlib.Path(q) for q in glob.glob(text) if pathlib.Path(q).suffix.lower() in RECORD_SUFFIXES)
            if not files:
                raise RecordError(f"records: pattern {text!r} matches no record file ({allowed})")
        else:
            raise RecordError(f"record {text!r} does not exist")
        found += files
    if not found:
        raise RecordError("records: none given; give record files, directories or glob patterns")
    unique = list(dict.fromkeys(q.resolve() for q in found))
    stems: dict[str, pathlib.Path] = {}
    for q in unique:
        other = stems.setdefault(q.stem, q)
        if other != q:
            raise RecordError(f"records {str(other)!r} and {str(q)!r} share the name {q.stem!r}: their results would be "
                              f"one file {q.stem}.json; rename one or run them into separate --out directories")
    return unique


def load_record(path):
    """The record Dataset of a .nc or .csv file. Raises RecordError for a file that is missing or
    cannot be read as a record."""
    from ._csv import read_record_csv

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise RecordError(f"record {path!r} does not exist")
    if path.lower().endswith(".csv"):
        return read_record_csv(path)
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            return ds.load()
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad record file
        first = " ".join(str(e).split())[:120]
        raise RecordError(f"record {path!r} cannot be read as netCDF ({type(e).__name__}: {first})") from None


def sha256_file(path) -> str:
    """The SHA-256 checksum of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
