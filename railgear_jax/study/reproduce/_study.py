"""The whole study: `reproduce(out, config, vehicle=...)` runs the stages and writes summary.json.

A finished stage is not redone: `stages.json` records each stage with a fingerprint of the
inputs it ran with (the configuration and the vehicle), and a stage whose files are present
with the same fingerprint is loaded instead of recomputed (`force=True` redoes everything).
An interrupted run therefore resumes after the last finished stage.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import sys
import time

import numpy as np

from ...signal._registry import INDICATORS, PAPER_INDICATORS
from ._config import (
    FULL,
    SIMULATION_FILES,
    TVMS_FILES,
    TVMS_POINTS_PER_MESH,
    StudyConfig,
    simulation_fingerprint,
    tvms_fingerprint,
)
from ._indicator_results import CUTOFF_MARGIN
from ._figures import TVMS_FIGURES



def _log(msg: str, progress: bool) -> None:
    if progress:
        print(f"railgear reproduce: {msg}", file=sys.stderr, flush=True)


def _read_stages(out) -> dict:
    p = out.requested / "stages.json"
    try:
        return json.loads(p.read_text()) if p.exists() else {}
    except (OSError, json.JSONDecodeError):
        return {}


def _write_stages(out, stages: dict) -> None:
    text = json.dumps(stages, indent=1)
    out.write("stages.json", lambda p: p.write_text(text))


def _stage_done(out, stages: dict, name: str, fingerprint: str, files) -> bool:
    """Whether the stage's files of an earlier run, with this fingerprint, are in the folder asked for."""
    s = stages.get(name)
    return bool(s) and s.get("fingerprint") == fingerprint and all((out.requested / f).exists() for f in files)


def _stage_tvms(out, stages, vehicle, progress) -> list:
    """Stage 1: Figs. 4-6 of the vehicle's gear pair."""
    from .. import _tvms_study

    fp = tvms_fingerprint(vehicle)
    if _stage_done(out, stages, "tvms", fp, TVMS_FILES):
        _log("stage 1/3 tvms (Figs. 4-6): already done, loading", progress)
        return json.loads((out.requested / "tvms_loss_table.json").read_text())
    _log("stage 1/3 tvms (Figs. 4-6) ...", progress)
    t0 = time.perf_counter()
    rows = _tvms_study.run_study(out, vehicle.gear, points_per_mesh=TVMS_POINTS_PER_MESH)
    stages["tvms"] = {"fingerprint": fp, "wall_s": time.perf_counter() - t0}
    _write_stages(out, stages)
    return rows


def _stage_simulation(out, stages, config, vehicle, progress):
    """Stage 2: the batched traction runs, stored as signals.nc."""
    import xarray as xr

    from ._runs import run_simulations

    fp = simulation_fingerprint(config, vehicle)
    if _stage_done(out, stages, "simulation", fp, SIMULATION_FILES):
        _log("stage 2/3 simulation: already done, loading signals.nc", progress)
        return xr.load_dataset(out.requested / "signals.nc", engine="h5netcdf")
    n = len(config.lengths_mm)
    _log(
        f"stage 2/3 simulation: {2 * n} cases (spall lengths {', '.join(f'{x:g}' for x in config.lengths_mm)} mm x smooth/"
        f"{config.track} track), {config.duration:g} s traction run from {config.start_speed_kmh:g} km/h each, one batched call ...",
        progress,
    )
    t0 = time.perf_counter()
    sig = run_simulations(config, vehicle, progress=progress)
    out.write("signals.nc", lambda p: sig.to_netcdf(p, engine="h5netcdf"))
    stages["simulation"] = {"fingerprint": fp, "wall_s": time.perf_counter() - t0}
    _write_stages(out, stages)
    return sig


