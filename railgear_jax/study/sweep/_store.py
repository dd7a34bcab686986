"""The store directory: manifest, chunk files with checksums, event log, lock, atomic writes.

Layout: ``manifest.json`` (spec, spec hash, and per completed chunk its file, size and
sha256), ``log.jsonl`` (one JSON line per event), ``chunks/chunk_NNNNNN.nc`` (one netCDF
file per chunk), ``sweep.nc`` (the assembled dataset, once complete), ``quarantine/``
(damaged or foreign files moved aside, never deleted) and ``.lock`` (pid, host, time of
the process that runs the sweep). Every file is written to a temporary name in its folder
and moved into place with `os.replace`, so a file is either complete or absent.
"""

from __future__ import annotations

import datetime as _dt
import errno
import hashlib
import json
import os
import pathlib
import socket
import time
from collections.abc import Callable

from ._spec import FORMAT

__all__ = ["Store", "SweepClusterError", "SweepStoreError", "atomic_write", "file_digest"]

#: Bytes read at a time when a file's checksum is taken.
_DIGEST_BLOCK = 1 << 20
#: An unreadable (e.g. empty) lock younger than this may be another process's lock being
#: written by an older version of this package; older, it is stale.
LOCK_GRACE_S = 10.0


class SweepStoreError(RuntimeError):
    """The store cannot be used: it holds another sweep, is locked, damaged or not writable."""


class SweepClusterError(RuntimeError):
    """The cluster cannot compute the sweep: its scheduler is unreachable, or a chunk's task
    was lost with its worker too many times. The chunks done so far are stored."""


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


def _tmp_name(path: pathlib.Path) -> pathlib.Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def atomic_write(path: pathlib.Path, write: Callable[[pathlib.Path], None]) -> None:
    """Write `path` through `write(tmp)` and move it into place: complete or absent.

    A failure (e.g. ENOSPC, disk full) removes the temporary file and raises OSError; the
    previous file at `path`, if any, is untouched.
    """
    tmp = _tmp_name(path)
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


def write_bytes(path: pathlib.Path, data: bytes) -> None:
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def write_netcdf(path: pathlib.Path, ds) -> None:
    atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))


