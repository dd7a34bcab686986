"""Running a sweep into a store: resume, repair, interrupts, progress, the report.

The chunks are computed by `_compute.compute_chunk`, one after another in this process, or
as tasks on a dask.distributed cluster (`_dask`: a LocalCluster of worker processes, or an
existing cluster); either way this process alone enters each result in the store
(`_Run.record_chunk`: the chunk file, the log line, the manifest), under the store's lock.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import signal as _signal
import sys
import threading
import time
from collections.abc import Mapping

import numpy as np

from ..._status import Status
from ._compute import ChunkContext, compute_chunk
from ._spec import FORMAT, SweepSpec
from ._specfile import load_sweep_spec
from ._store import Store, SweepStoreError, file_digest, is_disk_full, now, write_netcdf

__all__ = ["SweepInterrupted", "SweepReport", "run_sweep"]


class SweepInterrupted(KeyboardInterrupt):
    """Raised by run_sweep on SIGINT/SIGTERM; `signum` is the signal."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


@dataclasses.dataclass
class SweepReport:
    """What one `run_sweep` call did.

    Attributes:
        store: the store directory.
        n_cases, n_chunks: of the whole sweep.
        computed: chunks computed by this call; adopted: chunk files found complete but not
        yet in the manifest (entered without recomputing); skipped: chunks already done;
        repaired: chunks the manifest listed whose file was missing or damaged (moved to
        quarantine/ and recomputed, or to be recomputed when the run stopped early).
        n_failed: cases with status != 0 in the store (after this call); n_invalid: those
        refused before the run (status -10); first_invalid: the first refusal's message.
        wall_s: wall time of this call, s; complete: every chunk is done.
    """

    store: pathlib.Path
    n_cases: int
    n_chunks: int
    computed: list[int]
    adopted: list[int]
    skipped: list[int]
    n_failed: int
    wall_s: float
    complete: bool
    cases_computed: int = 0
    repaired: list[int] = dataclasses.field(default_factory=list)
    n_invalid: int = 0
    first_invalid: str = ""

    @property
    def all_invalid(self) -> bool:
        """Every case of the sweep was refused: the store holds no result."""
        return self.complete and self.n_invalid == self.n_cases

    @property
    def cases_per_hour(self) -> float:
        """Cases computed per hour of wall time by this call (compilation included)."""
        return float("nan") if self.wall_s <= 0 or self.cases_computed == 0 else self.cases_computed * 3600.0 / self.wall_s


class _Interrupts:
    """SIGINT/SIGTERM raise SweepInterrupted, but never inside a `critical()` section.

    Writing a chunk (file, log line, manifest) is short; a signal that arrives during it
    is held until the section ends, so the store never records half of a chunk.
    """

    def __init__(self):
        self.pending: int | None = None
        self.depth = 0
        self.previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (_signal.SIGINT, _signal.SIGTERM):
                self.previous[sig] = _signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, h in self.previous.items():
            _signal.signal(sig, h)
        return False

    def _handler(self, signum, frame):
        if self.depth > 0:
            self.pending = signum
            return
        raise SweepInterrupted(signum)

    def critical(self):
        outer = self

        class _C:
            def __enter__(self):
                outer.depth += 1

            def __exit__(self, *exc):
                outer.depth -= 1
                if outer.depth == 0 and outer.pending is not None and exc[0] is None:
                    signum, outer.pending = outer.pending, None
                    raise SweepInterrupted(signum)
                return False

        return _C()


def _fmt_s(t: float) -> str:
    if not math.isfinite(t):
        return "?"
    t = int(round(t))
    return f"{t // 3600}h{t % 3600 // 60:02d}m{t % 60:02d}s" if t >= 3600 else f"{t // 60}m{t % 60:02d}s"


def _as_spec(spec) -> SweepSpec:
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return SweepSpec.from_dict(spec)
    return load_sweep_spec(spec)


def _with_dtype(spec: SweepSpec, dtype) -> SweepSpec:
    """`spec` with its `[sweep] dtype` set to `dtype` (a numpy/JAX float dtype or its name)."""
    from ...simulation._validate import check_dtype

    name = check_dtype(dtype).name
    return dataclasses.replace(spec, settings=tuple((k, name if k == "dtype" else v) for k, v in spec.settings))


