"""Reading a store: `open_sweep` assembles the labelled dataset, lazily, from the chunk files that prove themselves."""

from __future__ import annotations

import json
import os
import pathlib
import warnings

import numpy as np

from ..._status import Status
from ._compute import STATUS_DOC, case_message
from ._spec import FORMAT, SweepSpec
from ._schema import parse_key
from ._store import DIGEST_ATTR, NO_LIMIT, Store, SweepStoreError, read_variable


class SweepStoreWarning(UserWarning):
    """A chunk of the store is missing or damaged; its cases read as not computed."""


def _check_chunks(st: Store, spec: SweepSpec, allow_partial: bool) -> dict[int, pathlib.Path]:
    """{chunk: file} of the chunks whose file is whole chunk k of `spec`. A chunk missing or
    damaged raises SweepStoreError naming it, or (allow_partial) is warned about."""
    good, bad = {}, {}
    for cid, path in st.chunk_files().items():
        problem, _ = st.check_chunk(spec, cid, path, full=False)
        if problem is None:
            good[cid] = path
        elif 0 <= cid < spec.n_chunks:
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

    plain = lambda v: {a: x for a, x in v.attrs.items() if a != DIGEST_ATTR}  # noqa: E731
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        coords = {}
        for k in ds.coords:
            if k != "case":
                coords[k] = ds.coords[k].load()
                coords[k].attrs = plain(coords[k])
        return {name: (v.dims, v.shape[1:], v.dtype, plain(v)) for name, v in ds.data_vars.items()}, coords


def _read_variable(path: str, name: str, dtype) -> np.ndarray:
    """One variable of one chunk file, read with h5py and checked against its digest (the netCDF
    file is HDF5; no decoding is needed: floats keep their NaN, integers have no fill value,
    strings are variable-length UTF-8)."""
    a = read_variable(path, name)
    if dtype == object:
        a = np.array([x.decode() if isinstance(x, bytes) else str(x) for x in a.reshape(-1)], dtype=object).reshape(a.shape)
    elif a.dtype != dtype:
        raise TypeError(f"{path}: variable {name} is {a.dtype}, the store's first chunk has {dtype}")
    return a


def _fill_of(name: str, dtype):
    if name == "status":
        return int(Status.NOT_COMPUTED)
    if name == "chunk":
        return -1
    if name == "message":
        return case_message(Status.NOT_COMPUTED)
    return np.nan


def _lazy_case_arrays(spec: SweepSpec, good: dict[int, pathlib.Path], n: int, token: str) -> tuple[dict, dict]:
    """Per-case variables over all n cases as dask arrays, one block per sweep chunk, read from its
    file only when computed ({name: (dims, array, attrs)}), and the coordinates.

    A chunk not stored (or damaged) is a block of fill values: NOT_COMPUTED status, NaN.
    """
    import dask.array as da
    from dask.highlevelgraph import HighLevelGraph

    full = {}
    pending = case_message(Status.NOT_COMPUTED)
    if not good:
        full["status"] = (("case",), np.full(n, int(Status.NOT_COMPUTED), dtype=np.int64), {"meaning": STATUS_DOC})
        full["message"] = (("case",), np.full(n, pending, dtype=object), {})
        return full, {}
    schema, coords = _layout(good[min(good)])
    order = [spec.chunk(k) for k in range(spec.n_chunks)]
    sizes = tuple(len(c) for c in order)
    perm = np.fromiter((i for c in order for i in c), dtype=np.int64, count=n)
    in_order = bool(np.array_equal(perm, np.arange(n)))
    for name, (dims, trailing, dtype, attrs) in schema.items():
        key = f"railgear-sweep-{name}-{token}"
        # text has a length per file: an object array of str
        dtype = np.dtype(object) if np.dtype(dtype).kind in "OUS" else np.dtype(dtype)
        zeros = (0,) * len(trailing)
        dsk = {}
        for k, size in enumerate(sizes):
            if k in good:
                dsk[(key, k, *zeros)] = (_read_variable, str(good[k]), name, dtype)
            else:
                dsk[(key, k, *zeros)] = (np.full, (size, *trailing), _fill_of(name, dtype), dtype)
        arr = da.Array(HighLevelGraph.from_collections(key, dsk, dependencies=()), key, (sizes, *((t,) for t in trailing)), dtype=dtype)
        if not in_order:
            # chunks grouped by compiled program hold cases out of order: put them back in case order
            arr = arr[np.argsort(perm)]
        full[name] = (dims, arr, attrs)
    return full, coords


