"""Reading a store: `open_sweep` assembles the labelled dataset, lazily, from the chunk files that prove themselves."""

from __future__ import annotations

import json
import os
import pathlib
import warnings

import numpy as np
from xarray.backends import BackendArray
from xarray.core import indexing

from ..._status import Status
from ._compute import STATUS_DOC, case_message
from ._schema import parse_key
from ._spec import FORMAT, SweepSpec
from ._store import (
    DIGEST_ATTR,
    NO_LIMIT,
    Store,
    SweepStoreError,
    _text,
    check_record,
    ll_attr,
    ll_read,
    variable_digest,
)


class SweepStoreWarning(UserWarning):
    """A chunk of the store is missing or damaged; its cases read as not computed."""


def _identity(path: pathlib.Path) -> tuple[int, int, int]:
    st = path.stat()
    return st.st_ino, st.st_mtime_ns, st.st_size


def _check_chunks(st: Store, spec: SweepSpec, chunk_of: np.ndarray, row_of: np.ndarray, allow_partial: bool) -> dict[int, tuple]:
    """{chunk: (file, its identity)} of the chunks whose file's record is chunk k of `spec`
    (spec hash, chunk number, case indices). A chunk missing or damaged raises
    SweepStoreError naming it, or (allow_partial) is warned about."""
    order = np.lexsort((row_of, chunk_of))  # the cases in chunk order, each chunk's in row order
    counts = np.bincount(chunk_of, minlength=spec.n_chunks)
    ends = np.cumsum(counts)
    good, bad = {}, {}
    for cid, path in st.chunk_files().items():
        if not 0 <= cid < spec.n_chunks:
            continue  # not a chunk of this sweep: never read (a run moves it aside)
        problem = check_record(path, spec.hash, cid, order[ends[cid] - counts[cid] : ends[cid]])
        if problem is None:
            good[cid] = (path, _identity(path))
        else:
            bad[cid] = problem
    missing = [k for k in range(spec.n_chunks) if k not in good and k not in bad]
    if bad or missing:
        listing = ", ".join([f"{c} ({r})" for c, r in sorted(bad.items())[:10]] + [f"{c} (missing)" for c in missing[:10]])
        more = len(bad) + len(missing) - min(len(bad), 10) - min(len(missing), 10)
        what = f"{st.root}: chunk(s) {listing}{f' and {more} more' if more > 0 else ''} are missing or damaged"
        if not allow_partial:
            raise SweepStoreError(
                f"{what}; run the same `railgear sweep` (same spec, same --out) again to compute or repair them, "
                "or open_sweep(..., allow_partial=True) to read the intact chunks"
            )
        warnings.warn(
            f"{what}: their cases read as not computed (status {int(Status.NOT_COMPUTED)}); run the sweep again to compute them",
            SweepStoreWarning,
            stacklevel=3,
        )
    return good


def _layout(path: pathlib.Path):
    """The variables of one chunk file (names, dims, dtypes, attrs) and its non-case coordinates, loaded."""
    import xarray as xr

    plain = lambda v: {a: x for a, x in v.attrs.items() if a != DIGEST_ATTR}
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        coords = {}
        for k in ds.coords:
            if k != "case":
                coords[k] = ds.coords[k].load()
                coords[k].attrs = plain(coords[k])
        return {name: (v.dims, v.shape[1:], v.dtype, plain(v)) for name, v in ds.data_vars.items()}, coords


def _read_variable(path: str, name: str, dtype) -> np.ndarray:
    """One variable of one chunk file, read with h5py's low-level API and checked against its
    digest (the netCDF file is HDF5; no decoding is needed: floats keep their NaN, integers
    have no fill value, strings are variable-length UTF-8)."""
    import h5py

    fid = h5py.h5f.open(os.fsencode(path), h5py.h5f.ACC_RDONLY)
    try:
        a, digest = ll_read(fid, name, h5py.h5d), ll_attr(h5py.h5d.open(fid, name.encode()), DIGEST_ATTR)
    finally:
        fid.close()
    if digest != variable_digest(name, a):
        raise SweepStoreError(
            f"{path}: variable {name} does not match its checksum (the file changed after it was written); "
            "run the same `railgear sweep` again to repair it"
        )
    if dtype == object:
        return np.array(_text(a), dtype=object).reshape(a.shape)
    if a.dtype != dtype:
        raise TypeError(f"{path}: variable {name} is {a.dtype}, the store's first chunk has {dtype}")
    return a


def _fill_of(name: str):
    return {"status": int(Status.NOT_COMPUTED), "chunk": -1, "message": case_message(Status.NOT_COMPUTED)}.get(name, np.nan)


def _outer(a: np.ndarray, key: tuple, start: int = 0) -> np.ndarray:
    """`a` indexed by one int, slice or 1-d array per axis from axis `start` on (outer indexing)."""
    for ax in reversed(range(len(key))):  # last axis first: an int drops its axis, not the later ones'
        a = a[(slice(None),) * (start + ax) + (key[ax],)]
    return a


