"""The store directory (docs/sweeps.md, "The store"): chunk files that carry their own record
(format, spec hash, chunk number, case indices, checksums), the spec's description
(manifest.json), the log, the lock; every file written atomically."""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import os
import pathlib
import time

import numpy as np

from ..._io import atomic_write
from ..._status import Status
from ._lock import LOCK_GRACE_S, StoreLock, SweepStoreError, now  # noqa: F401 (LOCK_GRACE_S: the store's, for its readers)
from ._spec import FORMAT, SweepSpec

#: max_cases of a spec read back from a store: its size was accepted when it was run.
NO_LIMIT = 2**62


def is_disk_full(e: OSError) -> bool:
    return e.errno in (errno.ENOSPC, errno.EDQUOT)


def _text(a: np.ndarray) -> list[str]:
    return [x.decode() if isinstance(x, bytes) else str(x) for x in np.asarray(a).reshape(-1)]


def _attr(v):
    """An HDF5 attribute as Python: netCDF keeps a number as an array of one."""
    v = v.item() if isinstance(v, np.ndarray) and v.size == 1 else v
    return v.decode() if isinstance(v, bytes) else v


#: The attribute of each variable of a chunk file (and of sweep.nc) that holds its digest.
DIGEST_ATTR = "railgear_sha256"