def _label_grid(spec: SweepSpec, full: dict, coords: dict):
    import xarray as xr

    shape = tuple(len(v) for _, v in spec.axes)
    dims = tuple(k for k, _ in spec.axes)
    data = {name: (dims + tuple(vdims[1:]), arr.reshape(shape + arr.shape[1:]), attrs) for name, (vdims, arr, attrs) in full.items()}
    for k, vals in spec.axes:
        p, factor, unit = parse_key(k)
        coords[k] = (k, np.asarray(vals), {"units": unit} if unit else {})
        if p.name != k:
            coords[p.name] = (k, np.asarray(vals, dtype=float) * factor, {"units": p.unit})
    return xr.Dataset(data, coords=coords)


def _label_list(spec: SweepSpec, full: dict, coords: dict, n: int):
    import xarray as xr

    ds = xr.Dataset(full, coords=coords).assign_coords(case=np.arange(n))
    values, cols = spec.case_values(), spec.cases()
    for k in spec.swept_keys:
        p, _, unit = parse_key(k)
        ds = ds.assign_coords({k: ("case", np.asarray(list(values[k])), {"units": unit} if unit else {})})
        if p.name != k:
            ds = ds.assign_coords({p.name: ("case", cols[p.name], {"units": p.unit})})
    return ds


def open_sweep(store: str | os.PathLike, *, allow_partial: bool = False):
    """The sweep's labelled dataset, assembled from the chunk files of `store`.

    A grid has one dimension per swept key, named and valued as in the spec (e.g.
    ``spall_length_mm``, ``speed_kmh``, ``vehicle.kzp``), with the SI value as a second
    coordinate along it (``spall_length`` in m); a list has a ``case`` dimension with one
    coordinate per key. Variables: one per indicator, dims (*sweep dims, channel,
    wheelset); ``status`` and ``message`` per case (`railgear_jax.Status` codes); one
    variable per stored signal, named as the signal (e.g. ``gearbox_acc_z``, dims (*sweep
    dims, signal_time, wheelset), the unfiltered window, signal_time counted back from the
    end of the record); ``case_index`` (the stable case index) and ``chunk``.

    Every chunk file's record is held to the spec when the store is opened (its spec hash,
    chunk number and case indices). The variables are dask arrays with one block per chunk,
    read from its file (h5py) only when its values are asked for (`.values`, `.load()`,
    `.compute()`), each checked against its digest then (SweepStoreError naming the file if
    it changed). attrs carry the spec hash, the spec (JSON) and whether the sweep is complete.

    Args:
        allow_partial: with chunks missing (not computed yet) or damaged, return the intact
            ones, the other cases with status NOT_COMPUTED (-11) and NaN values, and warn
            (`SweepStoreWarning`) naming them; without it, such a store raises.

    Raises:
        SweepStoreError: `store` is not a store, its manifest.json is damaged, or (unless
            `allow_partial`) a chunk is missing or damaged: the message names them and says
            how to repair them (run the same `railgear sweep` again).
    """
    from dask.base import tokenize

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
    good = _check_chunks(st, spec, allow_partial)
    # the arrays' dask names: the same stored files give the same names (and cached reads)
    token = tokenize(str(st.root.resolve()), spec.hash, sorted((k, p.stat().st_mtime_ns, p.stat().st_size) for k, p in good.items()))
    full, coords = _lazy_case_arrays(spec, good, n, token)
    full["case_index"] = (("case",), np.arange(n, dtype=np.int64), {"long_name": "stable case index"})
    ds = _label_grid(spec, full, coords) if spec.mode == "grid" else _label_list(spec, full, coords, n)
    s = spec.settings
    for k, v in spec.fixed:
        ds.attrs[f"fixed.{k}"] = v
    ds.attrs.update(
        format=FORMAT,
        spec_hash=spec.hash,
        spec=json.dumps(m["spec"]),
        complete=int(len(good) == spec.n_chunks),
        n_cases=n,
        n_done=sum(len(spec.chunk(k)) for k in good),
        sample_rate_hz=s.sample_rate_hz,
        window_s=s.window_s if s.window_s is not None else s.duration_s,
        highpass_hz=s.highpass_hz if s.highpass_hz is not None else 0.0,
        status_meaning=STATUS_DOC,
    )
    return ds