def _say(progress: bool, text: str) -> None:
    if progress:
        print(f"railgear sweep: {text}", file=sys.stderr, flush=True)


class _Run:
    """The state of one run_sweep call on a locked store."""

    def __init__(self, spec: SweepSpec, st: Store, intr: _Interrupts, progress: bool):
        self.spec, self.st, self.intr, self.progress = spec, st, intr, progress
        self.computed: list[int] = []
        self.adopted: list[int] = []
        self.repaired: list[int] = []
        self.n_run = 0
        self.m: dict = {}

    def warn(self, text: str) -> None:
        # damage and repairs are always reported, even in quiet mode: they mean lost work
        print(f"railgear sweep: {text}", file=sys.stderr, flush=True)

    # -- the manifest ---------------------------------------------------------------------------
    def open_manifest(self) -> None:
        spec, st = self.spec, self.st
        m = st.read_manifest()
        if m is not None and m["spec_hash"] != spec.hash:
            raise SweepStoreError(
                f"{st.root} holds results of another sweep spec (hash {m['spec_hash'][:12]}..., this spec {spec.hash[:12]}...); "
                "the results would not belong together: use another --out directory, or delete this store"
            )
        if m is None:
            if st.chunk_dir.is_dir() and any(st.chunk_dir.glob("chunk_*.nc")):
                self.warn(f"{st.manifest_path} is missing: rebuilding it from the chunk files of this spec")
                st.log("manifest_rebuilt")
            m = {
                "format": FORMAT,
                "spec_hash": spec.hash,
                "spec": spec.canonical(),
                "spec_source": spec.source,
                "name": spec.s["name"],
                "n_cases": spec.n_cases,
                "n_chunks": spec.n_chunks,
                "chunk_size": spec.s["chunk_size"],
                "lanes": spec.lanes,
                "created": now(),
                "chunks": {},
            }
            st.chunk_dir.mkdir(parents=True, exist_ok=True)
            self.write_manifest(m)
        st.chunk_dir.mkdir(parents=True, exist_ok=True)
        self.m = m

    def write_manifest(self, m: dict) -> None:
        try:
            self.st.write_manifest(m)
        except OSError as e:
            raise SweepStoreError(
                f"cannot write {self.st.manifest_path} ({e.strerror or e}); the previous manifest is intact"
                + ("; free disk space and run again to resume" if is_disk_full(e) else "")
            ) from None

    # -- reconciling the manifest with the files ------------------------------------------------
    def verify_listed(self) -> None:
        """Check every listed chunk file against its size and sha256; damaged ones are redone."""
        st, m = self.st, self.m
        changed = False
        for key in sorted(m["chunks"], key=int):
            cid = int(key)
            reason = st.verify(st.chunk_path(cid), m["chunks"][key])
            if reason is None:
                continue
            with self.intr.critical():
                moved = st.quarantine(st.chunk_path(cid), reason)
                del m["chunks"][key]
                st.log("chunk_damaged", chunk=cid, reason=reason, moved_to=str(moved) if moved else None)
                changed = True
            self.repaired.append(cid)
            self.warn(f"chunk {cid} is damaged ({reason}){f'; moved to {moved}' if moved else ''}: it will be recomputed")
        if changed:
            with self.intr.critical():
                self.write_manifest(m)

    def adopt_unlisted(self) -> None:
        """Enter complete chunk files the manifest misses; move foreign or torn ones aside."""
        st, m, spec = self.st, self.m, self.spec
        for path in sorted(st.chunk_dir.glob("chunk_*.nc")):
            try:
                cid = int(path.stem.split("_")[1])
            except (IndexError, ValueError):
                cid = -1
            if str(cid) in m["chunks"]:
                continue
            why = _chunk_file_problem(path, spec, cid)
            with self.intr.critical():
                if why is not None:
                    moved = st.quarantine(path, why)
                    self.warn(f"{path.name} is not a chunk of this sweep ({why}); moved to {moved}")
                    continue
                m["chunks"][str(cid)] = {**_entry_of_file(path), "adopted": True, "finished": now()}
                self.write_manifest(m)
                st.log("chunk_adopted", chunk=cid)
            self.adopted.append(cid)

    # -- computing ------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        _say(self.progress, text)

    def compute_pending(self, max_chunks: int | None, cluster: dict | None = None) -> None:
        """Compute the chunks the manifest lacks: here, or on a Dask cluster (`cluster`: workers,
        scheduler, cache_dir), recording each as its result arrives."""
        spec, m = self.spec, self.m
        pending = (c for c in range(spec.n_chunks) if str(c) not in m["chunks"])  # lazily: chunks may be many
        n_done = len(m["chunks"])
        self.st.log(
            "run_start",
            n_chunks=spec.n_chunks,
            n_done=n_done,
            n_pending=spec.n_chunks - n_done,
            spec_hash=spec.hash,
            **({"workers": cluster["workers"], "scheduler": cluster["scheduler"]} if cluster else {}),
        )
        self._cases_done = sum(e["n"] for e in m["chunks"].values())
        self._t_loop = time.perf_counter()
        self._t_first = None
        self._told_invalid = False
        if cluster is not None:
            if n_done == spec.n_chunks or max_chunks == 0:
                return  # nothing to compute: no cluster is started
            from ._dask import run_on_cluster

            run_on_cluster(self, pending, max_chunks, on_result=self.take_result, **cluster)
            return
        ctx = ChunkContext(spec)
        for cid in pending:
            if max_chunks is not None and len(self.computed) >= max_chunks:
                break
            t0 = time.perf_counter()
            ds = compute_chunk(ctx, cid)
            self.take_result(cid, ds, time.perf_counter() - t0, None)

    def take_result(self, cid: int, ds, wall: float, where: str | None) -> None:
        """Enter one computed chunk (`where`: the worker that computed it, for the log)."""
        spec = self.spec
        if str(cid) in self.m["chunks"]:
            # a result delivered twice (a task rerun after its worker was presumed lost) is not
            # written again: the store holds each chunk once
            self.st.log("chunk_duplicate_ignored", chunk=cid, worker=where)
            return
        ds.attrs.update(spec_hash=spec.hash, chunk=cid, wall_s=wall, finished=now(), format=FORMAT)
        entry = self.record_chunk(cid, ds, wall, where)
        n = entry["n"]
        self.computed.append(cid)
        self.n_run += n
        self._cases_done += n
        if entry["n_invalid"] and not self._told_invalid:
            self._told_invalid = True
            _say(self.progress, f"chunk {cid}: {entry['n_invalid']} case(s) are invalid (status {int(Status.INVALID_INPUT)}); first: {entry['first_invalid']}")
        if self._t_first is None:
            self._t_first = time.perf_counter()  # rates after the first chunk leave out compilation
        if self.progress:
            self.report_progress(self._cases_done, self._t_loop, self._t_first)

    def record_chunk(self, cid: int, ds, wall: float, where: str | None = None) -> dict:
        """Write a computed chunk and enter it in the manifest (one critical section)."""
        st, m = self.st, self.m
        info = _chunk_summary(ds)
        with self.intr.critical():
            try:
                entry = st.write_chunk(cid, ds)
            except OSError as e:
                try:
                    st.log("write_failed", chunk=cid, error=str(e))
                except OSError:
                    pass
                raise SweepStoreError(
                    f"cannot write chunk {cid} to {st.chunk_path(cid)} ({e.strerror or e}); the store keeps its "
                    f"{len(m['chunks'])} completed chunk(s) intact" + ("; free disk space and run again to resume" if is_disk_full(e) else "")
                ) from None
            entry.update(info, wall_s=wall, finished=now())
            cases = ds["case"].values
            st.log(
                "chunk_done",
                chunk=cid,
                cases=[int(cases[0]), int(cases[-1])],
                n=info["n"],
                n_failed=info["n_failed"],
                wall_s=round(wall, 4),
                sha256=entry["sha256"],
                **({"worker": where} if where else {}),
            )
            m["chunks"][str(cid)] = entry
            self.write_manifest(m)
        return entry

    def report_progress(self, cases_done: int, t_loop: float, t_first: float) -> None:
        spec, m = self.spec, self.m
        el = time.perf_counter() - t_loop
        first_n = m["chunks"][str(self.computed[0])]["n"]
        later = self.n_run - first_n
        rate = later / (time.perf_counter() - t_first) if later > 0 else self.n_run / el
        eta = (spec.n_cases - cases_done) / rate if rate > 0 else float("inf")
        failed = sum(v.get("n_failed", 0) for v in m["chunks"].values())
        _say(
            True,
            f"{cases_done}/{spec.n_cases} cases ({len(m['chunks'])}/{spec.n_chunks} chunks), "
            f"{rate * 3600:.0f} cases/h, elapsed {_fmt_s(el)}, ETA {_fmt_s(eta)}, failed {failed}",
        )

    # -- completion -----------------------------------------------------------------------------
    def assemble_if_complete(self) -> bool:
        st, m = self.st, self.m
        complete = len(m["chunks"]) == self.spec.n_chunks
        if not complete:
            return False
        recorded = m.get("assembled")
        reason = "new chunks" if (self.computed or self.adopted or self.repaired) else None
        if reason is None:
            reason = st.verify(st.assembled_path, recorded) if recorded else ("missing" if not st.assembled_path.exists() else "no checksum recorded")
            if reason is not None and st.assembled_path.exists():
                moved = st.quarantine(st.assembled_path, reason)
                self.warn(f"{st.assembled_path.name} is damaged ({reason}); moved to {moved}: writing it again")
            elif reason == "missing":
                self.warn(f"{st.assembled_path.name} is missing: writing it again from the chunks")
        if reason is not None:
            from ._open import open_sweep

            with self.intr.critical():
                try:
                    ds = open_sweep(st.root).load()
                    write_netcdf(st.assembled_path, ds.assign(message=ds["message"].astype(str)))
                except OSError as e:
                    raise SweepStoreError(f"cannot write {st.assembled_path} ({e.strerror or e}); every chunk is stored: run again to assemble") from None
                digest, size = file_digest(st.assembled_path)
                m["assembled"] = {"file": st.assembled_path.name, "size": size, "sha256": digest}
                self.write_manifest(m)
                st.log("complete", n_cases=self.spec.n_cases)
        return True

    def report(self, t_start: float, complete: bool) -> SweepReport:
        chunks = self.m["chunks"].values()
        firsts = [self.m["chunks"][k].get("first_invalid", "") for k in sorted(self.m["chunks"], key=int)]
        return SweepReport(
            store=self.st.root,
            n_cases=self.spec.n_cases,
            n_chunks=self.spec.n_chunks,
            computed=self.computed,
            adopted=self.adopted,
            skipped=sorted(int(k) for k in self.m["chunks"] if int(k) not in self.computed and int(k) not in self.adopted),
            n_failed=sum(v.get("n_failed", 0) for v in chunks),
            wall_s=time.perf_counter() - t_start,
            complete=complete,
            cases_computed=self.n_run,
            repaired=self.repaired,
            n_invalid=sum(v.get("n_invalid", 0) for v in chunks),
            first_invalid=next((f for f in firsts if f), ""),
        )


