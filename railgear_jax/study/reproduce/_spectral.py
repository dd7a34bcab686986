"""Fig. 12 of the study: the spectrogram, the pinion-order spectrum's sidebands and the
spectrogram's energy off the mesh lines.

SI units; `_mm`, `_db`, `_hz` in a key say otherwise.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from ...vehicle import mesh_frequency
from ._config import TRACKS, StudyConfig

#: Spectrogram bins within this distance of a mesh harmonic are not "off the mesh lines", Hz
#: (a frame of 0.1 s resolves 10 Hz; the speed changes f_m by < 10 Hz within a frame).
MESH_LINE_HALF_WIDTH_HZ = 30.0
#: Mesh harmonics 1..N left out of the off-mesh energy.
MESH_HARMONICS_EXCLUDED = 5
#: Frequency bands of the off-mesh energy, Hz (the last one ends at Nyquist).
OFF_MESH_BANDS_HZ: tuple[tuple[float, float | None], ...] = ((100.0, 400.0), (400.0, 1000.0), (1000.0, 2000.0), (2000.0, None))
#: Bins compared between two spectrograms: amplitude within this fraction of the frame's peak
#: (1e-2: 40 dB), so that the level difference is not the ratio of two noise floors.
VISIBLE_FRACTION = 1e-2
#: Mesh harmonics and sidebands (+-1..N pinion orders) of the order spectrum.
ORDER_HARMONICS = 3
ORDER_SIDEBANDS = 3


def pinion_angle(distance: np.ndarray, creep: np.ndarray, fs: float, vehicle) -> np.ndarray:
    """Rolling angle of the first drive's pinion, rad, (..., n), from distance s (m) and creep (m/s).

    The wheel turns by (x_w + integral of v_slip dt) / r_w, v_slip = r_w beta_w' - x_w', and
    the pinion by z_g / z_p times that (the drive train's torsional deflections are
    micro-radians). x_w = s to within the suspension's micrometres. The creep matters: under
    full traction it is about 0.4 % of the speed, which over 90 revolutions moves mesh
    order 22 by 8 bins of the order spectrum.
    """
    slip = np.concatenate([np.zeros(creep.shape[:-1] + (1,)), np.cumsum(0.5 * (creep[..., 1:] + creep[..., :-1]), axis=-1) / fs], axis=-1)
    return (distance + slip) * float(vehicle.ratio) / float(vehicle.wheel_radius)


class SidebandSummary(NamedTuple):
    """Order-spectrum energies of the last record per case, (m/s^2)^2.

    mesh_energy, sideband_energy: (cases, ORDER_HARMONICS) (sidebands summed over
    +-1..ORDER_SIDEBANDS); sideband_to_mesh (cases,); difference_energy_fraction (cases,):
    what the spall adds (case minus the first case) over the first case's energy.
    """

    revolutions: int
    difference_energy_fraction: np.ndarray
    total_energy: np.ndarray
    mesh_energy: np.ndarray
    sideband_energy: np.ndarray
    sideband_to_mesh: np.ndarray

    def to_json(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self._asdict().items()}


def sideband_summary(acc: np.ndarray, theta: np.ndarray, fs: float, seconds: float, config: StudyConfig, vehicle) -> SidebandSummary:
    """Mesh and sideband energies in the pinion-order spectrum of the last `seconds`.

    The record is resampled at `samples_per_rev` samples per pinion revolution over the whole
    revolutions it holds (`pinion_angle`), so the mesh orders z_p k and their sidebands
    z_p k +- j (once per pinion revolution, where the spalled tooth meshes) fall exactly on
    bins, whatever the speed does.

    Args:
        acc: (cases, n) accelerations, m/s^2; theta: (cases, n) pinion angle, rad.
    """
    from ...signal._order_tracking import resample_to_angle, revolutions_available
    from ...signal._spectra import MeshComponents, sideband_energy

    m = int(round(seconds * fs))
    theta = np.asarray(theta[..., -m:])
    n_revs = revolutions_available(theta)
    _, resampled = resample_to_angle(acc[..., -m:], theta, config.samples_per_rev, n_revs)
    comps = MeshComponents.from_teeth(vehicle.gear.pinion_teeth, shaft=1.0, n_harmonics=ORDER_HARMONICS, n_sidebands=ORDER_SIDEBANDS)
    e = np.asarray(sideband_energy(resampled, float(config.samples_per_rev), comps))  # (cases, K, 2N+1)
    mesh = e[..., ORDER_SIDEBANDS]
    side = e.sum(axis=-1) - mesh
    resampled = np.asarray(resampled)
    diff = resampled - resampled[:1]
    return SidebandSummary(
        int(n_revs),
        np.mean(diff**2, axis=-1) / np.mean(resampled[:1] ** 2, axis=-1),
        np.mean(resampled**2, axis=-1),
        mesh,
        side,
        side.sum(-1) / mesh.sum(-1),
    )


class OffMeshEnergy(NamedTuple):
    """Spectrogram energy away from the mesh lines: energy (cases, stages, bands) sums of amp^2, (m/s^2)^2."""

    bands_hz: list[tuple[float, float]]
    stages_s: list[tuple[float, float]]
    energy: np.ndarray

    @property
    def ratio_db(self) -> np.ndarray:
        """10 log10 of each case's energy over the first case's."""
        return 10 * np.log10(self.energy / self.energy[:1])

    def to_json(self) -> dict:
        return {"bands_hz": self.bands_hz, "stages_s": self.stages_s, "energy": self.energy.tolist(), "ratio_db": self.ratio_db.tolist()}


def off_mesh_energy(times, freqs, amp, speed, fs: float, config: StudyConfig, vehicle) -> OffMeshEnergy:
    """Spectrogram energy away from the mesh lines, per frequency band and stage of the run.

    Bins within MESH_LINE_HALF_WIDTH_HZ of the mesh harmonics 1..MESH_HARMONICS_EXCLUDED (f_m
    from the speed of each frame) are left out, so what remains is what a spall would add
    besides sidebands: the natural frequencies it excites (the paper's explanation of Fig. 12).
    Stages: the stable period, the first and the second half of the traction.

    Args:
        times (frames,), freqs (m,): the spectrogram's axes (s, Hz); amp (cases, frames, m)
        in m/s^2; speed (n,) the run's speed in m/s at fs.
    """
    v = np.interp(times, np.arange(speed.size) / fs, speed)
    f_mesh = np.asarray(mesh_frequency(vehicle, v))
    off = np.ones((times.size, freqs.size), bool)
    for k in range(1, MESH_HARMONICS_EXCLUDED + 1):
        off &= np.abs(freqs[None, :] - k * f_mesh[:, None]) > MESH_LINE_HALF_WIDTH_HZ
    bands = [(lo, fs / 2 if hi is None else hi) for lo, hi in OFF_MESH_BANDS_HZ]
    mid = config.stable_time + config.traction_time / 2
    stages = [(0.0, config.stable_time), (config.stable_time, mid), (mid, config.duration)]
    energy = np.zeros((amp.shape[0], len(stages), len(bands)))
    for si, (t0, t1) in enumerate(stages):
        rows = (times >= t0) & (times < t1)
        for bi, (f0, f1) in enumerate(bands):
            cols = (freqs >= f0) & (freqs < f1)
            energy[:, si, bi] = np.sum(amp[:, rows][:, :, cols] ** 2 * off[np.ix_(rows, cols)], axis=(1, 2))
    return OffMeshEnergy(bands, stages, energy)


@dataclasses.dataclass(frozen=True)
class SpectrogramResult:
    """Fig. 12: STFT of the healthy and the largest spall (smooth track, vertical), and what it shows.

    times (frames,) s, freqs (m,) Hz, amp (2, frames, m) m/s^2; level differences in dB over
    the visible bins; order spectra per track; off-mesh energy.
    """

    frame_s: float
    hop_s: float
    compared_mm: tuple[float, float]
    times: np.ndarray
    freqs: np.ndarray
    amp: np.ndarray
    median_abs_db: float
    p95_abs_db: float
    order_spectrum: dict[str, SidebandSummary]
    off_mesh: OffMeshEnergy

    def to_json(self) -> dict:
        return {
            "frame_s": self.frame_s,
            "hop_s": self.hop_s,
            "compared_mm": list(self.compared_mm),
            "level_difference_db": {
                "median_abs": self.median_abs_db,
                "p95_abs": self.p95_abs_db,
                "note": f"20 log10(|Z_spalled| / |Z_healthy|) over the bins within {-20 * np.log10(VISIBLE_FRACTION):g} dB of each healthy frame's peak",
            },
            "order_spectrum_last_record": {k: v.to_json() for k, v in self.order_spectrum.items()},
            "off_mesh_energy": self.off_mesh.to_json(),
        }


def spectrogram_result(raw_z, distance, creep, speed, lengths_mm, fs: float, config: StudyConfig, vehicle) -> SpectrogramResult:
    """raw_z, distance, creep, speed: (tracks, lengths, n)."""
    from ...signal._spectra import spectrogram

    pair = np.array([0, len(lengths_mm) - 1])
    times, freqs, amp = (np.asarray(a) for a in spectrogram(raw_z[0][pair], fs, config.stft_window_s, config.stft_hop_s))
    ratio_db = 20 * np.log10(amp[1] / amp[0])
    visible = amp[0] >= VISIBLE_FRACTION * amp[0].max(axis=-1, keepdims=True)
    theta = pinion_angle(distance, creep, fs, vehicle)
    return SpectrogramResult(
        float(config.stft_window_s),
        float(config.stft_hop_s),
        (float(lengths_mm[0]), float(lengths_mm[-1])),
        times,
        freqs,
        amp,
        float(np.median(np.abs(ratio_db[visible]))),
        float(np.percentile(np.abs(ratio_db[visible]), 95)),
        {tr: sideband_summary(raw_z[ti][pair], theta[ti][pair], fs, config.last_s, config, vehicle) for ti, tr in enumerate(TRACKS)},
        off_mesh_energy(times, freqs, amp, speed[0, 0], fs, config, vehicle),
    )

