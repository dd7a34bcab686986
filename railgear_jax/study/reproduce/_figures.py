"""Figs. 8-14 of the study as PNG files, each with its data beside it (CSV or netCDF).

Every function draws from an `Analysis` (see `_analysis`); labels and units of the
indicators come from the registry (`railgear_jax.signal._registry.INDICATORS`).
"""

from __future__ import annotations

import pathlib

import numpy as np

from ..._units import KMH
from ...signal._registry import INDICATORS, PAPER_INDICATORS, indicator_unit
from ._analysis import Analysis
from ...vehicle import mesh_frequency
from ._config import TRACKS, StudyConfig

#: Figure key -> file name (the data file has the same stem).
FIGURES: dict[str, str] = {
    "fig8": "fig8_vertical_indicators.png",
    "fig9": "fig9_cf_vertical_run.png",
    "fig10": "fig10_longitudinal_indicators.png",
    "fig11": "fig11_cf_longitudinal_run.png",
    "fig12": "fig12_spectrograms.png",
    "fig13": "fig13_time_histories.png",
    "fig14": "fig14_filtered_indicators.png",
}
#: Figs. 4-6, written by the TVMS stage.
TVMS_FIGURES: dict[str, str] = {"fig4": "fig4_length.png", "fig5": "fig5_width.png", "fig6": "fig6_depth.png"}

#: Dynamic range of the spectrogram's colour scale, dB below its 99.9th percentile.
SPECTROGRAM_RANGE_DB = 80.0
ACC_UNIT = "m/s^2"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, path: pathlib.Path, dpi: int) -> None:
    try:
        fig.savefig(path, dpi=dpi)
    finally:  # a failed write is retried elsewhere: no figure left open
        plt.close(fig)


def _label(name: str, signal_unit: str = ACC_UNIT) -> str:
    unit = indicator_unit(name, signal_unit)
    return INDICATORS[name].label + ("" if unit == "1" else f" ({unit})")


def _write_csv(path: pathlib.Path, header: list[str], rows) -> None:
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.9g}" if isinstance(v, float) else str(v) for v in r) + "\n")


