"""What the study runs and how it reads the signals: `StudyConfig`, `FULL`, `QUICK`, the vehicle spec.

Units: SI, except names ending `_mm` (spall sizes) and `_kmh` (speeds), the study's edge units.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pathlib
from typing import Any

from ..._defaults import DEFAULT_POINTS_PER_MESH
from ..._units import KMH as KMH
from ..._units import MM as MM
from ...track import DEFAULT_TRACK
from ...vehicle import DEFAULT_START_SPEED
from .._toml import flatten_table

#: The two track conditions of every spall length, in the order of the batch.
TRACKS: tuple[str, ...] = ("smooth", "irregular")
#: Study direction -> variable in signals.nc (first gearbox housing).
DIRECTIONS: dict[str, str] = {"vertical": "acc_z", "longitudinal": "acc_x"}

#: Files each stage writes (relative to `out`); a stage is reused only if all are present.
TVMS_FILES: tuple[str, ...] = ("fig4_length.png", "fig5_width.png", "fig6_depth.png", "tvms_study.nc", "tvms_loss_table.csv", "tvms_loss_table.json")
SIMULATION_FILES: tuple[str, ...] = ("signals.nc",)

#: Samples per mesh period of the TVMS stage's stiffness tables (Figs. 4-6).
TVMS_POINTS_PER_MESH = DEFAULT_POINTS_PER_MESH

#: Bumped when run_simulations stores different signals (an old signals.nc is then recomputed).
SIGNALS_VERSION = 2


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """What the study simulates and how it reads the signals (SI, except names ending _mm/_kmh).

    Attributes:
        lengths_mm: spall lengths along the face width, mm; 0 (healthy, the reference of
            eq. 30) must come first.
        width_mm, depth_mm: spall width (along the profile) and depth, mm.
        start_speed_kmh: traction run start speed, km/h.
        stable_time, traction_time: the run's stable period and full-traction period, s.
        track: irregular-track spectrum name (`TRACK_SPECTRA`); seed: its random seed.
        fade_margin_m, fade_in_m: optional fade-in of the irregularity: where it starts
            (ahead of the leading wheelset) and over what distance, m; fade_in_m = 0: none.
        sample_rate: output rate, Hz; dt: integration step, s (None: simulate's default).
        last_s: length of the final record of Figs. 8 and 10, s.
        window_s: window of Figs. 9, 11, 14 ("every 2 s"), s.
        skip_s: start of the first window, s (the windows are aligned to the end of the run).
        stft_window_s, stft_hop_s: spectrogram frame and hop, s.
        samples_per_rev: angular samples per pinion revolution of the order spectrum.
        fig13_length_mm: the case shown in Fig. 13, mm.
        dpi: figure resolution.
    """

    lengths_mm: tuple[float, ...] = (0.0, 4.0, 8.0, 12.0, 16.0, 20.0)
    width_mm: float = 4.0
    depth_mm: float = 4.0
    start_speed_kmh: float = DEFAULT_START_SPEED / KMH
    stable_time: float = 5.0
    traction_time: float = 20.0
    track: str = DEFAULT_TRACK
    seed: int = 0
    fade_margin_m: float = 0.5
    fade_in_m: float = 0.0
    sample_rate: float = 10_000.0
    dt: float | None = None
    last_s: float = 2.0
    window_s: float = 2.0
    skip_s: float = 1.0
    stft_window_s: float = 0.1
    stft_hop_s: float = 0.05
    samples_per_rev: int = 160
    fig13_length_mm: float = 20.0
    dpi: int = 100

    def __post_init__(self):
        if not self.lengths_mm or self.lengths_mm[0] != 0.0:
            raise ValueError(f"lengths_mm must start with 0 (the healthy reference), got {self.lengths_mm}")
        if any(b <= a for a, b in zip(self.lengths_mm, self.lengths_mm[1:])):
            raise ValueError(f"lengths_mm must increase, got {self.lengths_mm}")
        if self.fig13_length_mm not in self.lengths_mm:
            raise ValueError(f"fig13_length_mm {self.fig13_length_mm} is not one of {self.lengths_mm}")
        if not self.start_speed_kmh > 0:
            raise ValueError(f"start_speed_kmh must be > 0 km/h, got {self.start_speed_kmh}")
        duration = self.stable_time + self.traction_time
        if not (0 <= self.skip_s and self.skip_s + self.window_s <= duration and self.last_s <= duration):
            raise ValueError(
                f"the windows must fit into the {duration:g} s run: skip_s + window_s = {self.skip_s + self.window_s:g} s, last_s = {self.last_s:g} s"
            )

    @property
    def duration(self) -> float:
        return float(self.stable_time + self.traction_time)

    def fingerprint(self, *fields: str) -> str:
        """A short hash of the named fields (all when none are named), to recognise a stage's inputs."""
        d = dataclasses.asdict(self)
        if fields:
            d = {k: d[k] for k in fields}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


FULL = StudyConfig()
"""The paper's study: spall lengths 0, 4, ..., 20 mm, 10 km/h, 5 s stable + 20 s traction, 10 kHz."""

QUICK = StudyConfig(
    lengths_mm=(0.0, 10.0, 20.0),
    start_speed_kmh=68.0,
    stable_time=0.5,
    traction_time=2.5,
    sample_rate=10_000.0,
    last_s=2.0,
    window_s=0.5,
    skip_s=0.5,
    fig13_length_mm=20.0,
)
"""The quick form (`--quick`): 3 lengths, 0.5 s stable at 68 km/h + 2.5 s traction, 10 kHz.

It runs only the end of the paper's run: the last 2 s record covers 69-74 km/h, the speeds of
the full run's last record (68-73 km/h), where the mesh frequency (about 950-1030 Hz) lies well
above the 350 Hz high-pass. The low-speed part of Figs. 9, 11 and 14 (the full run's first
20 s) is not in it."""

# Fields that change what is simulated (a change invalidates signals.nc); the others only
# change how the signals are read and plotted.
SIMULATION_FIELDS: tuple[str, ...] = (
    "lengths_mm", "width_mm", "depth_mm", "start_speed_kmh", "stable_time", "traction_time",
    "track", "seed", "fade_margin_m", "fade_in_m", "sample_rate", "dt",
)


def tree_fingerprint(tree) -> str:
    """A short hash of a pytree's structure and leaf values (a Vehicle, a GearPair)."""
    import jax
    import numpy as np

    leaves, treedef = jax.tree.flatten(tree)
    h = hashlib.sha256(str(treedef).encode())
    for leaf in leaves:
        a = np.asarray(leaf)
        h.update(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.hexdigest()[:16]


def simulation_fingerprint(config: StudyConfig, vehicle) -> str:
    """Identifies stage 2's inputs: the signal format, the simulated fields and the vehicle."""
    return f"v{SIGNALS_VERSION}-{config.fingerprint(*SIMULATION_FIELDS)}-{tree_fingerprint(vehicle)}"


def tvms_fingerprint(vehicle) -> str:
    """Identifies stage 1's inputs: the gear pair and the table resolution."""
    return f"ppm{TVMS_POINTS_PER_MESH}-{tree_fingerprint(vehicle.gear)}"


# ---- vehicle spec files ----------------------------------------------------------------------




def load_vehicle_spec(path) -> dict[str, Any]:
    """Read a TOML vehicle spec: {dotted Vehicle leaf path: value in SI}.

    Keys are dotted paths (`kzp = 1.2e6`, `"gear.face_width" = 0.03`) or TOML tables
    (`[gear]` then `face_width = 0.03`), which are the same thing.

    Raises:
        ValueError: the file is missing, unreadable, not TOML or empty.
    """
    import tomllib

    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"vehicle spec {str(path)!r} is not a file")
    try:
        with open(path, "rb") as f:
            table = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"vehicle spec {str(path)!r} is not valid TOML: {e}") from None
    except OSError as e:
        raise ValueError(f"vehicle spec {str(path)!r} cannot be read: {e.strerror}") from None
    spec = flatten_table(table)
    if not spec:
        raise ValueError(f"vehicle spec {str(path)!r} sets no parameter")
    return spec


def vehicle_from_spec(path, base=None):
    """`base` (default `Vehicle()`) with the parameters of the TOML spec at `path` replaced."""
    from ...vehicle._vehicle import Vehicle

    base = Vehicle() if base is None else base
    return base.replace(load_vehicle_spec(path))