def _chunk_summary(ds) -> dict:
    """A chunk's manifest counts: cases, failed, invalid, the first invalid case's message."""
    status = ds["status"].values
    invalid = status == Status.INVALID_INPUT
    return {
        "n": int(status.size),
        "n_failed": int(np.sum(status != Status.OK)),
        "n_invalid": int(np.sum(invalid)),
        "first_invalid": str(ds["message"].values[np.argmax(invalid)]) if invalid.any() else "",
    }


def _entry_of_file(path: pathlib.Path) -> dict:
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        info = _chunk_summary(ds)
    digest, size = file_digest(path)
    return {"file": path.name, "size": size, "sha256": digest, **info}


def _chunk_file_problem(path: pathlib.Path, spec: SweepSpec, cid: int) -> str | None:
    """None if `path` is a complete chunk `cid` of `spec`; else why not."""
    import xarray as xr

    if not 0 <= cid < spec.n_chunks:
        return f"chunk number {cid} is not in 0..{spec.n_chunks - 1}"
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            if ds.attrs.get("spec_hash") != spec.hash:
                return f"made by another spec (hash {str(ds.attrs.get('spec_hash'))[:12]}...)"
            if list(ds["case"].values) != list(spec.chunk(cid)):
                return "its cases are not this chunk's"
            ds["status"].values  # noqa: B018 - read the data, not only the header
    except Exception as e:  # noqa: BLE001 - any unreadable file is set aside and recomputed
        return f"unreadable: {type(e).__name__}"
    return None