def fig_indicators_vs_length(a: Analysis, direction: str, path: pathlib.Path, title: str, dpi: int) -> None:
    """Figs. 8/10: eq. (30) change of the four indicators vs spall length (smooth track); CSV beside."""
    plt = _plt()
    lengths = a.lengths_mm
    last = a.last.by[direction]
    fig, axes = plt.subplots(1, len(PAPER_INDICATORS), figsize=(13, 3.3))
    for ax, k in zip(axes, PAPER_INDICATORS):
        ax.plot(lengths, last["smooth"].change_percent[k], "o-", label="smooth track")
        ax.plot(lengths, last["irregular"].change_percent[k], "s--", ms=4, alpha=0.6, label="irregular track")
        ax.set(xlabel="spall length (mm)", title=INDICATORS[k].label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("change vs healthy, eq. (30) (%)")
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _save(plt, fig, path, dpi)
    rows = [
        [tr, float(L)] + [float(last[tr].values[k][i]) for k in PAPER_INDICATORS] + [float(last[tr].change_percent[k][i]) for k in PAPER_INDICATORS]
        for tr in TRACKS
        for i, L in enumerate(lengths)
    ]
    _write_csv(path.with_suffix(".csv"), ["track", "spall_length_mm"] + list(PAPER_INDICATORS) + [f"{k}_change_percent" for k in PAPER_INDICATORS], rows)


def fig_cf_over_run(a: Analysis, direction: str, path: pathlib.Path, title: str, dpi: int) -> None:
    """Figs. 9/11: crest factor per window through the run, (a) smooth, (b) irregular track; CSV beside."""
    plt = _plt()
    lengths = a.lengths_mm
    cf = a.windows.values["raw"][direction]["crest_factor"]  # (tracks, lengths, W)
    t = a.windows.centres_s
    v = a.windows.mean_speed[0, 0] / KMH
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=False)
    for ti, (ax, tr) in enumerate(zip(axes, TRACKS)):
        for i, L in enumerate(lengths):
            ax.plot(t, cf[ti, i], "o-", ms=3, lw=1, label=f"{L:g} mm")
        ax.set(xlabel="time (s)", ylabel=INDICATORS["crest_factor"].label, title=f"({'ab'[ti]}) {tr} track")
        ax.grid(alpha=0.3)
        top = ax.twiny()
        top.set_xlim(ax.get_xlim())
        step = max(1, len(t) // 6)
        top.set_xticks(t[::step], [f"{s:.0f}" for s in v[::step]], fontsize=8)
        top.set_xlabel("mean speed in window (km/h)", fontsize=8)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    _save(plt, fig, path, dpi)
    rows = [
        [tr, float(L), float(t[j]), float(v[j]), float(cf[ti, i, j])] for ti, tr in enumerate(TRACKS) for i, L in enumerate(lengths) for j in range(len(t))
    ]
    _write_csv(path.with_suffix(".csv"), ["track", "spall_length_mm", "window_centre_s", "mean_speed_kmh", "crest_factor"], rows)


def fig_spectrograms(a: Analysis, path: pathlib.Path, dpi: int, vehicle) -> None:
    """Fig. 12: dB spectrograms of the vertical acceleration, healthy vs the largest spall (smooth); netCDF beside."""
    import xarray as xr

    plt = _plt()
    s = a.spectrogram
    times, freqs, amp = s.times, s.freqs, s.amp
    db = 20 * np.log10(np.maximum(amp, 1e-12))
    vmax = float(np.percentile(db, 99.9))
    speed = a.speed[0, 0]
    f_mesh = np.asarray(mesh_frequency(vehicle, np.interp(times, np.arange(speed.size) / a.fs, speed)))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for i, ax in enumerate(axes):
        im = ax.pcolormesh(times, freqs, db[i].T, shading="nearest", vmin=vmax - SPECTROGRAM_RANGE_DB, vmax=vmax, cmap="viridis", rasterized=True)
        ax.plot(times, f_mesh, "w--", lw=0.6, alpha=0.7, label="mesh frequency (from speed)")
        ax.set(xlabel="time (s)", title=f"spall length {s.compared_mm[i]:g} mm, smooth track")
    axes[0].set_ylabel("frequency (Hz)")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.colorbar(im, ax=axes, label="amplitude (dB re 1 m/s²)")
    _save(plt, fig, path, dpi)
    ds = xr.Dataset(
        {"amplitude": (("spall_length_mm", "frame_time", "frequency"), amp, {"units": ACC_UNIT, "long_name": "STFT amplitude (Hann, amplitude-normalised)"})},
        coords={
            "spall_length_mm": ("spall_length_mm", np.asarray(s.compared_mm), {"units": "mm"}),
            "frame_time": ("frame_time", times, {"units": "s"}),
            "frequency": ("frequency", freqs, {"units": "Hz"}),
        },
    )
    ds.to_netcdf(path.with_suffix(".nc"), engine="h5netcdf")


def fig_time_histories(a: Analysis, path: pathlib.Path, dpi: int) -> None:
    """Fig. 13: raw smooth, raw irregular and high-passed irregular vertical acceleration; netCDF beside."""
    import xarray as xr

    plt = _plt()
    h = a.fig13.traces
    t = np.arange(h["raw_smooth"].size) / a.fs
    labels = {"raw_smooth": "raw, smooth track", "raw_irregular": "raw, irregular track", "highpass_irregular": "350 Hz high-pass, irregular track"}
    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    lim = max(float(np.max(np.abs(v))) for v in h.values())
    for ax, (k, v) in zip(axes, h.items()):
        ax.plot(t, v, lw=0.25, rasterized=True)
        ax.set(ylabel="acc z (m/s²)", title=labels[k], ylim=(-lim, lim))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"first gearbox housing, vertical, spall length {a.fig13.spall_length_mm:g} mm", fontsize=10)
    fig.tight_layout()
    _save(plt, fig, path, dpi)
    ds = xr.Dataset({k: (("time",), v, {"units": ACC_UNIT, "long_name": labels[k]}) for k, v in h.items()}, coords={"time": ("time", t, {"units": "s"})})
    ds.attrs["spall_length_mm"] = a.fig13.spall_length_mm
    ds.to_netcdf(path.with_suffix(".nc"), engine="h5netcdf")


