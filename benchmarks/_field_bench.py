"""`python benchmarks/identify.py --field`: the identification on field-like records
(`_field_records.py`), the drive unknown (`identify(record)`, its defaults).

    python benchmarks/identify.py --field [--kinds a,b] [--per-kind N] [--out DIR] [--vehicle-nuisance NAMES]

Per record (progress on stderr): made from its kind's seed and index (simulation time
reported, not counted), identified, and its Cramer-Rao bound computed: the length's sd from
`tsa_information` at the truth (the record's own vehicle, the spalled drive's housing, the
identification's amplitude features, the nuisance estimated with its priors; the eccentricity's
phase left at its default, to which the amplitudes are nearly blind; constant-speed records only:
a traction run's row has no bound). `--vehicle-nuisance NAMES`
(as `railgear identify`'s, "leading" included) also estimates those Vehicle entries with the
spall; the bound stays the one with the default nuisance, which the fit with more nuisance
cannot beat. A row per record goes to DIR/field_records.csv as soon as it is done, with the vehicle
nuisance it was fitted with; a record whose row is there for the same vehicle nuisance is skipped (resume).
Printed per kind: n, drives found (the drive named = the spalled one), RMS length error, RMS of
the bounds and the ratio, the RMS error of the records whose drive was found, 95 % coverage, false alarms (healthy records with a drive detected),
refused records, wall time per record (identification alone); and all kinds together.
"""

from __future__ import annotations

import csv
import math
import os
import pathlib
import sys
import time

from _field_records import FIELD_KINDS, draw_truth, simulate_truth, true_vehicle
from _machine import cpu_name

COLUMNS = ("kind", "index", "vehicle_nuisance", "drive", "tooth", "speed_kmh", "length_mm", "drive_found", "detected", "max_D0",
           "estimate_mm", "lo_mm", "hi_mm", "status", "covered", "crb_mm", "sim_s", "wall_s", "crb_s", "refused")


def _one(spec, index: int, vehicle_nuisance: tuple) -> dict:
    from railgear_jax.identification import DEFAULT_NUISANCE, RecordError, identify, tsa_information

    truth = draw_truth(spec, index)
    row = {"kind": spec.kind, "index": index, "vehicle_nuisance": ",".join(vehicle_nuisance), "drive": truth["drive"], "tooth": truth["tooth"],
           "speed_kmh": round(truth["speed_kmh"], 3), "length_mm": round(1e3 * truth["length"], 4)}
    t = time.perf_counter()
    rec = simulate_truth(truth)
    row["sim_s"] = round(time.perf_counter() - t, 1)
    t = time.perf_counter()
    try:
        r = identify(rec, nuisance=DEFAULT_NUISANCE + vehicle_nuisance)
    except RecordError as e:
        row.update(refused=str(e), wall_s=round(time.perf_counter() - t, 1))
        return row
    row["wall_s"] = round(time.perf_counter() - t, 1)
    lo, hi = r.interval_95["length"]
    L = truth["length"]
    row.update(drive_found=r.wheelset or "", detected=bool(r.detected),
               max_D0=round(max(d.detection_statistic for d in r.drives.values()), 3),
               estimate_mm=round(1e3 * r.estimate["length"], 4), lo_mm=round(1e3 * lo, 4), hi_mm=round(1e3 * hi, 4),
               status=r.status, covered=_covers(r, truth))
    if L > 0:
        t = time.perf_counter()
        nz = truth["nuisance"]
        pars = {"length": L, "damping_ratio": nz["mesh_damping_ratio"], "eccentricity": nz["eccentricity_error"],
                "manufacturing": nz["manufacturing_error"]}
        try:
            b = tsa_information(rec, true_vehicle(truth), wheelset=truth["drive"], parameters=pars)
        except RecordError:   # a record at varying speed: the bound is computed at constant speed only
            return row
        row.update(crb_mm=round(1e3 * b["amplitudes"]["marginal"], 4), crb_s=round(time.perf_counter() - t, 1))
    return row


def _covers(r, truth) -> bool:
    """Whether the result's statement holds the truth: a healthy record's reported interval holds 0;
    a spalled one names the spalled drive or none, and the spalled drive's own interval holds its
    length (an interval on another drive says nothing of the spall)."""
    L = truth["length"]
    if L == 0:
        lo, hi = r.interval_95["length"]
        return bool(lo <= 0.0 <= hi)
    if r.wheelset not in (None, truth["drive"]):
        return False
    lo, hi = r.drives[truth["drive"]].interval_95["length"]
    return bool(lo <= L <= hi)


