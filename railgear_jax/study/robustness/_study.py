"""`robustness(out, config)`: the local sensitivities, the calibration, the global study and
the comparison of the findings at the defaults and at the calibrated values, as resumable
stages.

Each stage is recorded in `stages.json` with a fingerprint of what it ran with, through the
mechanism of `reproduce` (`reproduce._study`); a stage whose files are present with the same
fingerprint is loaded, not recomputed (`force=True` redoes all). The global study's sweeps go
to `global-<form>-<fingerprint>/` in `out` and resume there by the sweep store's own
record; the comparison's two `reproduce` runs go to `reproduce-defaults/` and
`reproduce-calibrated/`, and resume there by `reproduce`'s own stages.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import sys
import time

import numpy as np

from ..reproduce._study import _read_stages, _stage_done, _write_stages
from . import _outputs
from ._config import (
    CALIBRATION_FILES,
    COMPARISON_FILES,
    GLOBAL_FILES,
    QUICK,
    SENSITIVITY_FILES,
    RobustnessConfig,
)

#: The unit of each short-form finding's value (the paper form's, then the span form's).
_UNITS = {"cf_change_20mm": "%", "others_below_1pct": "%", "longitudinal_gap": "points", "indicators_monotonic": "points",
          "cf_linear_in_length": "R^2", "cf_speed_slope": "log-log slope", "longitudinal_cf_oscillates_more": "ratio"}


def _log(msg: str, progress: bool) -> None:
    if progress:
        print(f"railgear robustness: {msg}", file=sys.stderr, flush=True)


def short_forms(config: RobustnessConfig) -> tuple:
    """((vehicle -> (m,) findings, their m registry keys), ...): the paper form (#3, #4, #6's
    gap; `config.form` its window) and the span form (#2, #5, #8, #10), both on the scan
    integrator so that forward mode applies."""
    import jax.numpy as jnp

    from ..findings._paper_form import PAPER_FORM_FINDINGS, paper_form
    from ..findings._span_form import SPAN_FINDINGS, span_form

    form = dict(config.form)

    def paper(v):
        y = paper_form(v, solver="scan", **form)
        return jnp.stack([g(y) for g in PAPER_FORM_FINDINGS.values()])

    return ((paper, tuple(PAPER_FORM_FINDINGS)), (span_form, SPAN_FINDINGS))


def sensitivity_findings() -> tuple[str, ...]:
    """The registry keys the local sensitivities cover, in the order of `short_forms`."""
    return tuple(k for _, keys in short_forms(RobustnessConfig()) for k in keys)


def compute_sensitivities(config: RobustnessConfig, progress: bool = False) -> list[dict]:
    """Each short-form finding's value at the defaults and (high - low) dF/dtheta for each of
    `config.assumption_names`, by forward mode, with the finding at each end of each range
    (one at a time); rows ranked by |scaled| per finding."""
    from ..._assumption_model import assumption
    from ..findings._sensitivity import local_sensitivities

    names = config.assumption_names
    rows = []
    for f, keys in short_forms(config):
        _log(f"sensitivities: {', '.join(keys)} ...", progress)
        value, scaled = local_sensitivities(f, names)
        value, scaled = np.asarray(value), np.asarray(scaled)
        ends = range_ends(f, names)
        for i, key in enumerate(keys):
            order = np.argsort(-np.abs(scaled[i]))
            for rank, j in enumerate(order, 1):
                a = assumption(names[j])
                rows.append({"finding": key, "rank": rank, "assumption": names[j], "unit": a.unit, "low": a.low,
                             "high": a.high, "default": a.value, "short_form_value": float(value[i]),
                             "scaled_sensitivity": float(scaled[i, j]), "value_at_low": float(ends[j, 0, i]),
                             "value_at_high": float(ends[j, 1, i])})
    return rows


def range_ends(f, names) -> np.ndarray:
    """The short form `f` (vehicle -> (m,)) with one assumption at a time at its low and at its
    high end, the others at their defaults: (k, 2, m)."""
    import jax

    from ..._assumption_model import assumption, with_assumption
    from ...vehicle import Vehicle

    f = jax.jit(f)
    return np.array([[np.asarray(f(with_assumption(Vehicle(), n, x))) for x in (assumption(n).low, assumption(n).high)]
                     for n in names])


def compute_calibration(config: RobustnessConfig, progress: bool = False) -> dict:
    """The calibration: run again (`config.recalibrate`) or the stored table."""
    from ..._calibrated import CALIBRATION
    from ..findings._calibration import calibrate, range_record

    if config.recalibrate:
        return {**calibrate(iterations=config.iterations, progress=progress, **dict(config.form)), "source": "computed"}
    return {**CALIBRATION, **range_record(CALIBRATION["names"], CALIBRATION["values"]),
            "source": "stored: railgear_jax.study.findings.CALIBRATION"}


def _calibration_rows(cal: dict) -> list[dict]:
    from ..._assumption_model import assumption

    return [{"assumption": n, "unit": assumption(n).unit, "low": lo, "high": hi, "default": d, "calibrated": x,
             "range_distance": r, "loss_at_defaults": cal["loss_at_defaults"], "loss": cal["loss"]}
            for n, lo, hi, d, x, r in zip(cal["names"], cal["low"], cal["high"], cal["defaults"], cal["values"], cal["range_distance"])]


def compute_global(out, config: RobustnessConfig, progress: bool = False) -> list[dict]:
    """The global study: `config.global_points` points of a Latin hypercube over each of
    `config.global_forms`' leading assumptions, each run (or resumed) through the sweep engine into its
    store in `out`; per form, finding and assumption a row of `GLOBAL_COLUMNS`."""
    from ..findings._global import design_spec, global_study, rank_significance

    rows = []
    for form in config.global_forms:
        _log(f"global: {config.global_points} points x {len(form.cases)} cases of the {form.name} form ...", progress)
        spec = design_spec(form.leading, config.global_points, seed=config.global_seed, form=form)
        # the store is named by what it holds: a changed design goes to a store of its own
        fp = dataclasses.replace(config, global_forms=(form,)).fingerprint("global_points", "global_seed", "global_forms")
        store = out.requested / f"global-{form.name}-{fp[:8]}"
        g = global_study(spec, store, form=form, progress=progress)
        for key in form.findings:
            frac, m = g.fraction(key)
            lo, hi = (g.extremes(key)["min"][0], g.extremes(key)["max"][0]) if m else (float("nan"), float("nan"))
            for rank, (name, rho, src) in enumerate(g.ranking(key), 1):
                rows.append({"form": form.name, "finding": key, "points": m, "holds_fraction": frac, "min": lo, "max": hi,
                             "r2": g.r2(key), "significance": float(rank_significance(max(m, 2))), "rank": rank,
                             "assumption": name, "rank_correlation": rho, "src": src})
    return rows


def compute_comparison(out, config: RobustnessConfig, cal: dict, sensitivities: list[dict], global_rows: list[dict] = (),
                       progress: bool = False) -> list[dict]:
    """The registry's verdicts on `reproduce` at the defaults and at the calibrated values, with
    the first-order interval of each short-form finding over the plausible ranges, the one at
    a time reading and the global study's."""
    from ..._assumption_model import with_assumption
    from ..._io import output_dir
    from ...vehicle import Vehicle
    from ..findings import FINDINGS, evaluate
    from ..reproduce import reproduce

    vehicle = Vehicle()
    for n, x in zip(cal["names"], cal["values"]):
        vehicle = with_assumption(vehicle, n, x)
    _log("comparison: reproduce at the defaults ...", progress)
    at_defaults = evaluate(reproduce(output_dir(out.requested / "reproduce-defaults"), config.study, progress=progress))
    _log("comparison: reproduce at the calibrated values ...", progress)
    at_calibrated = evaluate(reproduce(output_dir(out.requested / "reproduce-calibrated"), config.study, vehicle=vehicle, progress=progress))
    rows = []
    for key, f in FINDINGS.items():
        d, c = at_defaults[key], at_calibrated[key]
        mine = [r for r in sensitivities if r["finding"] == key]
        low = high = float("nan")
        across = ends = "not measured (no short form)"
        if mine:
            low, high = _outputs.first_order_interval(float(d.value), mine[0]["short_form_value"], [r["scaled_sensitivity"] for r in mine])
            across = _outputs.holds_across(f, low, high)
            ends = _outputs.holds_at_ends(f, float(d.value), mine)
        rows.append({"finding": key, "row": f.row, "figure": f.figure, "claim": f.claim, "criterion": f.criterion,
                     "value_defaults": _outputs_value(d.value), "verdict_defaults": d.word,
                     "value_calibrated": _outputs_value(c.value), "verdict_calibrated": c.word,
                     "changed": d.holds != c.holds, "first_order_low": low, "first_order_high": high,
                     "holds across the plausible ranges? (first order)": across,
                     "holds at every range end? (one at a time)": ends,
                     "holds across the plausible ranges? (global)": _outputs.holds_globally(global_rows, key)})
    return rows


def _outputs_value(v) -> str:
    a = np.atleast_1d(np.asarray(v, dtype=float))
    return " ".join("nan" if np.isnan(x) else f"{x:.6g}" for x in a)


def _read_rows(path, ints=(), floats=()) -> list[dict]:
    """A stage's CSV as rows, the named columns read back as int and float (others: str)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r.update({k: int(r[k]) for k in ints})
        r.update({k: float(r[k]) for k in floats})
    return rows


def _read_sensitivities(path) -> list[dict]:
    return _read_rows(path, ("rank",), ("low", "high", "default", "short_form_value", "scaled_sensitivity",
                                         "value_at_low", "value_at_high"))


def _read_global(path) -> list[dict]:
    return _read_rows(path, ("points", "rank"), ("holds_fraction", "min", "max", "r2", "significance",
                                                  "rank_correlation", "src"))


def _stage(out, stages: dict, timings: dict, name: str, number: int, fingerprint: str, files, load, compute,
           what: str, progress: bool):
    """One resumable stage: `load()` when its `files` of an earlier run with this `fingerprint`
    are in `out`, else `compute()` (which writes them) and the stage recorded in stages.json."""
    t0 = time.perf_counter()
    if _stage_done(out, stages, name, fingerprint, files):
        _log(f"stage {number}/4 {name}: already done, loading {files[0]}", progress)
        result = load()
    else:
        _log(f"stage {number}/4 {name}: {what} ...", progress)
        result = compute()
        stages[name] = {"fingerprint": fingerprint, "wall_s": time.perf_counter() - t0}
        _write_stages(out, stages)
    timings[f"{name}_s"] = time.perf_counter() - t0
    return result


def robustness(out, config: RobustnessConfig = QUICK, *, force: bool = False, progress: bool = True) -> dict:
    """Run the robustness study into folder `out` (a path or an `OutputDir`); returns a summary
    dict (the stages' results and timings). Files: sensitivities.csv, tornado_<finding>.png,
    calibration.json, calibration.csv, global.csv, global_indices.png, comparison.csv,
    stages.json, the global study's sweep stores (global-<form>/) and the two `reproduce`
    folders of the comparison."""
    from ..._io import output_dir
    from ..._precision import require_x64
    require_x64("robustness")
    if not isinstance(config, RobustnessConfig):
        raise TypeError(f"config must be a RobustnessConfig, got {type(config).__name__}")
    out = output_dir(out, "railgear-robustness-")
    stages = {} if force else _read_stages(out)
    timings = {}

    covered = sensitivity_findings()
    names = config.assumption_names

    def sensitivities():
        rows = compute_sensitivities(config, progress)
        _outputs.write_csv(out, "sensitivities.csv", _outputs.SENSITIVITY_COLUMNS, rows)
        for k in covered:
            _outputs.write_tornado(out, k, [r for r in rows if r["finding"] == k], _UNITS[k])
        return rows

    sens = _stage(out, stages, timings, "sensitivities", 1, config.fingerprint("names", "form") + "-" + str(len(covered)),
                  SENSITIVITY_FILES + tuple(_outputs.tornado_name(k) for k in covered),
                  lambda: _read_sensitivities(out.requested / "sensitivities.csv"), sensitivities,
                  f"{len(covered)} findings x {len(names)} assumptions by forward mode", progress)

    def calibration():
        result = compute_calibration(config, progress)
        _outputs.write_json(out, "calibration.json", result)
        _outputs.write_csv(out, "calibration.csv", _outputs.CALIBRATION_COLUMNS, _calibration_rows(result))
        return result

    cal = _stage(out, stages, timings, "calibration", 2, config.fingerprint("recalibrate", "iterations", "form"),
                 CALIBRATION_FILES, lambda: json.loads((out.requested / "calibration.json").read_text()), calibration,
                 f"{config.iterations} optax iterations" if config.recalibrate else "the stored table", progress)

    def global_stage():
        rows = compute_global(out, config, progress)
        _outputs.write_csv(out, "global.csv", _outputs.GLOBAL_COLUMNS, rows)
        _outputs.write_global_indices(out, rows)
        return rows

    fp_global = config.fingerprint("global_points", "global_seed", "global_forms")
    global_rows = _stage(out, stages, timings, "global", 3, fp_global, GLOBAL_FILES,
                         lambda: _read_global(out.requested / "global.csv"), global_stage,
                         f"a Latin hypercube of {config.global_points} points over the leading six", progress)

    def comparison_stage():
        rows = compute_comparison(out, config, cal, sens, global_rows, progress)
        _outputs.write_csv(out, "comparison.csv", _outputs.COMPARISON_COLUMNS, rows)
        return rows

    comparison = _stage(out, stages, timings, "comparison", 4,
                        config.fingerprint("names", "form", "study") + "-" + json.dumps(cal["values"]) + "-" + fp_global,
                        COMPARISON_FILES, lambda: _read_rows(out.requested / "comparison.csv"), comparison_stage,
                        "the findings registry at the defaults and at the calibrated values", progress)
    _log(f"done in {sum(timings.values()):.1f} s -> {out.where()}", progress)
    return {"sensitivities": sens, "calibration": cal, "global": global_rows, "comparison": comparison, "timings_s": timings,
            "out": str(out.path)}
