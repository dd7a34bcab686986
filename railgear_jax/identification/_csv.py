"""Record CSV files: a header row of column names that carry their units, then numeric rows.

Columns (`CSV_COLUMNS`): `time_<t>`, `speed_<v>`, `acc_z_<w>_<a>` (at least one housing w),
`acc_x_<w>_<a>` (optional, for every acc_z housing or none) and `tacho` (optional), with the
unit suffixes of `SUFFIXES` (units and SI factors: `_record.UNITS`); `#` lines are comments.
Every column is used or refused: an unknown name with its nearest known one, a repeated
column by name, before any value is converted.
"""

from __future__ import annotations

import csv
import difflib
import re

import numpy as np

from ..vehicle._bodies import N_WHEELSETS
from ._record import UNITS, RecordError, check_label, record_from_arrays

SUFFIXES = {
    "acceleration": {"m_s2": "m/s^2", "mm_s2": "mm/s^2", "g": "g"},
    "speed": {"m_s": "m/s", "km_h": "km/h", "kmh": "km/h"},
    "time": {"s": "s", "ms": "ms"},
}
"""Column-name unit suffixes -> units of `_record.UNITS`, by quantity."""

CSV_COLUMNS = {
    "time_s": "time, uniform; suffix _s or _ms",
    "acc_z_<w>_m_s2": f"vertical housing acceleration of housing w (1..{N_WHEELSETS}); suffix _m_s2, _mm_s2 or _g (at least one)",
    "acc_x_<w>_m_s2": "longitudinal housing acceleration of housing w, units as acc_z (optional: every acc_z housing or none)",
    "speed_m_s": "vehicle speed; suffix _m_s, _km_h or _kmh",
    "tacho": "once-per-revolution pulse (optional)",
}
"""Columns of a record CSV (header row required; `#` lines are comments)."""

_PATTERNS = (
    (re.compile(r"time_(?P<unit>.+)"), "time"),
    (re.compile(r"speed_(?P<unit>.+)"), "speed"),
    (re.compile(r"acc_(?P<axis>[zx])_(?P<w>\d+)_(?P<unit>.+)"), "acceleration"),
)


def _known_names(acc_suffix: str) -> list[str]:
    names = ["tacho"] + [f"time_{s}" for s in SUFFIXES["time"]] + [f"speed_{s}" for s in SUFFIXES["speed"]]
    return names + [f"acc_{ax}_{w}_{acc_suffix}" for ax in "zx" for w in range(1, N_WHEELSETS + 1)]


def _nearest(name: str, known: list[str], cutoff: float = 0.5):
    """The known name most similar to `name` (difflib's ratio, as `get_close_matches`; ties go to
    the earlier known name, so housing 1 before 4), or None below `cutoff`."""
    score = [(difflib.SequenceMatcher(None, name, k).ratio(), -i, k) for i, k in enumerate(known)]
    best = max(score)
    return best[2] if best[0] >= cutoff else None


def _parse_header(path, head):
    """{key: (column index, SI factor)} with keys "time", "speed", "tacho", ("z", w), ("x", w)."""
    for i, h in enumerate(head):
        if not h:
            raise RecordError(f"{path}: column {i + 1} of the header has no name")
        if head.count(h) > 1:
            where = [j + 1 for j, g in enumerate(head) if g == h]
            raise RecordError(f"{path}: column {h!r} appears {len(where)} times (columns {', '.join(map(str, where))}); give each column once")
    acc_units = {m["unit"] for h in head if (m := _PATTERNS[2][0].fullmatch(h)) and m["unit"] in SUFFIXES["acceleration"]}
    suggest = _known_names(acc_units.pop() if len(acc_units) == 1 else "m_s2")
    cols = {}
    for i, h in enumerate(head):
        if h == "tacho":
            key, factor = "tacho", 1.0
        else:
            found = [(m, q) for p, q in _PATTERNS if (m := p.fullmatch(h))]
            if not found:
                near = _nearest(h, suggest)
                hint = f"did you mean {near}?" if near else f"known columns: {', '.join(CSV_COLUMNS)}"
                raise RecordError(f"{path}: unknown column {h!r}: {hint}")
            m, q = found[0]
            if m["unit"] not in SUFFIXES[q]:
                allowed = ", ".join("_" + s for s in SUFFIXES[q])
                raise RecordError(f"{path}: column {h!r}: unknown unit suffix '_{m['unit']}'; allowed for {q}: {allowed}")
            factor = UNITS[q][SUFFIXES[q][m["unit"]]]
            key = (m["axis"], check_label(int(m["w"]), f"{path}: column {h!r}: the housing number")) if q == "acceleration" else q
        if key in cols:
            raise RecordError(f"{path}: columns {head[cols[key][0]]!r} and {h!r} hold the same channel; give it once")
        cols[key] = (i, factor)
    return cols


def read_record_csv(path):
    """Read a record CSV (columns `CSV_COLUMNS`, units from the name suffixes) into a record Dataset (SI)."""
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.lstrip().startswith("#")) if r]
    if len(rows) < 2:
        raise RecordError(f"{path}: a header row and data rows are required")
    head = [h.strip() for h in rows[0]]
    cols = _parse_header(path, head)
    for need in ("time", "speed"):
        if need not in cols:
            raise RecordError(f"{path}: missing column {need}_<unit> (columns: {', '.join(CSV_COLUMNS)})")
    zs = sorted(w for ax, w in (k for k in cols if isinstance(k, tuple)) if ax == "z")
    xs = sorted(w for ax, w in (k for k in cols if isinstance(k, tuple)) if ax == "x")
    if not zs:
        raise RecordError(f"{path}: missing column 'acc_z_<w>_m_s2' (vertical housing acceleration, w = 1..{N_WHEELSETS})")
    if xs and xs != zs:
        raise RecordError(f"{path}: acc_x columns for housings {xs} but acc_z columns for housings {zs}: give acc_x for every acc_z housing or none")
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(head):
            raise RecordError(f"{path}: data row {k - 1} has {len(r)} values but the header names {len(head)} columns")
    try:
        arr = np.array([[float(c) for c in r] for r in rows[1:]])
    except ValueError as e:
        raise RecordError(f"{path}: non-numeric value ({e})") from None

    def si(key):
        i, factor = cols[key]
        return arr[:, i] * factor

    z = np.stack([si(("z", w)) for w in zs], axis=1)
    x = np.stack([si(("x", w)) for w in xs], axis=1) if xs else None
    tacho = arr[:, cols["tacho"][0]] if "tacho" in cols else None
    return record_from_arrays(si("time"), z, si("speed"), x, tacho, wheelsets=zs)
