"""A global study of the leading assumptions: a Latin hypercube over their plausible ranges,
run through the sweep engine, and the findings its indicators carry, design point by point.

The design: n points of a Latin hypercube over the `[low, high]` of each named physical
assumption (by default the form's leading six, `GlobalForm.leading`: `LEADING`, the six that
move #3's short form most, or `SPAN_LEADING`, the span findings'; docs/robustness.md).
Each point runs the cases of a `GlobalForm` ((speed, spall length) pairs, width = depth =
4 mm) as an explicit `[[case]]` list of a sweep spec (`design_spec`); an assumption's value
goes onto the Vehicle leaves its `ASSUMPTIONS` entry's `paths` name ("vehicle.<field>",
every field of an entry that sets several). Two forms:

- `CONSTANT_FORM`: the healthy pinion and the paper's 20 mm spall at 70 km/h, constant speed:
  #3, #4 and #6's size (`GLOBAL_FINDINGS`), read by the registry's measures from eq. (30) of
  each indicator;
- `SPAN_FORM`: the span form's traction windows (`SPAN_CASES`: the healthy pinion at 10-70 km/h,
  the paper's lengths at 70 km/h): #2, #5, #8 and #10 (`SPAN_FINDINGS`), read by
  `span_measures` with the max-based crest factor.

The analysis (`analyse_global`, from `open_sweep`'s dataset): per design point the form's
findings, each judged by the registry's predicate (`FINDINGS`). For each finding: the
fraction of the design points where the paper's claim holds, the range reached with the
assumption values at its ends, and which assumptions decide it (Spearman rank correlation
and standardized regression coefficients of the finding on the assumptions).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

from ..._assumption_model import assumption, assumption_fields
from ..._defaults import DEFAULT_SPALL_SIZE
from ..._units import MM
from ..sweep._schema import VEHICLE_PREFIX
from ._global_forms import CHANNELS, CONSTANT_FORM, LEADING, GlobalForm
from ._registry import FINDINGS


def latin_hypercube(n: int, k: int, seed: int = 0) -> np.ndarray:
    """A Latin hypercube of n points in [0, 1)^k, (n, k): each of the n equal strata of
    each variable holds exactly one point, placed uniformly within it (numpy's Generator)."""
    if not (isinstance(n, int) and n >= 2 and isinstance(k, int) and k >= 1):
        raise ValueError(f"latin_hypercube: n must be an int >= 2 and k an int >= 1, got n={n!r}, k={k!r}")
    rng = np.random.default_rng(seed)
    strata = np.argsort(rng.random((n, k)), axis=0)  # an independent permutation per column
    return (strata + rng.random((n, k))) / n


@functools.cache
def _vehicle():
    from ...vehicle import Vehicle

    return Vehicle()


def case_keys(name: str) -> tuple[str, ...]:
    """The sweep keys ("vehicle.<field>") that assumption `name` sets, from its `paths`.

    Raises:
        ValueError: an unknown name, an entry that is not physical, one on no Vehicle field.
    """
    a = assumption(name)
    fields = assumption_fields(name, _vehicle())
    if not a.is_physical or not fields:
        raise ValueError(f"assumption {name!r} cannot be swept: it is {a.kind} and sets {list(a.paths) or 'no model field'}; "
                         "a global study takes physical assumptions on Vehicle leaves")
    return tuple(VEHICLE_PREFIX + f for f in fields)


def design_points(names: Sequence[str] = LEADING, n: int = 32, seed: int = 0) -> np.ndarray:
    """The Latin hypercube scaled to each assumption's [low, high], SI, (n, len(names))."""
    for name in names:
        case_keys(name)
    lo = np.array([assumption(m).low for m in names])
    hi = np.array([assumption(m).high for m in names])
    return lo + latin_hypercube(n, len(names), seed) * (hi - lo)


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else repr(v)


def spec_toml(spec: Mapping) -> str:
    """A spec dict ([sweep], [fixed], [[case]]) as TOML text."""
    lines = []
    for section in ("sweep", "fixed"):
        if section in spec:
            lines += [f"[{section}]"] + [f'"{k}" = {_toml_value(v)}' for k, v in spec[section].items()] + [""]
    for case in spec.get("case", ()):
        lines += ["[[case]]"] + [f'"{k}" = {_toml_value(v)}' for k, v in case.items()] + [""]
    return "\n".join(lines)


def design_spec(
    names: Sequence[str] | None = None,
    n: int = 32,
    *,
    seed: int = 0,
    points: np.ndarray | None = None,
    form: GlobalForm = CONSTANT_FORM,
    duration_s: float | None = None,
    window_s: float | None = None,
    chunk_size: int = 16,
    path: str | os.PathLike | None = None,
) -> dict:
    """The sweep spec of a design: each point (a row of `points`, default
    `design_points(names, n, seed)`, SI; `names` by default the form's `leading`) at each of
    `form`'s cases, a `[[case]]` per pair (the
    cases of a point next to each other); `duration_s` and `window_s` replace the form's;
    written as TOML to `path` if given. Returns the spec dict (`run_sweep` and
    `load_sweep_spec` read it)."""
    if not isinstance(form, GlobalForm):
        raise TypeError(f"design_spec: form must be a GlobalForm (CONSTANT_FORM or SPAN_FORM), got {type(form).__name__}")
    names = form.leading if names is None else tuple(names)
    points = design_points(names, n, seed) if points is None else np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != len(names):
        raise ValueError(f"design_spec: points must be (n, {len(names)}) for {list(names)}, got shape {points.shape}")
    keys = [case_keys(m) for m in names]
    cases = [
        {"speed_kmh": float(v), "spall_length_mm": float(a), **{k: float(x) for ks, x in zip(keys, p) for k in ks}}
        for p in points for v, a in form.cases
    ]
    settings = dict(form.settings)
    settings.update({k: float(v) for k, v in (("duration_s", duration_s), ("window_s", window_s)) if v is not None})
    spec = {
        "sweep": {
            "name": "global_study",
            "description": f"Latin hypercube of {len(points)} points (seed {seed}) over {', '.join(names)}, {form.name} form",
            **settings, "chunk_size": int(chunk_size),
        },
        "fixed": {**dict(form.fixed), "spall_width_mm": DEFAULT_SPALL_SIZE / MM, "spall_depth_mm": DEFAULT_SPALL_SIZE / MM},
        "case": cases,
    }
    if path is not None:
        pathlib.Path(path).write_text(spec_toml(spec))
    return spec


# ---- the analysis -------------------------------------------------------------------------------


def _ranks(x: np.ndarray) -> np.ndarray:
    """Ranks along axis 0 (ties broken by order: the values of a design are continuous)."""
    return np.argsort(np.argsort(x, axis=0), axis=0).astype(float)


def _standardized(x: np.ndarray) -> np.ndarray:
    return (x - x.mean(axis=0)) / x.std(axis=0)


def decisive(design: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(Spearman rank correlation (k,), standardized regression coefficients (k,), R^2 of the
    linear fit) of the finding `y` (n,) on the design's columns (n, k), over the finite y."""
    ok = np.isfinite(y)
    x, y = design[ok], y[ok]
    if y.size < design.shape[1] + 2 or np.ptp(y) == 0:
        nan = np.full(design.shape[1], np.nan)
        return nan, nan, float("nan")
    rho = (_standardized(_ranks(x)) * _standardized(_ranks(y))[:, None]).mean(axis=0)
    xs, ys = _standardized(x), _standardized(y)
    src, *_ = np.linalg.lstsq(xs, ys, rcond=None)
    r2 = 1.0 - np.sum((ys - xs @ src) ** 2) / np.sum(ys**2)
    return rho, src, float(r2)


def rank_significance(n: int) -> float:
    """|Spearman rho| beyond which it differs from 0 at the 5 % level for n points (two-sided,
    the large-sample normal approximation 1.96 / sqrt(n - 1))."""
    return 1.96 / np.sqrt(n - 1)


@dataclasses.dataclass(frozen=True)
class GlobalStudy:
    """The findings over a design.

    Attributes:
        names: the assumptions, in the design's column order.
        design: their values at each design point, SI, (n, k).
        values: finding key -> its value at each point (n,) (nan: not measured, e.g. a failed case).
        holds: finding key -> the registry's predicate at each point (n,): 1.0, 0.0 or nan.
        form: the cases each point ran; window_s: the indicators' window, s.
    """

    names: tuple[str, ...]
    design: np.ndarray
    values: dict
    holds: dict
    form: GlobalForm
    window_s: float

    @property
    def speeds_kmh(self) -> tuple[float, ...]:
        """The distinct speeds of the form's cases, km/h."""
        return tuple(sorted({v for v, _ in self.form.cases}))

    def fraction(self, key: str) -> tuple[float, int]:
        """(fraction of the measured design points where the claim holds, points measured)."""
        h = self.holds[key][np.isfinite(self.holds[key])]
        return (float(h.mean()) if h.size else float("nan")), int(h.size)

    def positive(self, key: str) -> float:
        """Fraction of the measured design points where the finding's value is > 0 (the
        paper's direction for #3 and #6's gap)."""
        v = self.values[key][np.isfinite(self.values[key])]
        return float((v > 0).mean()) if v.size else float("nan")

    def extremes(self, key: str) -> dict:
        """{"min"/"max": (value, {assumption: value at that point, SI})} over the measured points."""
        v = self.values[key]
        out = {}
        for end, i in (("min", np.nanargmin(v)), ("max", np.nanargmax(v))):
            out[end] = (float(v[i]), dict(zip(self.names, map(float, self.design[i]))))
        return out

    def ranking(self, key: str) -> list[tuple[str, float, float]]:
        """[(assumption, rank correlation, standardized regression coefficient)], most
        decisive first (by |rank correlation|); and see `r2`."""
        rho, src, _ = decisive(self.design, self.values[key])
        return sorted(zip(self.names, map(float, rho), map(float, src)), key=lambda t: -abs(t[1]) if np.isfinite(t[1]) else 0.0)

    def r2(self, key: str) -> float:
        """R^2 of the finding's linear fit on the assumptions (how far the SRCs explain it)."""
        return decisive(self.design, self.values[key])[2]

    def report(self) -> str:
        """Per finding: the claim, the fraction where it holds, the range with the assumption
        values at its ends, and the ranking (Markdown)."""
        speeds = ", ".join(f"{v:g}" for v in self.speeds_kmh)
        out = [(f"Design: {len(self.design)} points over {len(self.names)} assumptions, the {self.form.name} form "
                f"({len(self.form.cases)} cases per point at {speeds} km/h), indicators over the last {self.window_s:g} s."), ""]
        for key in self.values:
            f = FINDINGS[key]
            frac, m = self.fraction(key)
            out += [f"### #{f.row} {key}: {f.claim}", "",
                    (f"{f.quantity}; claim: {f.criterion}. Holds at {frac:.0%} of {m} design points; "
                     f"value > 0 at {self.positive(key):.0%}.")]
            if m:
                for end, (v, at) in self.extremes(key).items():
                    vals = ", ".join(f"{n} = {x:.4g}" for n, x in at.items())
                    out.append(f"- {end} {v:+.4g} at {vals}")
                out += ["", "| assumption | low .. high | rank correlation | SRC |", "| --- | --- | --- | --- |"]
                for n, rho, src in self.ranking(key):
                    a = assumption(n)
                    out.append(f"| {n} | {a.low:.4g} .. {a.high:.4g} {a.unit} | {rho:+.3f} | {src:+.3f} |")
                out += ["", (f"R^2 of the linear fit: {self.r2(key):.3f}; a rank correlation beyond "
                             f"+-{rank_significance(m):.3f} differs from 0 at the 5 % level ({m} points).")]
            out.append("")
        return "\n".join(out)


def _names_in(keys: Sequence[str]) -> tuple[str, ...]:
    """The physical assumptions whose every Vehicle key is among `keys`, in the keys' order."""
    from ..._assumptions import ASSUMPTIONS

    found = {}
    for name, a in ASSUMPTIONS.items():
        if a.is_physical and assumption_fields(name, _vehicle()):
            ks = case_keys(name)
            if all(k in keys for k in ks):
                found[name] = min(list(keys).index(k) for k in ks)
    return tuple(sorted(found, key=found.get))


def _case_speeds(ds) -> np.ndarray:
    """Each case's speed, km/h: its own coordinate, or the spec's [fixed] one."""
    if "speed_kmh" in ds.coords:
        return np.asarray(ds.coords["speed_kmh"].values, dtype=float)
    return np.full(ds.sizes["case"], float(ds.attrs.get("fixed.speed_kmh", np.nan)))


def analyse_global(ds, names: Sequence[str] | None = None, form: GlobalForm = CONSTANT_FORM) -> GlobalStudy:
    """The findings of a design's sweep: `ds` is `open_sweep`'s dataset (or a store path) of
    a case list that runs each design point at each of `form`'s cases (`design_spec`); a
    case that did not run OK (status != 0) counts as not measured.

    `names` defaults to the physical assumptions whose Vehicle keys the cases carry.

    Raises:
        ValueError: not a case list; a design point without exactly one case per (speed,
            spall length) of the form, or with a case the form does not hold.
    """
    from ..sweep import open_sweep

    if not hasattr(ds, "data_vars"):
        ds = open_sweep(ds)
    if "case" not in ds.dims:
        raise ValueError("analyse_global: the sweep is a grid; a design runs as a [[case]] list (design_spec)")
    keys = [str(k) for k in ds.coords if str(k).startswith(VEHICLE_PREFIX)]
    names = _names_in(keys) if names is None else tuple(names)
    cols = np.stack([np.asarray(ds.coords[case_keys(n)[0]].values, dtype=float) for n in names], axis=1)
    design, point = np.unique(cols, axis=0, return_inverse=True)
    point = point.reshape(-1)
    lengths = np.asarray(ds.coords["spall_length_mm"].values, dtype=float)
    where = {(float(v), float(a)): j for j, (v, a) in enumerate(form.cases)}
    slot = np.array([where.get((float(v), float(a)), -1) for v, a in zip(_case_speeds(ds), lengths)])
    counts = np.zeros((len(design), len(form.cases)), dtype=int)
    np.add.at(counts, (point[slot >= 0], slot[slot >= 0]), 1)
    if np.any(slot < 0) or np.any(counts != 1):
        raise ValueError(f"analyse_global: each design point of the {form.name} form needs exactly one case at each of its "
                         f"(speed km/h, spall length mm) {[tuple(c) for c in form.cases]}; the cases give "
                         f"{counts.min()}..{counts.max()} per pair and {int(np.sum(slot < 0))} case(s) outside them")
    ok = np.asarray(ds["status"].values) == 0
    order = np.empty((len(design), len(form.cases)), dtype=int)  # (points, the form's cases) -> case index
    order[point, slot] = np.arange(len(point))
    indicators = [k for k in ds.data_vars if "channel" in ds[k].dims]
    table = {d: {k: np.where(ok, np.asarray(ds[k].sel(channel=ch).isel(wheelset=0).values, dtype=float), np.nan)[order]
                 for k in indicators} for d, ch in CHANNELS.items()}
    values = {k: np.empty(len(design)) for k in form.findings}
    holds = {k: np.empty(len(design)) for k in form.findings}
    for i in range(len(design)):  # the measures read one design point at a time
        measured = form.measure({d: {k: v[i] for k, v in t.items()} for d, t in table.items()})
        for k in form.findings:
            h = FINDINGS[k].holds(measured[k])
            values[k][i] = float(measured[k])
            holds[k][i] = np.nan if h is None else float(h)
    return GlobalStudy(names, design, values, holds, form, float(ds.attrs.get("window_s", np.nan)))


def global_study(spec, out: str | os.PathLike, *, form: GlobalForm = CONSTANT_FORM, workers: int | None = None,
                 progress: bool = True, max_chunks: int | None = None) -> GlobalStudy:
    """Run (or resume) a design's sweep (`spec`: `design_spec`'s dict for `form`, a SweepSpec
    or a TOML path) into the store `out` with the package's sweep engine (`run_sweep`:
    resumable, `workers` Dask processes), then `analyse_global` of the store."""
    from ..sweep import run_sweep

    run_sweep(spec, out, progress=progress, workers=workers, max_chunks=max_chunks)
    return analyse_global(out, form=form)