class _StoredVariable(BackendArray):
    """A per-case variable of the store, shape (*sweep shape, *per-case shape), read on demand:
    a selection reads only the chunk files that hold its cases, each once, each variable
    checked against its digest, each file against the identity it had when it was opened."""

    def __init__(self, name: str, dtype, trailing: tuple, sweep_shape: tuple, chunk_of, row_of, good: dict):
        self.name, self.dtype, self.sweep_shape = name, np.dtype(dtype), sweep_shape
        self.shape = (*sweep_shape, *trailing)
        self.chunk_of, self.row_of, self.good = chunk_of, row_of, good

    def __getitem__(self, key):
        return indexing.explicit_indexing_adapter(key, self.shape, indexing.IndexingSupport.OUTER, self._read)

    def _read(self, key: tuple) -> np.ndarray:
        nd = len(self.sweep_shape)
        cases = _outer(np.arange(self.chunk_of.size).reshape(self.sweep_shape), key[:nd])
        flat = cases.reshape(-1)
        trailing = _outer(np.empty((0, *self.shape[nd:])), key[nd:], 1).shape[1:]
        out = np.full((flat.size, *trailing), _fill_of(self.name), dtype=self.dtype)
        ck = self.chunk_of[flat]
        order = np.argsort(ck, kind="stable")
        chunks, starts = np.unique(ck[order], return_index=True)
        for k, a, b in zip(chunks.tolist(), starts, [*starts[1:], flat.size], strict=True):
            if k not in self.good:
                continue
            path, identity = self.good[k]
            if _identity(path) != identity:
                raise SweepStoreError(f"{path} changed after the store was opened; open it again (open_sweep)")
            at = order[a:b]
            out[at] = _outer(_read_variable(str(path), self.name, self.dtype)[self.row_of[flat[at]]], key[nd:], 1)
        return out.reshape((*cases.shape, *trailing))


def _case_arrays(spec: SweepSpec, good: dict, chunk_of, row_of, sweep_shape: tuple) -> tuple[dict, dict]:
    """{name: (dims after the case dims, lazy array, attrs)} of the per-case variables, and the coordinates.

    A chunk not stored (or damaged) reads as fill values: NOT_COMPUTED status, NaN.
    """
    if not good:
        return {
            "status": ((), np.full(sweep_shape, int(Status.NOT_COMPUTED), dtype=np.int64), {"meaning": STATUS_DOC}),
            "message": ((), np.full(sweep_shape, case_message(Status.NOT_COMPUTED), dtype=object), {}),
        }, {}
    schema, coords = _layout(good[min(good)][0])
    full = {}
    for name, (dims, trailing, dtype, attrs) in schema.items():
        dtype = np.dtype(object) if np.dtype(dtype).kind in "OUS" else np.dtype(dtype)  # text: str objects
        full[name] = (dims[1:], indexing.LazilyIndexedArray(_StoredVariable(name, dtype, trailing, sweep_shape, chunk_of, row_of, good)), attrs)
    return full, coords


def _labelled(spec: SweepSpec, full: dict, coords: dict):
    import xarray as xr

    grid = spec.mode == "grid"
    dims = tuple(k for k, _ in spec.axes) if grid else ("case",)
    data = {name: (dims + tuple(vdims), arr, attrs) for name, (vdims, arr, attrs) in full.items()}
    ds = xr.Dataset(data, coords=coords)
    if not grid:
        ds = ds.assign_coords(case=np.arange(spec.n_cases))
    values, cols = (None, None) if grid else (spec.case_values(), spec.cases())
    for k, vals in spec.axes if grid else ((k, None) for k in spec.swept_keys):
        p, factor, unit = parse_key(k)
        dim, v = (k, np.asarray(vals)) if grid else ("case", np.asarray(list(values[k])))
        ds = ds.assign_coords({k: (dim, v, {"units": unit} if unit else {})})
        if p.name != k:
            si = np.asarray(vals, dtype=float) * factor if grid else cols[p.name]
            ds = ds.assign_coords({p.name: (dim, si, {"units": p.unit})})
    return ds


def open_sweep(store: str | os.PathLike, *, allow_partial: bool = False):
    """The sweep's labelled dataset, read lazily from the chunk files of `store` (its
    dimensions, variables and attrs: docs/sweeps.md, "Reading a store").

    Every chunk file's record is held to the spec when the store is opened, and each variable
    to its digest when it is read (SweepStoreError naming the file if it changed).
    `allow_partial`: with chunks missing or damaged, return the intact ones, the other cases
    NOT_COMPUTED (-11) with NaN values, and warn (`SweepStoreWarning`) naming them; without
    it such a store raises SweepStoreError, naming them and the repair (run the same
    `railgear sweep` again), as does a store whose manifest.json is damaged.
    """
    st = Store(store)
    if not st.root.is_dir():
        raise SweepStoreError(f"{st.root} is not a sweep store (no such directory)")
    m = st.read_manifest()
    if m is None:
        if st.is_store():
            raise SweepStoreError(f"{st.manifest_path} is missing; run the same `railgear sweep` (same spec, same --out) again to write it anew")
        raise SweepStoreError(f"{st.root} is not a sweep store (no manifest.json)")
    spec = SweepSpec.from_canonical(m["spec"], max_cases=NO_LIMIT)  # read_manifest checked it
    n = spec.n_cases
    chunk_of, row_of = spec.plan.assignment(n)
    good = _check_chunks(st, spec, chunk_of, row_of, allow_partial)
    sweep_shape = tuple(len(v) for _, v in spec.axes) if spec.mode == "grid" else (n,)
    full, coords = _case_arrays(spec, good, chunk_of, row_of, sweep_shape)
    full["case_index"] = ((), np.arange(n, dtype=np.int64).reshape(sweep_shape), {"long_name": "stable case index"})
    ds = _labelled(spec, full, coords)
    s = spec.settings
    for k, v in spec.fixed:
        ds.attrs[f"fixed.{k}"] = v
    ds.attrs.update(
        format=FORMAT,
        spec_hash=spec.hash,
        spec=json.dumps(m["spec"]),
        complete=int(len(good) == spec.n_chunks),
        n_cases=n,
        n_done=int(np.isin(chunk_of, list(good)).sum()),
        sample_rate_hz=s.sample_rate_hz,
        window_s=s.window_s if s.window_s is not None else s.duration_s,
        highpass_hz=s.highpass_hz if s.highpass_hz is not None else 0.0,
        status_meaning=STATUS_DOC,
    )
    return ds