def file_digest(path: pathlib.Path) -> tuple[str, int]:
    """(sha256 hex, size in bytes) of a file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while block := f.read(_DIGEST_BLOCK):
            h.update(block)
            size += len(block)
    return h.hexdigest(), size


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Store:
    """The store directory of one sweep."""

    def __init__(self, root: str | os.PathLike):
        self.root = pathlib.Path(root)
        self.manifest_path = self.root / "manifest.json"
        self.log_path = self.root / "log.jsonl"
        self.chunk_dir = self.root / "chunks"
        self.quarantine_dir = self.root / "quarantine"
        self.lock_path = self.root / ".lock"
        self.assembled_path = self.root / "sweep.nc"

    def chunk_path(self, chunk_id: int) -> pathlib.Path:
        return self.chunk_dir / f"chunk_{chunk_id:06d}.nc"

    # -- the place --------------------------------------------------------------------------------
    def check_place(self) -> None:
        """Refuse, before any work, a store path that is a file or cannot be created or written."""
        if self.root.exists() and not self.root.is_dir():
            raise SweepStoreError(f"--out {self.root} is an existing file, not a store directory; choose a directory")
        parent = self.root
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise SweepStoreError(f"--out {self.root}: {parent} is not a directory")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            probe = self.root / f".probe.{os.getpid()}.tmp"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as e:
            raise SweepStoreError(f"--out {self.root} cannot be written ({e.strerror or e}); choose a writable directory") from None

    def is_store(self) -> bool:
        return self.manifest_path.exists() or self.chunk_dir.is_dir()

    # -- manifest ---------------------------------------------------------------------------------
    def read_manifest(self) -> dict | None:
        if not self.manifest_path.exists():
            return None
        try:
            m = json.loads(self.manifest_path.read_text())
            if not isinstance(m, dict) or not isinstance(m.get("chunks"), dict):
                raise ValueError("not a manifest object")
        except (OSError, ValueError) as e:
            raise SweepStoreError(
                f"{self.manifest_path} is damaged ({e}); it is always written atomically, so something else changed it. "
                "Nothing was touched: move it aside and run the same spec again to rebuild it from the chunk files"
            ) from None
        if m.get("format") != FORMAT:
            raise SweepStoreError(f"{self.root} is not a {FORMAT} store (format {m.get('format')!r}); use a new --out directory")
        return m

    def write_manifest(self, m: dict) -> None:
        write_bytes(self.manifest_path, json.dumps(m, indent=1).encode())

    # -- log --------------------------------------------------------------------------------------
    def log(self, event: str, **fields) -> None:
        line = json.dumps({"time": now(), "event": event, "pid": os.getpid(), **fields})
        with open(self.log_path, "a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())

    def events(self) -> list[dict]:
        """The log's events (a torn last line from a kill is skipped)."""
        out = []
        if self.log_path.exists():
            for line in self.log_path.read_text().splitlines():
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError:
                    pass
        return out

    # -- chunk files --------------------------------------------------------------------------------
    def write_chunk(self, chunk_id: int, ds) -> dict:
        """Write a chunk file atomically; its manifest entry (file, size, sha256)."""
        path = self.chunk_path(chunk_id)
        write_netcdf(path, ds)
        digest, size = file_digest(path)
        return {"file": path.name, "size": size, "sha256": digest}

    def verify(self, path: pathlib.Path, entry: dict) -> str | None:
        """None if `path` is the file `entry` records (size, sha256); else what is wrong."""
        if not path.exists():
            return "missing"
        size = path.stat().st_size
        if "size" not in entry or "sha256" not in entry:
            return "no checksum recorded"
        if size != entry["size"]:
            return f"size {size} B, recorded {entry['size']} B"
        digest, _ = file_digest(path)
        if digest != entry["sha256"]:
            return f"sha256 {digest[:12]}..., recorded {entry['sha256'][:12]}..."
        return None

    def quarantine(self, path: pathlib.Path, reason: str) -> pathlib.Path | None:
        """Move a damaged or foreign file aside (never delete a user's bytes); its new path."""
        if not path.exists():
            return None
        self.quarantine_dir.mkdir(exist_ok=True)
        dest = self.quarantine_dir / f"{path.name}.{time.strftime('%Y%m%dT%H%M%S')}.{os.getpid()}"
        os.replace(path, dest)
        self.log("quarantined", file=str(path.relative_to(self.root)), to=str(dest.relative_to(self.root)), reason=reason)
        return dest

    def remove_temporaries(self) -> None:
        """A kill mid-write leaves only temporary files: remove them."""
        for tmp in [*self.chunk_dir.glob(".*.tmp"), *self.root.glob(".*.tmp")]:
            tmp.unlink(missing_ok=True)

    # -- lock ---------------------------------------------------------------------------------------
    def acquire(self) -> list[str]:
        """Take the lock (created with its pid in one step); the stale locks removed, as text."""
        self.root.mkdir(parents=True, exist_ok=True)
        removed = []
        text = f"{os.getpid()} {socket.gethostname()} {now()}\n"
        tmp = self.root / f".lock.{os.getpid()}.tmp"
        tmp.write_text(text)
        try:
            for _ in range(3):
                try:
                    os.link(tmp, self.lock_path)  # fails if the lock exists: no clobber
                    return removed
                except FileExistsError:
                    removed.append(self._remove_stale())
            raise SweepStoreError(f"cannot take the lock {self.lock_path}: other processes keep taking it")
        finally:
            tmp.unlink(missing_ok=True)

    def _remove_stale(self) -> str:
        """Remove a lock whose process is gone (or an unreadable one past LOCK_GRACE_S); refuse a live one."""
        try:
            content = self.lock_path.read_text()
            age = time.time() - self.lock_path.stat().st_mtime
        except FileNotFoundError:
            return "lock vanished"
        try:
            pid = int(content.split()[0])
        except (ValueError, IndexError):
            pid = None
        host = content.split()[1] if pid is not None and len(content.split()) > 1 else None
        if host is not None and host != socket.gethostname():
            # a sweep's client may run on any node of a cluster: a process on another host
            # cannot be seen from here, so its lock is never judged stale
            raise SweepStoreError(
                f"{self.root} is in use by process {pid} on host {host} (lock {self.lock_path}); from {socket.gethostname()} "
                "it cannot be checked: if that sweep has stopped, delete the lock and run again"
            )
        if pid is None and age < LOCK_GRACE_S:
            raise SweepStoreError(
                f"{self.root} has an unreadable lock {self.lock_path} ({content!r}, {age:.1f} s old): another process may be "
                f"starting; if none is, delete it (it is treated as stale after {LOCK_GRACE_S:g} s)"
            )
        if pid is not None and pid != os.getpid() and _alive(pid):
            raise SweepStoreError(f"{self.root} is in use by process {pid} (lock {self.lock_path})")
        # move it aside first and check it is still the lock judged stale (another process may
        # have replaced it meanwhile); only then is it removed
        aside = self.root / f".lock.stale.{os.getpid()}.tmp"
        try:
            os.replace(self.lock_path, aside)
        except FileNotFoundError:
            return "lock vanished"
        if aside.read_text() != content:
            try:
                os.link(aside, self.lock_path)
            except FileExistsError:
                pass
            aside.unlink(missing_ok=True)
            raise SweepStoreError(f"{self.root} was locked by another process meanwhile (lock {self.lock_path})")
        aside.unlink()
        what = f"a stale lock of process {pid} (gone)" if pid is not None else f"an unreadable lock {content!r} ({age:.0f} s old)"
        return what

    def release(self) -> None:
        try:
            if self.lock_path.read_text().split()[0] == str(os.getpid()):
                self.lock_path.unlink()
        except (OSError, IndexError):
            pass


def is_disk_full(e: OSError) -> bool:
    return e.errno in (errno.ENOSPC, errno.EDQUOT)
