"""`run_sweep`: resume and repair from the chunk files, compute the rest (here or on a Dask
cluster, this process alone writing under the store's lock), progress, the report."""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os
import pathlib
import sys
import time
from collections.abc import Mapping

from ..._cluster import (
    check_cluster_options,
    cluster_client,
    connect,
    default_cache_dir,
    n_threads,
    run_tasks,
)
from ..._progress import format_duration
from ..._status import Status
from ._compute import ChunkContext, chunk_task, compute_chunk
from ._interrupts import SweepInterrupted, _Interrupts
from ._sources import load_sweep_spec
from ._spec import SweepSpec
from ._store import (
    ChunkSummary,
    Store,
    SweepStoreError,
    check_data,
    check_record,
    is_disk_full,
    now,
    write_netcdf,
)


@dataclasses.dataclass
class SweepReport:
    """What one `run_sweep` call did: the chunks it `computed` (of `cases_computed` cases),
    `skipped` (already whole) and `repaired` (damaged: moved to quarantine/ and recomputed, or
    to be); the store's cases with status != 0 (`n_failed`), those refused before the run
    (`n_invalid`, status -10) and the first refusal's message; its wall time, s; whether every
    chunk is done."""

    store: pathlib.Path
    n_cases: int
    n_chunks: int
    computed: list[int]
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


def _say(text: str, progress: bool = True) -> None:
    if progress:
        print(f"railgear sweep: {text}", file=sys.stderr, flush=True)


