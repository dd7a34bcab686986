"""`identify_many`: many record files into a directory of results and a summary, resumable.

    files --`expand_records`--> records (paths, directories, globs)
          --checksum, stored result checked--> skipped (done) | to do
          --`build_problems`--> refused (RecordError, its row and JSON) | a problem per drive tested
          --grouped by `batch_key`, drives tested and speed band, batches of `batch`--> `identify_drives` here or on Dask workers
          --> OUT/<stem>.json per record (atomic), OUT/summary.csv, OUT/summary.png

Records that share sample rate, the number of housings and of drives tested, the options and a
speed band (`_problem.speed_band`, of the record's slowest drive) form a group; a group runs the model windows of its band's slowest speed, and its last batch is
padded with copies of its last record, so that every batch of a group is one compiled program
(also in a later run, through the persistent compilation cache and the
programs stored beside it, `_programs`), and a record's result depends
neither on the other records, nor on its batch, nor on the number of workers. A killed run keeps
every record written; the same call again skips each record whose stored result is complete and
made from the same file (SHA-256) and options (docs/identification.md, "Many records").
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import pathlib
import sys
import time

from .._progress import format_duration
from ._drives import AUTO
from ._files import expand_records, load_record, sha256_file
from ._record import RecordError
from ._summary import (
    ERROR,
    FAILURES,
    REFUSED,
    check_stored,
    plot_summary,
    result_json,
    summary_csv,
    summary_row,
    write_json_atomic,
    write_text_atomic,
)

#: Records per batch when none is given: on Dask workers one (each worker runs one record at a
#: time on one core); here, four (one program call runs them as one vmapped batch).
DEFAULT_BATCH = {"here": 4, "cluster": 1}


@dataclasses.dataclass(frozen=True)
class ManyReport:
    """What `identify_many` did: `rows` (summary.csv, SUMMARY_COLUMNS, in the records' order),
    the records identified in this call and those skipped as done (file names), the number of
    failures (status "error" or "failed"), the number of compiled batch shapes (`groups`), the
    wall time (s), and the files written (`summary`, `plot`: the paths actually written)."""

    out: pathlib.Path
    rows: tuple
    computed: tuple
    skipped: tuple
    n_failed: int
    groups: int
    wall_s: float
    summary: pathlib.Path
    plot: pathlib.Path | None


def _option_defaults(options: dict) -> dict:
    """`identify`'s keyword options with its defaults filled in (unknown names: TypeError)."""
    from ._identify import identify

    sig = inspect.signature(identify)
    bad = [k for k in options if k not in sig.parameters or k in ("record", "vehicle")]
    if bad:
        keys = ", ".join(k for k in sig.parameters if k not in ("record", "vehicle"))
        raise TypeError(f"identify_many: unknown option(s) {', '.join(bad)}; identify's options are {keys}")
    return {k: options.get(k, p.default) for k, p in sig.parameters.items() if k not in ("record", "vehicle")}


def _settings_record(options: dict, vehicle, track_class) -> dict:
    """The options a result depends on, as stored in each result JSON (a resume compares them)."""
    import hashlib

    plain = json.loads(json.dumps(options, default=lambda x: x.tolist() if hasattr(x, "tolist") else str(x)))
    plain["track_class"] = track_class
    plain["vehicle_sha256"] = hashlib.sha256(repr(vehicle).encode()).hexdigest()
    return plain


def _checked_dir(path, what: str, *, create: bool) -> pathlib.Path:
    from .._paths import PathError, check_output_dir

    try:
        p = check_output_dir(path, what)
    except PathError as e:
        raise ValueError(str(e)) from None
    if create:
        p.mkdir(parents=True, exist_ok=True)
    return p


class _Progress:
    """Records done / total, the ETA (at the rate of the batches after the first, which
    compiles) and the last result, on stderr or to a callable `progress(done, total, row)`."""

    def __init__(self, progress, total: int):
        self.fn = progress if callable(progress) else None
        self.on = bool(progress)
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.t_first, self.n_first, self.n_computed = None, 0, 0

    def say(self, text: str) -> None:
        if self.on and self.fn is None:
            print(f"railgear identify: {text}", file=sys.stderr, flush=True)

    def batch(self, n: int) -> None:
        """A batch of `n` records finished (its rows follow)."""
        if self.t_first is None:
            self.t_first, self.n_first = time.perf_counter(), n

    def step(self, row: dict, computed: bool) -> None:
        self.done += 1
        self.n_computed += computed
        if self.fn is not None:
            self.fn(self.done, self.total, row)
            return
        left, later = self.total - self.done, self.n_computed - self.n_first
        if not left:
            eta = "done"
        elif later > 0:
            eta = f"ETA {format_duration(left * (time.perf_counter() - self.t_first) / later)}"
        else:
            eta = "ETA after the second batch (the first compiles)"
        what = row["status"] if row["length_mm"] == "" else (
            f"{row['length_mm']:.2f} mm [{row['length_lo_mm']:.2f}, {row['length_hi_mm']:.2f}], "
            f"{'detected' if row['detected'] else 'not detected'} (D(0) = {row['D0_likelihood_ratio']:.1f}), {row['status']}")
        reason = f": {row['reason']}" if row["reason"] else ""
        self.say(f"[{self.done}/{self.total}] {row['record']}: {what}{reason}; elapsed {format_duration(time.perf_counter() - self.t0)}, {eta}")


def identify_many(paths, out, *, workers: int | None = None, scheduler: str | None = None, jax_cache=None,
                  batch: int | None = None, progress=True, plot: bool | str | os.PathLike = False, track_class=None,
                  vehicle=None, **options) -> ManyReport:
    """Identify every record of `paths` into the directory `out`; resumable (module docstring).

    Args:
        paths: record files (.nc, .csv), directories of them and glob patterns (`expand_records`).
        out: the results' directory (created): OUT/<record stem>.json per record (RESULT.json of
            `railgear identify`, plus the record's SHA-256, the options, the record's length and
            the model windows), OUT/summary.csv (`SUMMARY_COLUMNS`).
        workers: identify on a local Dask cluster of this many single-threaded processes
            (`railgear_jax._cluster`); scheduler: on the cluster of this scheduler (address or
            scheduler file); neither: here.
        jax_cache: the persistent XLA compilation cache (default $JAX_COMPILATION_CACHE_DIR,
            else OUT/.jax_cache), shared by this process and the workers.
        batch: records per program call (default `DEFAULT_BATCH`).
        progress: True (a line per record on stderr: done/total, ETA, the result), False, or a
            callable progress(done, total, row) called after each record is stored.
        plot: True for OUT/summary.png, or the figure's path: estimates and intervals per record.
        track_class: informative, stored with each result.
        vehicle, **options: as `identify` (wheelset, unknowns, iterations, ...).

    Returns:
        A `ManyReport`.

    Raises:
        RecordError: no records, or two sharing a stem; ValueError/TypeError: a bad option or an
            output path that cannot be written; all before anything compiles. A record that cannot
            be identified is not raised: its row says why (status "refused", or "error").
    """
    from .._cluster import check_cluster_options
    from .._precision import require_x64

    require_x64("identify_many")
    t_start = time.perf_counter()
    check_cluster_options("identify_many", workers, scheduler)
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ValueError(f"identify_many: batch must be a positive integer (records per program call), got {batch!r}")
    from ._identify import prepare

    options = _option_defaults(options)
    vehicle, build_kw, run_kw = prepare(vehicle, **options)
    records = expand_records(paths)
    out = _checked_dir(out, "out", create=False)
    plot_path = None
    if plot:
        from .._paths import PLOT_SUFFIXES, PathError, check_output_file

        plot_path = out / "summary.png" if plot is True else pathlib.Path(plot)
        if plot is not True:
            try:
                check_output_file(plot_path, "plot", PLOT_SUFFIXES)
            except PathError as e:
                raise ValueError(str(e)) from None
    from .._cluster import default_cache_dir, use_compilation_cache

    cache_dir = default_cache_dir(out, jax_cache)
    _checked_dir(cache_dir, "jax_cache", create=False)
    out.mkdir(parents=True, exist_ok=True)
    use_compilation_cache(cache_dir)
    settings = _settings_record(options, vehicle, track_class)
    run = _Many(records, out, settings, vehicle, build_kw, run_kw, _Progress(progress, len(records)), track_class)
    run.scan()
    cluster = None if workers is None and scheduler is None else {"workers": workers, "scheduler": scheduler, "cache_dir": cache_dir}
    run.compute(batch or DEFAULT_BATCH["here" if cluster is None else "cluster"], cluster)
    from .._io import write_with_fallback

    summary = write_with_fallback(out / "summary.csv", lambda p: write_text_atomic(p, summary_csv(run.rows)), "summary table")
    if plot_path is not None:
        plot_path = write_with_fallback(plot_path, lambda p: plot_summary(run.rows, p), "summary figure")
    rows = tuple(run.rows)
    return ManyReport(out=out, rows=rows, computed=tuple(run.computed), skipped=tuple(run.skipped),
                      n_failed=sum(r["status"] in FAILURES for r in rows), groups=run.n_groups,
                      wall_s=time.perf_counter() - t_start, summary=summary, plot=plot_path)


class _Many:
    """The state of one `identify_many` call: a row per record, the problems to identify."""

    def __init__(self, records, out, settings, vehicle, build_kw, run_kw, progress, track_class):
        self.records, self.out, self.settings, self.vehicle = records, out, settings, vehicle
        self.build_kw, self.run_kw, self.progress, self.track_class = build_kw, run_kw, progress, track_class
        drive = build_kw["wheelset"]
        self.given = drive != AUTO
        self.rows = [summary_row(p.name, drive, None) for p in records]
        self.sha, self.record_s, self.computed, self.skipped = {}, {}, [], []
        self.problems, self.todo, self.n_groups = {}, [], 0

    def json_path(self, i: int) -> pathlib.Path:
        return self.out / f"{self.records[i].stem}.json"

    def scan(self) -> None:
        """Checksum every record, skip those done, refuse those that cannot be identified, and
        build the problem of every other one."""
        from ._identify import build_problems

        self.progress.say(f"{len(self.records)} records -> {self.out}")
        for i, path in enumerate(self.records):
            try:
                self.sha[i] = sha256_file(path)
            except OSError as e:
                self.finish(i, None, status=ERROR, reason=f"cannot read the record file ({e.strerror or e})")
                continue
            stored, why = check_stored(self.json_path(i), self.sha[i], self.settings)
            if stored is not None:
                self.record_s[i] = stored.get("record_s")
                self.skip(i, stored)
                continue
            try:
                record = load_record(path)
                self.problems[i] = build_problems(record, self.vehicle, self.build_kw)
                self.record_s[i] = record.sizes["time"] / next(iter(self.problems[i].values())).settings.sample_rate
            except (RecordError, ValueError) as e:
                msg = " ".join(str(e).split())
                self.store(i, {"record": os.path.abspath(path), "record_sha256": self.sha[i], "settings": self.settings,
                               "status": REFUSED, "reason": msg})
                continue
            except Exception as e:  # noqa: BLE001 - one bad record must not stop the others
                self.finish(i, None, status=ERROR, reason=f"{type(e).__name__}: {' '.join(str(e).split())}")
                continue
            if why != "no result yet":
                self.progress.say(f"{path.name}: recomputing ({why})")
            self.todo.append(i)

    def skip(self, i: int, stored: dict) -> None:
        self.skipped.append(self.records[i].name)
        self.finish(i, stored, computed=False)

    def finish(self, i: int, stored, *, computed: bool = False, **row) -> None:
        self.rows[i] = summary_row(self.records[i].name, self.build_kw["wheelset"], stored, record_s=self.record_s.get(i), **row)
        try:
            write_text_atomic(self.out / "summary.csv", summary_csv(self.rows))
        except OSError:
            pass  # the summary is written again at the end, with its fallback
        self.progress.step(self.rows[i], computed)

    def store(self, i: int, data: dict, computed: bool = False) -> None:
        from .._io import write_with_fallback

        write_with_fallback(self.json_path(i), lambda p: write_json_atomic(p, data), f"result of {self.records[i].name}")
        self.finish(i, data, computed=computed)

    def batches(self, size: int):
        """[(record indices, padded problem sets, windows)]: each group's records in batches of `size`."""
        from ._problem import batch_key, speed_band

        groups: dict = {}
        for i in self.todo:
            probs = list(self.problems[i].values())
            band, windows = min((speed_band(p) for p in probs), key=lambda b: b[0])  # the slowest drive's
            key = (batch_key(probs[0].settings), len(probs), band)
            groups.setdefault(key, (windows, []))[1].append(i)
        out = []
        self.n_groups = len(groups)
        for windows, todo in groups.values():
            for k in range(0, len(todo), size):
                idx = todo[k : k + size]
                probs = [self.problems[i] for i in idx]
                out.append((idx, probs + [probs[-1]] * (size - len(probs)), windows))
        return out

    def take(self, idx, results, windows) -> None:
        """Store the results of one batch (`results` may hold padding beyond `idx`)."""
        self.progress.batch(len(idx))
        for i, res in zip(idx, results):
            if self.records[i].name in self.computed:
                continue  # a batch delivered twice (a task rerun after its worker was presumed lost)
            data = result_json(res, record=self.records[i], track_class=self.track_class,
                               model_drift=self.run_kw["model_drift"], sha256=self.sha[i])
            data.update(settings=self.settings, record_s=self.record_s[i], model_windows=windows)
            self.computed.append(self.records[i].name)
            self.store(i, data, computed=True)

    def fail(self, idx, error: BaseException) -> None:
        for i in idx:
            self.finish(i, None, computed=True, status=ERROR, reason=f"{type(error).__name__}: {' '.join(str(error).split())}")

    def compute(self, size: int, cluster: dict | None) -> None:
        batches = self.batches(size)
        if not batches:
            return
        self.progress.say(f"{len(self.todo)} to identify in {len(batches)} batch(es) of {size}, {self.n_groups} program(s); "
                          f"{len(self.skipped)} already done")
        if cluster is not None:
            from ._many_dask import run_on_cluster

            run_on_cluster(self, batches, size, **cluster)
            return
        for idx, probs, windows in batches:
            self.run_batch(idx, probs, windows, size)

    def run_batch(self, idx, probs, windows, size: int) -> None:
        """One batch here; when it raises, each of its records again alone (padded to `size`
        with copies of itself: the same program), so that one bad record fails alone."""
        from . import _identify

        try:
            self.take(idx, _identify.identify_drives(probs, self.vehicle, given=self.given, **self.run_kw, windows=windows),
                      windows)
        except Exception as e:  # noqa: BLE001 - a failing record gets its row; the others go on
            if len(idx) == 1:
                self.fail(idx, e)
                return
            for i in idx:
                self.run_batch([i], [self.problems[i]] * size, windows, size)
