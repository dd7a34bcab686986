"""The files of `identify_many`: each record's result JSON (written atomically, checked before it
is trusted on a resume), the summary table `summary.csv` and the fleet figure `summary.png`
(mm at this edge)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pathlib

from .._io import atomic_write
from ..vehicle._bodies import N_WHEELSETS
from ._laplace import STATUSES

#: The columns of summary.csv, one row per record in the order the records were given:
#: record (file name), drive (the drive found spalled, RESULT.json's `wheelset`: empty when no
#: drive is detected; the drive given with wheelset=N; before a result, the option), the length
#: estimate and its 95 % interval (mm, on that drive or, none detected, on the drive of largest
#: D(0)), detected, D(0) (the likelihood-ratio statistic of the healthy gear, detected above
#: `_drives.detection_threshold` of the drives tested), status, reason (why a record was refused or failed), the record's length
#: (s) and the wall time of its identification (s, its share of its batch; the stored one for a
#: record skipped as done).
SUMMARY_COLUMNS = ("record", "drive", "length_mm", "length_lo_mm", "length_hi_mm", "detected", "D0_likelihood_ratio",
                   "status", "reason", "record_s", "wall_s")

#: Statuses of a record that was not identified: refused as not identifiable from its file
#: (a RecordError, before anything compiled), an exception while identifying it, not done yet.
REFUSED, ERROR, PENDING = "refused", "error", "pending"

#: The statuses an `Identification` reports.
IDENTIFIED = STATUSES

#: Statuses counted as failures (exit status 1 of `railgear identify ... --out DIR`).
FAILURES = (ERROR, "failed")


def result_json(res, *, record, track_class, model_drift, sha256) -> dict:
    """RESULT.json of one identified record: `Identification.to_json()` (the drive found,
    `wheelset`, and each drive's test, `drives`) with the record's path, track class, the
    model-drift switch and the record file's SHA-256 checksum."""
    out = res.to_json()
    out.update(record=os.path.abspath(record), track_class=track_class, model_drift=model_drift, record_sha256=sha256)
    return out


def write_text_atomic(path, text: str) -> None:
    """Write `text` to `path` atomically (`_io.atomic_write`)."""
    atomic_write(path, lambda tmp: tmp.write_text(text))


def write_json_atomic(path, data: dict) -> None:
    """`data` as JSON to `path`, atomically (`write_text_atomic`)."""
    write_text_atomic(path, json.dumps(data, indent=2))


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def check_stored(path, sha256: str, settings: dict) -> tuple[dict | None, str]:
    """(the stored result, "") if `path` holds a complete result of this record file and these
    settings, else (None, why not): missing, unreadable JSON, another checksum (the record file
    changed), other settings, or a field missing or not finite."""
    p = pathlib.Path(path)
    if not p.is_file():
        return None, "no result yet"
    try:
        d = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        return None, f"{p.name} cannot be read as JSON ({type(e).__name__})"
    if not isinstance(d, dict):
        return None, f"{p.name} is not a JSON object"
    if d.get("record_sha256") != sha256:
        return None, "the record file changed since its result was written (checksum differs)"
    if d.get("settings") != settings:
        return None, "its result was made with other settings"
    st = d.get("status")
    if st == REFUSED:
        return (d, "") if isinstance(d.get("reason"), str) and d["reason"] else (None, f"{p.name}: a refusal without its reason")
    if st not in IDENTIFIED:
        return None, f"{p.name}: status {st!r} is not a result"
    try:
        est = d["estimate_mm"]["length"]
        lo, hi = d["interval_95_mm"]["length"]
        ok = _finite(lo) and _finite(hi) and isinstance(d["detected"], bool) and _finite(d["wall_s"])
        ok = ok and isinstance(d["drives"], dict) and bool(d["drives"]) and (d["wheelset"] is None or d["wheelset"] in range(1, N_WHEELSETS + 1))
        ok = ok and isinstance(d["detection_statistic"], (int, float)) and (_finite(est) or st == "failed")
    except (KeyError, TypeError, ValueError):
        ok = False
    return (d, "") if ok else (None, f"{p.name} is incomplete (a field is missing or not a finite number)")


def summary_row(name: str, drive, stored: dict | None, *, status: str | None = None, reason: str = "",
                record_s: float | None = None) -> dict:
    """One row of summary.csv (SUMMARY_COLUMNS) from a stored result, or a status and its reason
    (`drive`: the wheelset option, shown until a result names the drive)."""
    row = dict.fromkeys(SUMMARY_COLUMNS, "")
    row.update(record=name, drive=drive, record_s="" if record_s is None else round(float(record_s), 4))
    if stored is None:
        row.update(status=status or PENDING, reason=reason)
        return row
    row.update(status=stored["status"], reason=stored.get("reason", ""), wall_s=round(float(stored.get("wall_s", 0.0)), 2))
    if stored["status"] in IDENTIFIED:
        found = stored.get("wheelset", drive)
        lo, hi = stored["interval_95_mm"]["length"]
        row.update(drive="" if found is None else found, length_mm=round(stored["estimate_mm"]["length"], 4), length_lo_mm=round(lo, 4), length_hi_mm=round(hi, 4),
                   detected=bool(stored["detected"]), D0_likelihood_ratio=round(float(stored["detection_statistic"]), 4))
    return row


def summary_csv(rows) -> str:
    """The text of summary.csv."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=SUMMARY_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def plot_summary(rows, path) -> None:
    """The fleet figure: each record's length estimate with its 95 % interval, in summary order;
    detected records filled red, the others open; records without an estimate named with their status."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(rows)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.45 * n + 2.0), 4.2))
    for i, r in enumerate(rows):
        if r["length_mm"] == "":
            ax.annotate(r["status"], (i, 0.0), rotation=90, ha="center", va="bottom", fontsize=7, color="grey")
            continue
        L, lo, hi = float(r["length_mm"]), float(r["length_lo_mm"]), float(r["length_hi_mm"])
        det = r["detected"] in (True, "True")
        ax.errorbar([i], [L], yerr=[[L - lo], [hi - L]], fmt="o", ms=6, capsize=3, color="C3" if det else "C0",
                    mfc="C3" if det else "white")
    ax.plot([], [], "o", color="C3", label="detected")
    ax.plot([], [], "o", color="C0", mfc="white", label="not detected")
    ax.set_xticks(range(n), [r["record"] for r in rows], rotation=60, ha="right", fontsize=7)
    ax.set_xlim(-0.7, n - 0.3)
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("spall length, mm (95 % interval)")
    ax.set_title(f"{n} records")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