class _Run:
    """The state of one run_sweep call on a locked store: `done` maps each chunk whose file
    is whole to its summary."""

    def __init__(self, spec: SweepSpec, st: Store, intr: _Interrupts, progress: bool):
        self.spec, self.st, self.intr, self.progress = spec, st, intr, progress
        self.done: dict[int, ChunkSummary] = {}
        self.computed: list[int] = []
        self.repaired: list[int] = []
        self.n_run = 0

    def warn(self, text: str) -> None:
        _say(text)  # damage and repairs are said even in quiet mode: they mean lost work

    def say(self, text: str) -> None:
        _say(text, self.progress)

    def open(self) -> None:
        """Refuse a store of another spec; describe the store (manifest.json) if it is not."""
        spec, st = self.spec, self.st
        m = st.read_manifest()
        if m is not None and m["spec_hash"] != spec.hash:
            raise SweepStoreError(
                f"{st.root} holds results of another sweep spec (hash {m['spec_hash'][:12]}..., this spec {spec.hash[:12]}...); "
                "the results would not belong together: use another --out directory, or delete this store"
            )
        if m is None:
            if st.chunk_files():
                self.warn(f"{st.manifest_path} is missing: rebuilding it from the spec; each chunk file is checked against the spec")
                st.log("manifest_rebuilt")
            try:
                st.write_manifest(spec)
            except OSError as e:
                raise SweepStoreError(
                    f"cannot write {st.manifest_path} ({e.strerror or e}); nothing was computed"
                    + ("; free disk space and run again" if is_disk_full(e) else "")
                ) from None
        st.chunk_dir.mkdir(parents=True, exist_ok=True)

    def scan(self) -> None:
        """Hold every chunk file to the spec: whole ones are done; damaged or foreign ones are
        moved aside (and recomputed); one the log records as written but absent is reported."""
        st, spec = self.st, self.spec
        for cid, path in st.chunk_files().items():
            problem, summary = st.check_chunk(spec, cid, path)
            if problem is None:
                self.done[cid] = summary
                continue
            with self.intr.critical():
                moved = st.quarantine(path, problem)
                st.log("chunk_damaged", chunk=cid, reason=problem, moved_to=str(moved))
            if problem.startswith(("made by another spec", "chunk number")):
                self.warn(f"{path.name} is not a chunk of this sweep ({problem}); moved to {moved}")
            else:
                self.warn(f"chunk {cid} is damaged ({problem}); moved to {moved}: it will be recomputed")
            if 0 <= cid < spec.n_chunks:
                self.repaired.append(cid)
        written = {e["chunk"] for e in st.events() if e.get("event") == "chunk_done" and e.get("spec_hash") == spec.hash}
        for cid in sorted(written - set(self.done) - set(self.repaired)):
            st.log("chunk_damaged", chunk=cid, reason="missing")
            self.warn(f"chunk {cid} is damaged (missing: log.jsonl records it written): it will be recomputed")
            self.repaired.append(cid)
        self.repaired.sort()

    def compute_pending(self, max_chunks: int | None, cluster: dict | None = None) -> None:
        """Compute the chunks not done: here, or on a Dask cluster (`cluster`: workers,
        scheduler, cache_dir), recording each as its result arrives."""
        spec = self.spec
        pending = (c for c in range(spec.n_chunks) if c not in self.done)  # lazily: chunks may be many
        n_done = len(self.done)
        self.st.log(
            "run_start", n_chunks=spec.n_chunks, n_done=n_done, n_pending=spec.n_chunks - n_done, spec_hash=spec.hash,
            **({"workers": cluster["workers"], "scheduler": cluster["scheduler"]} if cluster else {}),
        )
        self._cases_done = sum(s.n for s in self.done.values())
        self._t_loop, self._t_first, self._told_invalid = time.perf_counter(), None, False
        if n_done == spec.n_chunks or max_chunks == 0:
            return
        pending = itertools.islice(pending, max_chunks)
        if cluster is not None:
            self.compute_on_cluster(pending, **cluster)
            return
        ctx = ChunkContext(spec)
        for cid in pending:
            t0 = time.perf_counter()
            ds = compute_chunk(ctx, cid)
            self.take_result(cid, ds, time.perf_counter() - t0, None)

    def compute_on_cluster(self, pending, *, workers, scheduler, client, cache_dir) -> None:
        """The `pending` chunks as tasks on `client`'s cluster, else on a LocalCluster of `workers`."""
        with cluster_client(workers, client=client) as c:
            spec_f = c.scatter(self.spec, broadcast=True)
            where = (f"LocalCluster of {workers} worker processes" if scheduler is None
                     else f"the cluster at {scheduler} ({n_threads(c)} worker threads now)")
            self.say(f"computing chunks on {where}; compilation cache {cache_dir}")
            run_tasks(c, chunk_task, ((cid, (spec_f, cid)) for cid in pending), lambda cid, out: self.take_result(*out),
                      cache_dir=cache_dir, key=lambda cid: f"railgear-chunk-{self.spec.hash[:12]}-{cid}")

    def take_result(self, cid: int, ds, wall: float, where: str | None) -> None:
        """Write one computed chunk and log it, in one critical section (`where`: the worker
        that computed it). A result delivered twice (a task rerun after its worker was
        presumed lost) is not written again: the store holds each chunk once."""
        st = self.st
        if cid in self.done:
            st.log("chunk_duplicate_ignored", chunk=cid, worker=where)
            return
        summary = ChunkSummary.of(ds["status"].values, ds["message"].values)
        with self.intr.critical():
            try:
                st.write_chunk(self.spec, cid, ds.assign_attrs(wall_s=wall, finished=now()))
            except OSError as e:
                try:
                    st.log("write_failed", chunk=cid, error=str(e))
                except OSError:
                    pass
                raise SweepStoreError(
                    f"cannot write chunk {cid} to {st.chunk_path(cid)} ({e.strerror or e}); the store keeps its "
                    f"{len(self.done)} completed chunk(s) intact" + ("; free disk space and run again to resume" if is_disk_full(e) else "")
                ) from None
            cases = ds["case"].values
            st.log(
                "chunk_done", chunk=cid, cases=[int(cases[0]), int(cases[-1])], n=summary.n, n_failed=summary.n_failed,
                wall_s=round(wall, 4), spec_hash=self.spec.hash, **({"worker": where} if where else {}),
            )
            self.done[cid] = summary
        self.computed.append(cid)
        self.n_run += summary.n
        self._cases_done += summary.n
        if summary.n_invalid and not self._told_invalid:
            self._told_invalid = True
            self.say(f"chunk {cid}: {summary.n_invalid} case(s) are invalid (status {int(Status.INVALID_INPUT)}); first: {summary.first_invalid}")
        if self._t_first is None:
            self._t_first = time.perf_counter()  # rates after the first chunk leave out compilation
        if self.progress:
            self.report_progress()

    def report_progress(self) -> None:
        spec = self.spec
        el = time.perf_counter() - self._t_loop
        later = self.n_run - self.done[self.computed[0]].n
        rate = later / (time.perf_counter() - self._t_first) if later > 0 else self.n_run / el
        eta = (spec.n_cases - self._cases_done) / rate if rate > 0 else float("inf")
        _say(
            f"{self._cases_done}/{spec.n_cases} cases ({len(self.done)}/{spec.n_chunks} chunks), {rate * 3600:.0f} cases/h, "
            f"elapsed {format_duration(el)}, ETA {format_duration(eta)}, failed {sum(s.n_failed for s in self.done.values())}",
        )

    def assemble_if_complete(self) -> bool:
        """Write sweep.nc when every chunk is done and it is missing, damaged or older than a chunk."""
        st = self.st
        if len(self.done) != self.spec.n_chunks:
            return False
        write = bool(self.computed or self.repaired)
        if not write and not st.assembled_path.exists():
            self.warn(f"{st.assembled_path.name} is missing: writing it again from the chunks")
            write = True
        elif not write:
            problem = check_record(st.assembled_path, self.spec.hash) or check_data(st.assembled_path)[0]
            if problem is not None:
                moved = st.quarantine(st.assembled_path, problem)
                self.warn(f"{st.assembled_path.name} is damaged ({problem}); moved to {moved}: writing it again")
                write = True
        if write:
            from ._open import open_sweep

            with self.intr.critical():
                try:
                    ds = open_sweep(st.root).load()
                    write_netcdf(st.assembled_path, ds.assign(message=ds["message"].astype(str)))
                except OSError as e:
                    raise SweepStoreError(f"cannot write {st.assembled_path} ({e.strerror or e}); every chunk is stored: run again to assemble") from None
                st.log("complete", n_cases=self.spec.n_cases)
        return True

    def report(self, t_start: float, complete: bool) -> SweepReport:
        chunks = [self.done[k] for k in sorted(self.done)]
        return SweepReport(
            store=self.st.root,
            n_cases=self.spec.n_cases,
            n_chunks=self.spec.n_chunks,
            computed=self.computed,
            skipped=sorted(k for k in self.done if k not in self.computed),
            n_failed=sum(s.n_failed for s in chunks),
            wall_s=time.perf_counter() - t_start,
            complete=complete,
            cases_computed=self.n_run,
            repaired=self.repaired,
            n_invalid=sum(s.n_invalid for s in chunks),
            first_invalid=next((s.first_invalid for s in chunks if s.first_invalid), ""),
        )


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
    """Run (or resume) a sweep into `store`, writing each chunk as it completes (docs/sweeps.md).

    `spec`: a `SweepSpec`, a parsed spec dict or a TOML file's path. `progress`: a line on
    stderr per chunk (damage found is said either way). `max_chunks`: stop after this many.
    `workers` (a LocalCluster of single-threaded processes) or `scheduler` (an address or
    scheduler file): compute on Dask, the workers sharing the XLA cache `compilation_cache`
    (default $JAX_COMPILATION_CACHE_DIR, else STORE/.jax_cache). `dtype`: in place of the
    spec's (part of the spec: a store of one precision refuses the other). Read the results
    with `open_sweep(store)`.

    Raises:
        SweepStoreError: before any work, for a store path that is a file, is not writable,
            not a store, locked or of another spec; when a chunk cannot be written (a full
            disk), every earlier chunk kept.
        SweepClusterError: before any work, for a scheduler that cannot be reached; when a
            chunk's task is lost with its worker too many times, every earlier chunk kept.
        SweepInterrupted: on SIGINT/SIGTERM, every completed chunk stored (a rerun resumes).
    """
    if isinstance(spec, Mapping):
        spec = SweepSpec.from_dict(spec)
    elif not isinstance(spec, SweepSpec):
        spec = load_sweep_spec(spec)
    if dtype is not None:
        from ...simulation._validate import check_dtype

        spec = dataclasses.replace(spec, settings=dataclasses.replace(spec.settings, dtype=check_dtype(dtype).name))
    check_run_options(max_chunks, workers, scheduler)
    # connected before anything is written: an unreachable scheduler leaves no store behind
    with connect(scheduler) if scheduler is not None else contextlib.nullcontext() as client:
        return _run(spec, Store(store), progress, max_chunks, workers, scheduler, client, compilation_cache)