def variable_digest(name: str, a: np.ndarray) -> str:
    """sha256 of one variable as stored: its name, dtype, shape and values."""
    h = hashlib.sha256(f"{name}\0{a.dtype.str}\0{np.shape(a)}\0".encode())
    h.update(b"\0".join(s.encode() for s in _text(a)) if a.dtype.kind in "OSU" else np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def data_checksum(digests: dict[str, str]) -> str:
    """The file's checksum: sha256 over its variables' digests (so no variable can be added or lost)."""
    return hashlib.sha256("".join(f"{n}:{d};" for n, d in sorted(digests.items())).encode()).hexdigest()


def seal(f) -> None:
    """Write each variable's digest and the file's `checksum` into the open h5py file `f`,
    taken from the data as they are in the file."""
    import h5py

    digests = {}
    for name, obj in f.items():
        if isinstance(obj, h5py.Dataset):
            digests[name] = obj.attrs[DIGEST_ATTR] = variable_digest(name, obj[()])
    f.attrs["checksum"] = data_checksum(digests)


def write_netcdf(path: pathlib.Path, ds, **attrs) -> None:
    """Write `ds` (with `attrs`) atomically and `seal` it."""
    import h5py

    def write(tmp):
        ds.assign_attrs(**attrs).to_netcdf(tmp, engine="h5netcdf")
        with h5py.File(tmp, "r+") as f:
            seal(f)

    atomic_write(path, write)


def ll_read(obj, name: str, kind=None):
    """Attribute (`kind` h5a) or dataset (h5d) `name` of a low-level h5py object, as an array
    (h5py's low-level API: opening a store of thousands of chunk files reads one record each)."""
    import h5py

    kind = kind or h5py.h5a
    x = kind.open(obj, name.encode())
    out = np.empty(x.shape, x.dtype)
    x.read(out) if kind is h5py.h5a else x.read(h5py.h5s.ALL, h5py.h5s.ALL, out)
    return out


def ll_attr(obj, name: str):
    try:
        return _attr(ll_read(obj, name))
    except KeyError:
        return None


def check_record(path, spec_hash: str, chunk: int | None = None, cases=None) -> str | None:
    """What is wrong with the record of the file `path` (its spec hash, which covers the
    format; for a chunk file its chunk number and case indices), or None."""
    import h5py

    try:
        fid = h5py.h5f.open(os.fsencode(path), h5py.h5f.ACC_RDONLY)
    except Exception as e:  # noqa: BLE001 - any unreadable file is damaged
        return f"unreadable: {type(e).__name__}"
    try:
        if (got := ll_attr(fid, "spec_hash")) != spec_hash:
            return f"made by another spec (hash {str(got)[:12]}..., format {ll_attr(fid, 'format')})"
        if chunk is not None and (held := ll_attr(fid, "chunk")) != chunk:
            return f"it holds chunk {held}, not {chunk}"
        if cases is not None and not np.array_equal(ll_read(fid, "case", h5py.h5d), cases):
            return "its cases are not this chunk's"
    except Exception as e:  # noqa: BLE001
        return f"unreadable: {type(e).__name__}"
    finally:
        fid.close()
    return None


def check_data(path) -> tuple[str | None, dict]:
    """(None, {variable: values}) when every variable of `path` matches its digest and the
    variables the file's checksum; else (what is wrong, {})."""
    import h5py

    data, digests = {}, {}
    try:
        with h5py.File(path, "r") as f:
            for name, obj in f.items():
                if isinstance(obj, h5py.Dataset):
                    data[name] = obj[()]
                    digests[name] = variable_digest(name, data[name])
                    if digests[name] != _attr(obj.attrs.get(DIGEST_ATTR)):
                        return f"its variable {name} does not match its checksum", {}
            if _attr(f.attrs.get("checksum")) != data_checksum(digests):
                return "its variables do not match its checksum", {}
    except Exception as e:  # noqa: BLE001
        return f"unreadable: {type(e).__name__}", {}
    return None, data


@dataclasses.dataclass
class ChunkSummary:
    """What a chunk's cases came to: cases, failed (status != 0), invalid, the first refusal."""

    n: int
    n_failed: int
    n_invalid: int
    first_invalid: str

    @classmethod
    def of(cls, status, message) -> ChunkSummary:
        status, invalid = np.asarray(status), np.asarray(status) == Status.INVALID_INPUT
        first = str(np.asarray(message).reshape(-1)[np.argmax(invalid)]) if invalid.any() else ""
        return cls(int(status.size), int(np.sum(status != Status.OK)), int(np.sum(invalid)), first)


class Store(StoreLock):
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

    def chunk_files(self) -> dict[int, pathlib.Path]:
        """{chunk number: path} of the chunk files present (-1 - i for a name without a number)."""
        out = {}
        for i, p in enumerate(sorted(self.chunk_dir.glob("chunk_*.nc"))):
            try:
                out[int(p.stem.split("_", 1)[1])] = p
            except ValueError:
                out[-1 - i] = p
        return out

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
        """Its manifest, chunk directory or log exists, or only the manifest's temporary file
        (a first run killed before or while writing the manifest)."""
        return (self.manifest_path.exists() or self.chunk_dir.is_dir() or self.log_path.exists()
                or any(self.root.glob(f".{self.manifest_path.name}.*.tmp")))

    # -- the description --------------------------------------------------------------------------
    def read_manifest(self) -> dict | None:
        """The store's description (format, spec, spec hash), or None when there is none."""
        if not self.manifest_path.exists():
            return None
        try:
            m = json.loads(self.manifest_path.read_text())
            if not isinstance(m, dict) or not isinstance(m.get("spec"), dict) or not isinstance(m.get("spec_hash"), str):
                raise TypeError("not a manifest object")
        except (OSError, ValueError, TypeError) as e:
            raise SweepStoreError(
                f"{self.manifest_path} is damaged ({e}); it is always written atomically, so something else changed it. "
                "Nothing was touched: move it aside and run the same spec again to write it anew"
            ) from None
        if m.get("format") != FORMAT:
            raise SweepStoreError(f"{self.root} is not a {FORMAT} store (format {m.get('format')!r}); use a new --out directory")
        try:
            problem = None if SweepSpec.from_canonical(m["spec"], max_cases=NO_LIMIT).hash == m["spec_hash"] else "its spec does not give its spec_hash"
        except (KeyError, TypeError, ValueError) as e:
            problem = f"its spec cannot be read: {e}"
        if problem:
            raise SweepStoreError(
                f"{self.manifest_path} is damaged ({problem}): it was edited. Nothing was touched: move it aside and "
                "run the same spec again to write it anew"
            )
        return m

    def write_manifest(self, spec) -> None:
        m = {"format": FORMAT, "spec_hash": spec.hash, "spec": spec.canonical(), "spec_source": spec.source,
             "name": spec.settings.name, "created": now()}
        atomic_write(self.manifest_path, lambda tmp: tmp.write_bytes(json.dumps(m, indent=1).encode()))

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
        for line in self.log_path.read_text().splitlines() if self.log_path.exists() else ():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                pass
        return out

    # -- chunk files --------------------------------------------------------------------------------
    def write_chunk(self, spec, chunk_id: int, ds) -> None:
        """Write chunk `chunk_id` of `spec` atomically, with its record (format, spec hash, chunk, checksum)."""
        write_netcdf(self.chunk_path(chunk_id), ds, format=FORMAT, spec_hash=spec.hash, chunk=chunk_id)

    def check_chunk(self, spec, chunk_id: int, path: pathlib.Path | None = None) -> tuple[str | None, ChunkSummary | None]:
        """(None, its summary) if `path` (default: chunk `chunk_id`'s file) is whole chunk
        `chunk_id` of `spec`: its record and every variable; else (what is wrong, None)."""
        path = self.chunk_path(chunk_id) if path is None else path
        if not 0 <= chunk_id < spec.n_chunks:
            return f"chunk number {chunk_id} is not in 0..{spec.n_chunks - 1}", None
        if not path.exists():
            return "missing", None
        problem, data = check_record(path, spec.hash, chunk_id, spec.chunk(chunk_id)), {}
        if problem is None:
            problem, data = check_data(path)
        if problem:
            return problem, None
        return None, ChunkSummary.of(data["status"], _text(data["message"]))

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
        """Remove the temporary files a kill mid-write left (`atomic_write`'s)."""
        for tmp in [*self.chunk_dir.glob(".*.tmp"), *self.root.glob(".*.tmp")]:
            tmp.unlink(missing_ok=True)