def run_sweep(
    spec: SweepSpec | Mapping | str | os.PathLike,
    store: str | os.PathLike,
    *,
    progress: bool = True,
    max_chunks: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    compilation_cache: str | os.PathLike | None = None,
    dtype=None,
) -> SweepReport:
    """Run (or resume) a sweep into `store`, writing each chunk as it completes.

    Args:
        spec: a `SweepSpec`, a parsed spec dict, or the path of a TOML spec.
        store: the store directory (created if absent). A store made by another spec is
            refused (SweepStoreError): the results would not belong together.
        progress: print cases done / total, rate and ETA on stderr after each chunk
            (damage found in the store is reported on stderr either way).
        max_chunks: stop after computing this many chunks (None: all).
        workers: compute the chunks as tasks on a dask.distributed LocalCluster of this many
            single-threaded worker processes (None: in this process, one chunk after another).
        scheduler: the address of an existing Dask scheduler (e.g. "tcp://node1:8786"), or
            the path of its scheduler file, whose workers compute the chunks; not with `workers`.
            The workers need this package importable and the store's file system is only
            touched by this process.
        compilation_cache: the persistent XLA compilation cache of the workers (default:
            $JAX_COMPILATION_CACHE_DIR, else STORE/.jax_cache), shared by every worker so a
            program is compiled once; used with `workers` or `scheduler` only.
        dtype: jnp.float64 or jnp.float32 (or its name) for every case, in place of the
            spec's `[sweep] dtype` (None: the spec's). The precision is part of the spec, so
            a store made in one precision refuses a run in the other.

    Returns:
        A `SweepReport`. Read the results with `open_sweep(store)`.

    Raises:
        SweepStoreError before any computation for a store path that is a file, cannot be
        written, is not a store, is locked or holds another spec; and when a chunk cannot be
        written (e.g. the disk is full), after which the store holds every earlier chunk.
        SweepInterrupted (a KeyboardInterrupt) on SIGINT/SIGTERM, after recording every
        chunk completed so far; a restart with the same spec resumes from there.
    """
    spec = _as_spec(spec)
    if dtype is not None:
        spec = _with_dtype(spec, dtype)
    if workers is not None and scheduler is not None:
        raise ValueError(f"run_sweep: give workers ({workers!r}) or scheduler ({scheduler!r}), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"run_sweep: workers must be a positive integer (worker processes), got {workers!r}")
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler):
        raise ValueError(f"run_sweep: scheduler must be a scheduler address such as 'tcp://host:8786', got {scheduler!r}")
    st = Store(store)
    t_start = time.perf_counter()
    st.check_place()
    if any(p.name != ".lock" for p in st.root.iterdir()) and not st.is_store():
        raise SweepStoreError(f"{st.root} exists and is not a sweep store (no manifest.json); choose an empty or new directory")
    removed = st.acquire()
    try:
        for what in removed:
            st.log("stale_lock_removed", what=what)
            print(f"railgear sweep: removed {what} from {st.lock_path}", file=sys.stderr, flush=True)
        with _Interrupts() as intr:
            run = _Run(spec, st, intr, progress)
            run.open_manifest()
            st.remove_temporaries()
            run.verify_listed()
            run.adopt_unlisted()
            cluster = None
            if workers is not None or scheduler is not None:
                from ._dask import default_cache_dir

                cluster = {"workers": workers, "scheduler": scheduler, "cache_dir": default_cache_dir(st.root, compilation_cache)}
            try:
                run.compute_pending(max_chunks, cluster)
            except SweepInterrupted as e:
                st.log("interrupted", signal=e.signum, n_done=len(run.m["chunks"]))
                _say(progress, f"interrupted (signal {e.signum}) with {len(run.m['chunks'])}/{spec.n_chunks} chunks stored; run again to resume")
                raise
            complete = run.assemble_if_complete()
            return run.report(t_start, complete)
    finally:
        st.release()
