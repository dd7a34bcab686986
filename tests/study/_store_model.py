"""The cheap sweep of the store's property test (tests/study/test_store_property.py): a
deterministic stand-in for `compute_chunk`, each case's result computed alone, the faults
(kills, signals, a full disk) injected into the store's writes, and the damage done by hand.

The stand-in's result of a case is a function of the case's parameters (SI, as the spec
gives them to a chunk) only, never of its chunk or its index, so a store that puts a result
under another case's label, or keeps a chunk of another place, is caught by comparing each
labelled case with the same case computed alone from a spec of that one case.
"""

from __future__ import annotations

import errno
import functools
import hashlib
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys

import numpy as np

from railgear_jax import Status
from railgear_jax.study.sweep import ChunkContext, SweepSpec, _compute

_FAST = {"duration_s": 0.01, "channels": ["gearbox_acc_z"], "indicators": ["rms"]}
_SPALL = {"spall_width_mm": 4, "spall_depth_mm": 4}

#: The sweeps of the property test (2-3 chunks of 2-3 cases each, so that a sequence of runs
#: stays cheap): a grid, a ragged grid, a grid whose static axis is the fastest (its chunks
#: hold cases out of case order), a list grouped by track (ragged and out of order), a grid
#: with a stored signal.
SPECS = {
    "grid": {"sweep": {**_FAST, "chunk_size": 2}, "grid": {"speed_kmh": [40, 60, 80], "spall_length_mm": [0, 4]}, "fixed": _SPALL},
    "ragged": {"sweep": {**_FAST, "chunk_size": 3}, "grid": {"speed_kmh": [40, 50, 60, 70], "spall_length_mm": [0, 4]}, "fixed": _SPALL},
    "static_last": {"sweep": {**_FAST, "chunk_size": 3}, "grid": {"speed_kmh": [40, 60, 80], "track": ["none", "fra6"]}},
    "list": {"sweep": {**_FAST, "chunk_size": 3}, "case": [{"speed_kmh": 40 + 5 * i, "track": ("none", "fra6")[i % 3 == 1]} for i in range(7)]},
    "signal": {"sweep": {**_FAST, "chunk_size": 3, "signals": ["gearbox_acc_z"], "signal_rate_hz": 5000},
               "grid": {"speed_kmh": [40, 60], "spall_length_mm": [0, 2, 4]}, "fixed": _SPALL},
}


@functools.cache
def spec_of(name: str) -> SweepSpec:
    return SweepSpec.from_dict(SPECS[name])


def case_result(s, params: dict, n_sig: int):
    """(status, message, indicators (I, C, W), {signal: (n_sig, W)}) of one case from its SI parameters."""
    text = ";".join(f"{k}={v!r}" for k, v in sorted(params.items()))
    seed = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")
    rng = np.random.default_rng(seed)
    shape = (len(s.indicators), len(s.channels), len(s.wheelsets))
    if seed % 5 == 0:  # some cases fail, as real ones do: NaN values, a status and its message
        return int(Status.NONFINITE), f"{_compute.case_message(Status.NONFINITE)} (fake)", np.full(shape, np.nan), {}
    return int(Status.OK), "", rng.standard_normal(shape), {c: rng.standard_normal((n_sig, len(s.wheelsets))) for c in s.signals}


def fake_compute_chunk(ctx: ChunkContext, chunk_id: int):
    """`compute_chunk`'s dataset (the real `_chunk_dataset`) with `case_result`'s numbers."""
    s, cases = ctx.s, ctx.spec.chunk(chunk_id)
    cols = ctx.take(cases)
    window = ctx.spec.window_samples(ctx.static_of(cols).get("scenario", "constant"))
    n_sig = len(range(0, window, s.stride))
    res = _compute._ChunkResult(s, cases, window, n_sig, {})
    for j in range(len(cases)):
        params = {k: v[j].item() if hasattr(v[j], "item") else v[j] for k, v in cols.items()}
        res.status[j], res.message[j], res.ind[j], sigs = case_result(s, params, n_sig)
        for c, v in sigs.items():
            res.sigs[c][j] = v
    return _compute._chunk_dataset(s, chunk_id, cases, res, window, stride=s.stride, n_sig=n_sig)


def labels(ds, spec: SweepSpec) -> list[tuple[tuple, dict]]:
    """[(position, {swept key: value as written})] of every case of an opened sweep."""
    keys = spec.swept_keys
    if spec.mode == "grid":
        return [(idx, {k: ds[k].values[i].item() for k, i in zip(keys, idx, strict=True)}) for idx in np.ndindex(ds["status"].shape)]
    return [((j,), {k: ds[k].values[j].item() for k in keys}) for j in range(ds.sizes["case"])]


@functools.cache
def _alone(name: str, case: tuple) -> dict[str, np.ndarray]:
    d = SPECS[name]
    one = SweepSpec.from_dict({"sweep": d["sweep"], **({"fixed": d["fixed"]} if "fixed" in d else {}), "case": [dict(case)]})
    ds = fake_compute_chunk(ChunkContext(one), 0)
    return {v: np.asarray(ds[v].values[0]) for v in ds.data_vars if v != "chunk"}