def reproduce(out, config: StudyConfig = FULL, *, vehicle=None, force: bool = False, progress: bool = True) -> dict:
    """Run the paper's Section 4 study into folder `out` (created); returns the summary dict.

    Args:
        out: output folder, or an `OutputDir` (`railgear_jax._io`): when writing into it
            fails with OSError (the disk filled, the folder went away), that file and all
            after it go to a fresh folder `railgear-reproduce-*` in the system's temporary
            directory, stderr says which, and it is `out.path` afterwards. Finished stages
            are read from the folder asked for. config: what to simulate (`FULL`, `QUICK` or a `StudyConfig`).
        vehicle: the `Vehicle` to study (default `Vehicle()`); the TVMS stage uses its gear.
        force: recompute stages already finished in `out` with the same inputs.
        progress: progress lines on stderr.

    See the package docstring for the files.
    """
    import jax

    from ..._io import output_dir
    from ..._precision import require_x64
    from ...vehicle._vehicle import Vehicle
    from ._analysis import analyse
    from ._figures import write_figures

    require_x64("reproduce")
    vehicle = Vehicle() if vehicle is None else vehicle
    if not isinstance(vehicle, Vehicle):
        raise TypeError(f"vehicle must be a railgear_jax.Vehicle, got {type(vehicle).__name__}")
    if not isinstance(config, StudyConfig):
        raise TypeError(f"config must be a StudyConfig, got {type(config).__name__}")
    out = output_dir(out, "railgear-reproduce-")
    t_start = time.perf_counter()
    stages = {} if force else _read_stages(out)
    timings = {}

    t0 = time.perf_counter()
    tvms_rows = _stage_tvms(out, stages, vehicle, progress)
    timings["tvms_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    sig = _stage_simulation(out, stages, config, vehicle, progress)
    timings["simulation_s"] = time.perf_counter() - t0
    status = np.asarray(sig.status.values)
    if np.any(status != 0):
        from ..._status import status_message

        bad = sorted({int(s) for s in status.ravel() if s != 0})
        _log(f"WARNING: failed cases, status {status.tolist()} ({'; '.join(f'{c}: {status_message(c)}' for c in bad)})", progress)

    # stage 3: analysis and figures (cheap: always redone)
    t0 = time.perf_counter()
    _log("stage 3/3 analysis and figures (Figs. 8-14) ...", progress)
    analysis = analyse(sig, config, vehicle)
    files = write_figures(analysis, out, config, vehicle)
    timings["analysis_s"] = time.perf_counter() - t0
    timings["total_s"] = time.perf_counter() - t_start
    summary = {
        "description": "railgear reproduce: the paper's Section 4 study (Figs. 4-6, 8-14); SI units unless a key says _mm, _kmh, _percent or _db",
        "config": dataclasses.asdict(config),
        "vehicle_fingerprint": simulation_fingerprint(config, vehicle).rsplit("-", 1)[-1],
        "solver": sig.attrs.get("solver"),
        "dt_s": float(sig.attrs.get("dt_s", float("nan"))),
        "simulation_wall_s": float(sig.attrs.get("simulation_wall_s", float("nan"))),
        "track_irregular": sig.attrs.get("track_irregular"),
        "tvms": tvms_rows,
        **analysis.summary(),
        "figures": {**TVMS_FIGURES, **files},
        # this invocation (a resumed run loads its finished stages) ...
        "timings_s": timings,
        # ... and the wall time each stage took when it was computed
        "stage_wall_s": {k: v.get("wall_s") for k, v in stages.items()},
        "jax_version": jax.__version__,
        "git": _git_revision(),
    }
    from ..findings import to_json as findings_json

    summary["findings"] = findings_json(summary)
    summary["headline"] = headline(summary)
    text = json.dumps(_finite(summary), indent=1)
    out.write("summary.json", lambda p: p.write_text(text))
    _log(f"done in {timings['total_s']:.1f} s -> {out.where()}", progress)
    return summary


def headline(summary: dict) -> list[str]:
    """The study's answer to the paper's Fig. 8 findings, as printable lines.

    The first line gives eq. (30) of the largest spall for the four indicators (last record,
    smooth track, vertical); the next two the verdicts of the findings registry
    (`railgear_jax.study.findings`) on the crest factor's size ("cf_change_20mm") and on the
    other three staying below 1 % ("others_below_1pct"), each with its criterion; the last
    counts the verdicts of every finding (summary["findings"]), with the caveats of the run.
    """
    from ..findings import FINDINGS, evaluate

    last = summary["last_record"]
    ch = last["vertical"]["smooth"]["max_length_change_percent"]
    L = summary["spall_length_mm"][-1]
    v0, v1 = last["speed_kmh"]
    lines = [
        f"last {last['seconds']:g} s ({v0:.0f}-{v1:.0f} km/h), smooth track, vertical, {L:g} mm vs healthy: "
        + ", ".join(f"{INDICATORS[k].label} {ch[k]:+.3f} %" for k in PAPER_INDICATORS)
    ]
    verdicts = evaluate(summary)
    for key, what in (("cf_change_20mm", "crest factor"), ("others_below_1pct", "largest of the others")):
        f, v = FINDINGS[key], verdicts[key]
        lines.append(f"paper, {f.figure}: {f.claim}: {v.word} ({what} {float(v.value):+.2f} %; criterion: {f.criterion})")
    counts = {w: sum(v.word == w for v in verdicts.values()) for w in ("reproduced", "NOT reproduced", "not measurable here")}
    caveats = []
    above = summary["windows"]["mesh_above_cutoff"]
    if above and not above[-1]:
        caveats.append(f"the mesh frequency of the last window is below {CUTOFF_MARGIN:g} x the high-pass cut-off (the run is too slow)")
    if any(s != 0 for row in summary["status"] for s in row):
        caveats.append("some cases failed (status in summary.json)")
    lines.append(
        f"all {len(verdicts)} findings: " + ", ".join(f"{n} {w}" for w, n in counts.items())
        + " (summary.json \"findings\")" + ("; " + "; ".join(caveats) if caveats else "")
    )
    return lines


def _git_revision() -> str | None:
    """The package's git commit (with "-dirty" for local changes), or None outside a checkout."""
    import subprocess

    root = pathlib.Path(__file__).resolve().parents[3]
    try:
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "railgear_jax"], capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _finite(obj):
    """JSON-safe: nan/inf as None (strict JSON has no nan)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
