"""The robustness study's tables and figures: rows in, CSV / JSON / PNG out, and the
first-order reading of the sensitivities against a finding's predicate."""

from __future__ import annotations

import csv
import io
import json

import numpy as np

#: Points at which a finding's first-order interval is tested against its predicate (spaced by
#: 1e-4 of the interval, so that a narrow band, "about 3 points" on +-150, is not stepped over).
INTERVAL_POINTS = 10_001

SENSITIVITY_COLUMNS = ("finding", "rank", "assumption", "unit", "low", "high", "default",
                       "short_form_value", "scaled_sensitivity", "value_at_low", "value_at_high")
CALIBRATION_COLUMNS = ("assumption", "unit", "low", "high", "default", "calibrated", "range_distance",
                       "loss_at_defaults", "loss")
GLOBAL_COLUMNS = ("form", "finding", "points", "holds_fraction", "min", "max", "r2", "significance", "rank",
                  "assumption", "rank_correlation", "src")
COMPARISON_COLUMNS = ("finding", "row", "figure", "claim", "criterion", "value_defaults", "verdict_defaults",
                      "value_calibrated", "verdict_calibrated", "changed", "first_order_low", "first_order_high",
                      "holds across the plausible ranges? (first order)", "holds at every range end? (one at a time)",
                      "holds across the plausible ranges? (global)")


def _csv_text(columns, rows) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: r[c] for c in columns})
    return buf.getvalue()


def write_csv(out, name: str, columns, rows) -> None:
    text = _csv_text(columns, rows)
    out.write(name, lambda p: p.write_text(text))


def write_json(out, name: str, data) -> None:
    text = json.dumps(data, indent=1)
    out.write(name, lambda p: p.write_text(text))


def tornado_name(finding: str) -> str:
    return f"tornado_{finding}.png"


def write_tornado(out, finding: str, rows, unit: str) -> None:
    """Horizontal bars of (high - low) dF/dtheta of one finding, the largest on top, and beside
    each the finite change from its low to its high end, one at a time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r["rank"], reverse=True)
    y = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7.0, 1.9 + 0.4 * len(rows)))
    ax.barh(y + 0.2, [r["scaled_sensitivity"] for r in rows], height=0.4, color="tab:blue", label="(high - low) dF/dtheta (first order)")
    ax.barh(y - 0.2, [r["value_at_high"] - r["value_at_low"] for r in rows], height=0.4, color="tab:orange",
            label="F(high) - F(low), one at a time")
    ax.set_yticks(y, [r["assumption"] for r in rows])
    ax.axvline(0.0, color="k", lw=0.8)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=2)  # below: not over the top bar
    ax.set_xlabel(f"change across the range, {unit} (short form)")
    ax.set_title(f"{finding}: value {rows[0]['short_form_value']:+.4g} {unit} at the defaults")
    fig.tight_layout()
    out.write(tornado_name(finding), lambda p: fig.savefig(p, dpi=100))
    plt.close(fig)


def first_order_interval(value: float, short_value: float, scaled) -> tuple[float, float]:
    """The registry's value +- its summed |scaled sensitivities|, carried from the short form
    by their ratio: value (1 +- sum|s_i| / |short_value|)."""
    r = float(np.sum(np.abs(scaled))) / abs(short_value)
    return value - abs(value) * r, value + abs(value) * r


def holds_across(finding, low: float, high: float) -> str:
    """"yes" / "no" / "depends": whether the predicate holds at every, no or some of
    `INTERVAL_POINTS` points of [low, high]."""
    if not (np.isfinite(low) and np.isfinite(high)):
        return "not measurable here"
    held = [finding.holds(x) for x in np.linspace(low, high, INTERVAL_POINTS)]
    return "yes" if all(held) else "no" if not any(held) else "depends"


def holds_at_ends(finding, value: float, rows) -> str:
    """"yes" / "no" / "depends": the predicate at the registry's value carried to each range end
    of each assumption, one at a time (value x short form at the end / short form at the defaults)."""
    if not np.isfinite(value):
        return "not measurable here"
    held = [finding.holds(value * r[end] / r["short_form_value"]) for r in rows for end in ("value_at_low", "value_at_high")]
    return "yes" if all(held) else "no" if not any(held) else "depends"


def write_global_indices(out, rows) -> None:
    """One panel per global finding: the Spearman rank correlation of the finding with each
    assumption over the design, the 5 % significance band dashed, the fraction of the design
    where the claim holds in the title (`global_indices.png`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = list(dict.fromkeys((r["form"], r["finding"]) for r in rows))
    fig, axes = plt.subplots(len(keys), 1, figsize=(7.0, 1.2 + 1.6 * len(keys)), squeeze=False, sharex=True)
    for ax, (form, key) in zip(axes[:, 0], keys):
        mine = sorted((r for r in rows if r["form"] == form and r["finding"] == key), key=lambda r: r["assumption"])
        y = np.arange(len(mine))
        ax.barh(y, [r["rank_correlation"] for r in mine], color="tab:blue")
        ax.set_yticks(y, [r["assumption"] for r in mine], fontsize=7)
        sig = mine[0]["significance"]
        for x in (-sig, sig):
            ax.axvline(x, color="grey", ls="--", lw=0.8)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlim(-1, 1)
        ax.set_title(f"{key} ({form} form): claim holds at {mine[0]['holds_fraction']:.0%} of {mine[0]['points']} points", fontsize=8)
    axes[-1, 0].set_xlabel("Spearman rank correlation over the design (dashed: 5 % level)")
    fig.tight_layout()
    out.write("global_indices.png", lambda p: fig.savefig(p, dpi=100))
    plt.close(fig)


def holds_globally(rows, key: str) -> str:
    """The global study's reading of one finding: "k of n points", or that it has no global form."""
    mine = [r for r in rows if r["finding"] == key]
    if not mine:
        return "not measured (no global form)"
    n = int(mine[0]["points"])
    return f"{round(float(mine[0]['holds_fraction']) * n)} of {n} points" if n else "not measurable here"