def check_run_options(max_chunks, workers, scheduler) -> None:
    """Refuse, before any work, a count out of range or a malformed scheduler (ValueError naming it)."""
    from ...simulation._validate import check_int

    check_cluster_options("run_sweep", workers, scheduler)
    try:
        if max_chunks is not None:
            check_int("max_chunks", max_chunks, 0, None, " (chunks to compute before stopping; None: all)")
    except (TypeError, ValueError) as e:
        raise ValueError(f"run_sweep: {e}") from None


def _run(spec, st, progress, max_chunks, workers, scheduler, client, compilation_cache) -> SweepReport:
    t_start = time.perf_counter()
    st.check_place()
    if any(p.name != ".lock" for p in st.root.iterdir()) and not st.is_store():
        raise SweepStoreError(f"{st.root} exists and is not a sweep store (no manifest.json); choose an empty or new directory")
    removed = st.acquire()
    try:
        for what in removed:
            st.log("stale_lock_removed", what=what)
            _say(f"removed {what} from {st.lock_path}")
        with _Interrupts() as intr:
            run = _Run(spec, st, intr, progress)
            run.open()
            st.remove_temporaries()
            run.scan()
            cluster = None if workers is None and scheduler is None else {
                "workers": workers, "scheduler": scheduler, "client": client, "cache_dir": default_cache_dir(st.root, compilation_cache)}
            try:
                run.compute_pending(max_chunks, cluster)
            except SweepInterrupted as e:
                st.log("interrupted", signal=e.signum, n_done=len(run.done))
                _say(f"interrupted (signal {e.signum}) with {len(run.done)}/{spec.n_chunks} chunks stored; run again to resume", progress)
                raise
            return run.report(t_start, run.assemble_if_complete())
    finally:
        st.release()