def fig_filtered_indicators(a: Analysis, path: pathlib.Path, dpi: int) -> None:
    """Fig. 14: the four indicators of the high-passed irregular-track vertical signal per window; CSV beside.

    The healthy raw (unfiltered) indicator is drawn in grey for the speed dependence it loses.
    """
    plt = _plt()
    lengths = a.lengths_mm
    t = a.windows.centres_s
    v = a.windows.mean_speed[1, 0] / KMH
    hp = a.windows.values["highpass"]["vertical"]
    rw = a.windows.values["raw"]["vertical"]
    fig, axes = plt.subplots(1, len(PAPER_INDICATORS), figsize=(15, 3.6))
    for ax, k in zip(axes, PAPER_INDICATORS):
        for i, L in enumerate(lengths):
            ax.plot(t, hp[k][1, i], "o-", ms=3, lw=1, label=f"{L:g} mm")
        ax2 = ax.twinx()
        ax2.plot(t, rw[k][1, 0], ":", color="0.5", lw=1.2, label="raw, healthy")
        ax2.tick_params(axis="y", colors="0.5", labelsize=7)
        ax.set(xlabel="time (s)", title=_label(k))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_ylabel("high-passed signal")
    fig.suptitle("first gearbox housing, vertical, irregular track, 350 Hz high-pass (grey dotted: raw, healthy; right axes)", fontsize=10)
    fig.tight_layout()
    _save(plt, fig, path, dpi)
    rows = [
        [float(L), float(t[j]), float(v[j])] + [float(hp[k][1, i, j]) for k in PAPER_INDICATORS] + [float(rw[k][1, i, j]) for k in PAPER_INDICATORS]
        for i, L in enumerate(lengths)
        for j in range(len(t))
    ]
    _write_csv(
        path.with_suffix(".csv"),
        ["spall_length_mm", "window_centre_s", "mean_speed_kmh"] + [f"highpass_{k}" for k in PAPER_INDICATORS] + [f"raw_{k}" for k in PAPER_INDICATORS],
        rows,
    )


def write_figures(a: Analysis, out, config: StudyConfig, vehicle) -> dict[str, str]:
    """Figs. 8-14 (PNG + data beside each) into `out` (a folder or an `OutputDir`: a figure
    whose PNG or data cannot be written goes, with both, to its fallback folder); returns
    {fig: file name}."""
    from ..._io import output_dir

    out = output_dir(out, "railgear-reproduce-")
    dpi = config.dpi
    draw = {
        "fig8": lambda p: fig_indicators_vs_length(a, "vertical", p, f"Fig. 8: vertical, first gearbox housing, last {config.last_s:g} s", dpi),
        "fig9": lambda p: fig_cf_over_run(a, "vertical", p, f"Fig. 9: crest factor, vertical, every {config.window_s:g} s", dpi),
        "fig10": lambda p: fig_indicators_vs_length(a, "longitudinal", p, f"Fig. 10: longitudinal, first gearbox housing, last {config.last_s:g} s", dpi),
        "fig11": lambda p: fig_cf_over_run(a, "longitudinal", p, f"Fig. 11: crest factor, longitudinal, every {config.window_s:g} s", dpi),
        "fig12": lambda p: fig_spectrograms(a, p, dpi, vehicle),
        "fig13": lambda p: fig_time_histories(a, p, dpi),
        "fig14": lambda p: fig_filtered_indicators(a, p, dpi),
    }
    for key, name in FIGURES.items():
        out.write(name, draw[key])
    return dict(FIGURES)
