"""Reading a store: `open_sweep` assembles the labelled dataset from the verified chunk files."""

from __future__ import annotations

import json
import os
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


def _read_chunks(st: Store, m: dict) -> tuple[list, dict[int, str]]:
    """The verified chunk datasets (loaded) and {chunk: what is wrong} for the others."""
    import xarray as xr

    parts, damaged = [], {}
    for cid in sorted(int(k) for k in m["chunks"]):
        path = st.chunk_path(cid)
        reason = st.verify(path, m["chunks"][str(cid)])
        if reason is None:
            try:
                with xr.open_dataset(path, engine="h5netcdf") as ds:
                    parts.append(ds.load())
                continue
            except Exception as e:  # noqa: BLE001 - a file that passes its checksum but does not read
                reason = f"unreadable: {type(e).__name__}: {e}"
        damaged[cid] = reason
    if damaged:
        listing = ", ".join(f"{c} ({r})" for c, r in damaged.items())
        warnings.warn(
            f"{st.root}: chunk(s) {listing} are missing or damaged: their cases read as not computed "
            f"(status {int(Status.NOT_COMPUTED)}); run the sweep again to recompute them",
            SweepStoreWarning,
            stacklevel=3,
        )
    return parts, damaged


def _case_arrays(parts: list, n: int, damaged: dict[int, str]) -> tuple[dict, dict]:
    """Per-case variables over all n cases ({name: (dims, values, attrs)}) and the coordinates."""
    full = {}
    pending = case_message(Status.NOT_COMPUTED)
    if not parts:
        full["status"] = (("case",), np.full(n, int(Status.NOT_COMPUTED), dtype=np.int64), {"meaning": STATUS_DOC})
        full["message"] = (("case",), np.full(n, pending, dtype=object), {})
        return full, {}
    ref = parts[0]
    for name, var in ref.data_vars.items():
        shape = (n,) + var.shape[1:]
        if name == "status":
            arr = np.full(shape, int(Status.NOT_COMPUTED), dtype=np.int64)
        elif name == "chunk":
            arr = np.full(shape, -1, dtype=np.int64)
        elif name == "message":
            arr = np.full(shape, pending, dtype=object)
        else:
            arr = np.full(shape, np.nan)
        for p in parts:
            arr[p["case"].values] = p[name].values
        full[name] = (var.dims, arr, var.attrs)
    coords = {k: ref.coords[k] for k in ref.coords if k != "case"}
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

    Every chunk file is checked against the size and sha256 the manifest records. Cases not
    computed yet, and those of a missing or damaged chunk (a `SweepStoreWarning` names
    them), have status NOT_COMPUTED (-11) and NaN values. attrs carry the spec hash, the spec
    (JSON) and whether the sweep is complete.
    """
    st = Store(store)
    if not st.root.is_dir():
        raise SweepStoreError(f"{st.root} is not a sweep store (no such directory)")
    m = st.read_manifest()
    if m is None:
        raise SweepStoreError(f"{st.root} is not a sweep store (no manifest.json)")
    spec = SweepSpec.from_dict(spec_dict_from_canonical(m["spec"], max_cases=m["n_cases"]))
    n = m["n_cases"]
    parts, damaged = _read_chunks(st, m)
    full, coords = _case_arrays(parts, n, damaged)
    full["message"] = (full["message"][0], np.asarray(full["message"][1], dtype=str), full["message"][2])
    full["case_index"] = (("case",), np.arange(n, dtype=np.int64), {"long_name": "stable case index"})
    ds = _label_grid(spec, full, coords) if spec.mode == "grid" else _label_list(spec, full, coords, n)
    s = spec.s
    for k, v in spec.fixed:
        ds.attrs[f"fixed.{k}"] = v
    n_read = sum(int(p.sizes["case"]) for p in parts)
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