def alone(name: str, case: dict) -> dict[str, np.ndarray]:
    """The variables of the case `case` (swept key: value) of sweep `name` computed in a spec of that case alone."""
    return _alone(name, tuple(sorted(case.items())))


def sha(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


# ---- faults in the store's writes and in the computation -----------------------------------------
class Killed(BaseException):
    """SIGKILL simulated: nothing after it runs in the process that took it (see `Faults.after_kill`)."""


@functools.cache
def dead_pid() -> int:
    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], check=True, capture_output=True, text=True).stdout)


class Faults:
    """Installed once in place of `_store.atomic_write` and `compute_chunk`; `arm` plans one fault of the next run.

    Faults of a write (the k-th write of the run): "kill_mid" (SIGKILL while the temporary
    file is half written), "kill_after" (SIGKILL right after the file is in place),
    "signal" (SIGINT while the file is written), "enospc" (the disk fills up). Of a
    computation (the k-th chunk computed): "signal" (SIGINT), "crash" (the computation raises).
    `written` collects {path: sha256} of every file moved into place; `hit`, the path whose
    write the fault struck.
    """

    def __init__(self, real_write):
        self.real_write, self.written = real_write, {}
        self.arm(None, None, 0)

    def arm(self, where, kind, k: int) -> None:
        self.where, self.kind, self.k, self.n_write, self.n_compute, self.hit = where, kind, k, 0, 0, None

    def _record(self, path):
        self.written[pathlib.Path(path)] = sha(path)

    def atomic_write(self, path, write):
        self.n_write += 1
        if self.where != "write" or self.n_write != self.k:
            self.real_write(path, write)
            return self._record(path)
        self.hit = pathlib.Path(path)
        if self.kind == "kill_mid":
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            write(tmp)
            os.truncate(tmp, tmp.stat().st_size // 2)
            raise Killed
        if self.kind == "kill_after":
            self.real_write(path, write)
            self._record(path)
            raise Killed
        if self.kind == "signal":

            def write_signalled(tmp):
                os.kill(os.getpid(), signal.SIGINT)  # held by the runner until the file is whole
                write(tmp)

            self.real_write(path, write_signalled)
            return self._record(path)

        def full(tmp):
            write(tmp)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        self.real_write(path, full)

    def compute_chunk(self, ctx, chunk_id):
        self.n_compute += 1
        if self.where == "compute" and self.n_compute == self.k:
            if self.kind == "signal":
                os.kill(os.getpid(), signal.SIGINT)
            raise RuntimeError("the computation failed (injected)")
        return fake_compute_chunk(ctx, chunk_id)

    @staticmethod
    def after_kill(root: pathlib.Path) -> None:
        """What SIGKILL leaves that the in-process exception cleaned up: the lock of a dead
        process and (had it been writing the log) a torn last log line."""
        if root.is_dir():
            (root / ".lock").write_text(f"{dead_pid()} {socket.gethostname()} 2000-01-01T00:00:00\n")
        if (root / "log.jsonl").exists():
            with open(root / "log.jsonl", "a") as f:
                f.write('{"time": "2000-01-01", "event": "chunk_do')


# ---- damage done by hand --------------------------------------------------------------------------
def truncate(path: pathlib.Path, fraction: float) -> None:
    os.truncate(path, int(path.stat().st_size * fraction))


def tamper(path: pathlib.Path, var: str) -> None:
    """Change one stored number of indicator `var` in place (the file stays valid netCDF, its record whole)."""
    import h5py

    with h5py.File(path, "r+") as f:
        a = f[var][()]
        a.reshape(-1)[0] = 12345.0 if not np.isfinite(a.reshape(-1)[0]) else a.reshape(-1)[0] + 1.0
        f[var][()] = a


def edit_manifest(path: pathlib.Path, how: str) -> bool:
    """Edit manifest.json as a user might; True when the edit leaves it describing no spec
    consistently (a damaged manifest), False for counts and entries the store must ignore."""
    if how == "torn":
        path.write_text(path.read_text()[: len(path.read_text()) // 2])
        return True
    m = json.loads(path.read_text())
    damaged = True
    if how == "zero_hash":
        m["spec_hash"] = "0" * 64
    elif how == "change_value":
        c = m["spec"]
        if c["mode"] == "grid":
            c["grid"][0][1][0] = c["grid"][0][1][0] + 1
        else:
            c["cases"][0]["speed_kmh"] += 1
    else:  # counts and a chunk list that only a store which believed its manifest would read
        chunks = m.get("chunks")
        if isinstance(chunks, dict) and chunks:
            chunks.pop(min(chunks))
        m.update(n_chunks=1, complete=True, n_done=1)
        damaged = False
    path.write_text(json.dumps(m))
    return damaged
