"""Reading a store: `open_sweep` assembles the labelled dataset, lazily, from the verified chunk files."""

from __future__ import annotations

import json
import os
import pathlib
import warnings

import numpy as np

from ..._status import Status
from ._compute import STATUS_DOC, case_message
from ._spec import FORMAT, SweepSpec, param_unit, parse_key
from ._specfile import spec_dict_from_canonical
from ._store import Store, SweepStoreError

__all__ = ["SweepStoreWarning", "open_sweep"]


class SweepStoreWarning(UserWarning):
    """A chunk of the store is missing or damaged; its cases read as not computed."""


def _verify_chunks(st: Store, m: dict) -> tuple[dict[int, pathlib.Path], dict[int, str]]:
    """{chunk: file} of the chunks whose file matches its recorded size and sha256, and
    {chunk: what is wrong} for the other listed ones (warned about)."""
    good, damaged = {}, {}
    for cid in sorted(int(k) for k in m["chunks"]):
        path = st.chunk_path(cid)
        reason = st.verify(path, m["chunks"][str(cid)])
        if reason is None:
            good[cid] = path
        else:
            damaged[cid] = reason
    if damaged:
        listing = ", ".join(f"{c} ({r})" for c, r in damaged.items())
        warnings.warn(
            f"{st.root}: chunk(s) {listing} are missing or damaged: their cases read as not computed "
            f"(status {int(Status.NOT_COMPUTED)}); run the sweep again to recompute them",
            SweepStoreWarning,
            stacklevel=3,
        )
    return good, damaged


def _schema(path: pathlib.Path):
    """The variables of one chunk file (names, dims, dtypes, attrs) and its non-case coordinates, loaded."""
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        coords = {k: ds.coords[k].load() for k in ds.coords if k != "case"}
        return {name: (v.dims, v.shape[1:], v.dtype, dict(v.attrs)) for name, v in ds.data_vars.items()}, coords


def _read_variable(path: str, name: str, dtype) -> np.ndarray:
    """One variable of one chunk file, read with h5py (the netCDF file is HDF5; no decoding is needed:
    floats keep their NaN, integers have no fill value, strings are variable-length UTF-8)."""
    import h5py

    with h5py.File(path, "r") as f:
        a = f[name][...]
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
    schema, coords = _schema(good[min(good)])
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
        pname, factor, unit = parse_key(k)
        coords[k] = (k, np.asarray(vals), {"units": unit} if unit else {})
        if pname != k:
            coords[pname] = (k, np.asarray(vals, dtype=float) * factor, {"units": param_unit(pname)})
    return xr.Dataset(data, coords=coords)


def _label_list(spec: SweepSpec, full: dict, coords: dict, n: int):
    import xarray as xr

    ds = xr.Dataset(full, coords=coords).assign_coords(case=np.arange(n))
    values, cols = spec.case_values(), spec.cases()
    for k in spec.swept_keys:
        pname, _, unit = parse_key(k)
        ds = ds.assign_coords({k: ("case", np.asarray(list(values[k])), {"units": unit} if unit else {})})
        if pname != k:
            ds = ds.assign_coords({pname: ("case", cols[pname], {"units": param_unit(pname)})})
    return ds


def open_sweep(store: str | os.PathLike):
    """The sweep's labelled dataset, assembled from the completed chunks of `store`.

    A grid has one dimension per swept key, named and valued as in the spec (e.g.
    ``spall_length_mm``, ``speed_kmh``, ``vehicle.kzp``), with the SI value as a second
    coordinate along it (``spall_length`` in m); a list has a ``case`` dimension with one
    coordinate per key. Variables: one per indicator, dims (*sweep dims, channel,
    wheelset); ``status`` and ``message`` per case (`railgear_jax.Status` codes); one
    variable per stored signal, named as the signal (e.g. ``gearbox_acc_z``, dims (*sweep
    dims, signal_time, wheelset), the unfiltered window, signal_time counted back from the
    end of the record); ``case_index`` (the stable case index) and ``chunk``.

    The variables are dask arrays with one block per sweep chunk, read from its chunk file
    (h5py) only when its values are asked for (`.values`, `.load()`, `.compute()`), so a
    store of many chunks opens in the time of its checksums and reading one indicator
    reads only that variable of each file. Every chunk file is checked against the size
    and sha256 the manifest records when the store is opened. Cases not
    computed yet, and those of a missing or damaged chunk (a `SweepStoreWarning` names
    them), have status NOT_COMPUTED (-11) and NaN values. attrs carry the spec hash, the spec
    (JSON) and whether the sweep is complete.
    """
    from dask.base import tokenize

    st = Store(store)
    if not st.root.is_dir():
        raise SweepStoreError(f"{st.root} is not a sweep store (no such directory)")
    m = st.read_manifest()
    if m is None:
        raise SweepStoreError(f"{st.root} is not a sweep store (no manifest.json)")
    spec = SweepSpec.from_dict(spec_dict_from_canonical(m["spec"], max_cases=m["n_cases"]))
    n = m["n_cases"]
    good, damaged = _verify_chunks(st, m)
    # the arrays' dask names: the same stored bytes give the same names (and cached reads)
    token = tokenize(str(st.root.resolve()), m["spec_hash"], sorted((k, m["chunks"][str(k)]["sha256"]) for k in good))
    full, coords = _lazy_case_arrays(spec, good, n, token)
    full["case_index"] = (("case",), np.arange(n, dtype=np.int64), {"long_name": "stable case index"})
    ds = _label_grid(spec, full, coords) if spec.mode == "grid" else _label_list(spec, full, coords, n)
    s = spec.s
    for k, v in spec.fixed:
        ds.attrs[f"fixed.{k}"] = v
    n_read = sum(len(spec.chunk(k)) for k in good)
    ds.attrs.update(
        format=FORMAT,
        spec_hash=m["spec_hash"],
        spec=json.dumps(m["spec"]),
        complete=int(len(m["chunks"]) == m["n_chunks"] and not damaged),
        n_cases=n,
        n_done=n_read,
        sample_rate_hz=s["sample_rate_hz"],
        window_s=s["window_s"] if s["window_s"] is not None else s["duration_s"],
        highpass_hz=s["highpass_hz"] if s["highpass_hz"] is not None else 0.0,
        status_meaning=STATUS_DOC,
    )
    return ds