def _rms(x):
    return math.sqrt(sum(v * v for v in x) / len(x)) if x else float("nan")


def _summary(name: str, rows: list) -> str:
    ok = [r for r in rows if not r.get("refused")]
    spalled = [r for r in ok if float(r["length_mm"]) > 0]
    healthy = [r for r in ok if float(r["length_mm"]) == 0]
    err = [float(r["estimate_mm"]) - float(r["length_mm"]) for r in spalled]
    crb = [float(r["crb_mm"]) for r in spalled if r.get("crb_mm") not in (None, "")]
    right = [str(r["drive_found"]) == str(r["drive"]) for r in spalled]
    found = sum(right)
    err_right = [e for e, ok_ in zip(err, right) if ok_]
    alarms = sum(str(r["drive_found"]) != "" for r in healthy)
    cover = sum(str(r["covered"]) == "True" for r in ok)  # `_covers`
    wall = [float(r["wall_s"]) for r in ok]
    ratio = _rms(err) / _rms(crb) if crb and err else float("nan")
    return (f"| {name} | {len(rows)} | {found}/{len(spalled)} | {_rms(err):.2f} | {_rms(err_right):.2f} | {_rms(crb):.2f} | {ratio:.2f} | "
            f"{cover}/{len(ok)} | {alarms}/{len(healthy)} | {len(rows) - len(ok)} | "
            f"{(sum(wall) / len(wall)) if wall else float('nan'):.0f} |")


def field(kinds: str | None, per_kind: int, out: str, vehicle_nuisance: str = "") -> None:
    import jax
    from railgear_jax import Vehicle
    from railgear_jax.identification import DEFAULT_NUISANCE, check_nuisance, parse_vehicle_nuisance

    jax.config.update("jax_enable_x64", True)
    names = list(FIELD_KINDS) if kinds is None else [k.strip() for k in kinds.split(",") if k.strip()]
    unknown = [k for k in names if k not in FIELD_KINDS]
    if unknown:
        raise SystemExit(f"--kinds: unknown kind(s) {unknown}; known: {', '.join(FIELD_KINDS)}")
    vn = parse_vehicle_nuisance(vehicle_nuisance)
    try:
        check_nuisance(DEFAULT_NUISANCE + vn, Vehicle())
    except ValueError as e:
        raise SystemExit(f"--vehicle-nuisance: {e}") from None
    tag = ",".join(vn)
    path = pathlib.Path(out) / "field_records.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = {}
    if path.exists():
        with open(path) as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != COLUMNS:
                raise SystemExit(f"{path}: its columns are not this benchmark's ({', '.join(COLUMNS)}); use another --out")
            rows = {(r["kind"], int(r["index"])): r for r in reader if r["vehicle_nuisance"] == tag}
    print(f"CPU: {cpu_name()}; load average {os.getloadavg()[0]:.2f}; jax {jax.__version__}; {path}; "
          f"vehicle nuisance: {tag or 'none'}")
    todo = [(k, i) for k in names for i in range(per_kind)]
    t0 = time.perf_counter()
    for n, (k, i) in enumerate(todo, 1):
        if (k, i) in rows:
            continue
        row = _one(FIELD_KINDS[k], i, vn)
        new = not path.exists()
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, COLUMNS)
            if new:
                w.writeheader()
            w.writerow(row)
        rows[(k, i)] = {c: str(row.get(c, "")) for c in COLUMNS}
        # each record compiles programs of its own; dropping them keeps the process under the
        # kernel's limit of memory maps (vm.max_map_count) over tens of records
        jax.clear_caches()
        what = row.get("refused") or (f"drive {row['drive_found'] or '-'} (true {row['drive']}), "
                                      f"{row['estimate_mm']} mm [{row['lo_mm']}, {row['hi_mm']}] (true {row['length_mm']}), "
                                      f"{row['status']}, bound {row.get('crb_mm', '-')} mm")
        print(f"[{n}/{len(todo)}] {k} #{i}: {what}; simulated {row['sim_s']} s, identified {row['wall_s']} s; "
              f"elapsed {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    print("| kind | n | drive found | RMS error, mm | RMS error where the drive is found, mm | RMS bound, mm | error / bound | 95 % coverage | "
          "false alarms (healthy) | refused | s per record |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    done = []
    for k in names:
        sel = [rows[(k, i)] for i in range(per_kind) if (k, i) in rows]
        done += sel
        print(_summary(k, sel))
    if len(names) > 1:
        print(_summary("all", done))
