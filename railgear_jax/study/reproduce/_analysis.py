"""Stage 3 of the study: the numbers behind Figs. 8-14 from `signals.nc`, as one typed result.

`analyse` composes the results of `_indicator_results` and `_spectral` into an `Analysis`,
whose `summary()` is the JSON layout of summary.json.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..._units import KMH
from ._config import DIRECTIONS, StudyConfig
from ._indicator_results import LastRecord, TimeHistories, WindowIndicators, filtered_findings, last_record, time_histories, window_indicators
from ._spectral import SpectrogramResult, spectrogram_result


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Everything stage 3 computes from signals.nc; `summary()` is its JSON form."""

    fs: float
    lengths_mm: np.ndarray
    status: np.ndarray
    speed: np.ndarray
    raw: dict[str, np.ndarray]
    filtered: dict[str, np.ndarray]
    last: LastRecord
    windows: WindowIndicators
    spectrogram: SpectrogramResult
    fig13: TimeHistories

    def summary(self) -> dict:
        return {
            "sample_rate_hz": self.fs,
            "spall_length_mm": self.lengths_mm.tolist(),
            "status": self.status.tolist(),
            "final_speed_kmh": (self.speed[..., -1] / KMH).tolist(),
            "windows": self.windows.to_json(),
            "last_record": self.last.to_json(),
            "per_window": self.windows.stats_json(),
            "spectrogram": self.spectrogram.to_json(),
            "time_histories": self.fig13.to_json(),
            "filtered_indicators": filtered_findings(self.windows),
        }


def analyse(sig, config: StudyConfig, vehicle=None) -> Analysis:
    """Stage 3: the numbers of Figs. 8-14 from `run_simulations`' Dataset `sig`.

    vehicle: the simulated `Vehicle` (default `Vehicle()`), for the mesh frequency and the
    pinion angle.
    """
    import jax

    from ...signal._filters import ButterworthFilter
    from ...vehicle._vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    fs = float(sig.attrs["sample_rate_hz"])
    lengths = np.asarray(sig.spall_length_mm.values)
    hp = ButterworthFilter.paper_highpass(fs)
    raw = {d: np.asarray(sig[v].values) for d, v in DIRECTIONS.items()}  # (tracks, lengths, n)
    filtered = {d: np.asarray(jax.jit(hp.__call__)(x)) for d, x in raw.items()}
    speed = np.asarray(sig.speed.values)
    return Analysis(
        fs=fs,
        lengths_mm=lengths,
        status=np.asarray(sig.status.values),
        speed=speed,
        raw=raw,
        filtered=filtered,
        last=last_record(raw, speed, lengths, fs, config.last_s),
        windows=window_indicators(raw, filtered, speed, fs, config, vehicle, hp.cutoff_hz),
        spectrogram=spectrogram_result(raw["vertical"], np.asarray(sig.distance.values), np.asarray(sig.creep.values), speed, lengths, fs, config, vehicle),
        fig13=time_histories(raw["vertical"], filtered["vertical"], lengths, fs, config),
    )
