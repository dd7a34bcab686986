"""The names the model's registries hold, as plain data: what a sweep spec and the command
line are checked against before JAX starts (docs/design.md sec. 7).

The registries themselves (`signal.INDICATORS`, `simulation.SIGNALS`, `vehicle.SCENARIOS`,
`track.TRACK_SPECTRA`) live in modules that import JAX; each of those modules asserts at
import that it agrees with this one, so the two cannot drift apart. The leaves of `Vehicle`
are read from its source (`vehicle_leaf_paths`), and a test holds all of it to the live
objects. Importing this module imports only the standard library.
"""

from __future__ import annotations

import ast
import functools
import pathlib
import sys
from collections.abc import Iterable
from typing import NamedTuple

TRACK_SPECTRUM_NAMES = (
    "none", "fra1", "fra2", "fra3", "fra4", "fra5", "fra6", "german_low", "german_high", "china_mainline",
    "china_60kg_welded",
)
"""The built-in track spectra, by name: the keys of `track.TRACK_SPECTRA`."""

INDICATOR_NAMES = ("rms", "kurtosis", "crest_factor", "variance", "peak_to_peak", "skewness")
"""The built-in indicators of `signal.INDICATORS`, in registration order."""

PAPER_INDICATORS = ("rms", "kurtosis", "crest_factor", "variance")
"""The paper's four indicators (sec. 4.2), in the paper's order."""

CHANNEL_UNITS = {
    "gearbox_acc_x": "m/s^2",
    "gearbox_acc_z": "m/s^2",
    "mesh_force": "N",
    "dte": "m",
    "mesh_stiffness": "N/m",
    "wheel_rail_normal_force": "N",
    "adhesion_force": "N",
    "creep_velocity": "m/s",
    "motor_torque": "N m",
}
"""The per-wheelset signals of `simulation.SIGNALS` (the channels a sweep can analyse) -> unit."""


class ScenarioFacts(NamedTuple):
    """What a spec needs to know of a scenario class: the keys its `from_settings` accepts
    (`settings_defaults`) and the settings whose sum is its simulated time."""

    settings: tuple[str, ...]
    duration: tuple[str, ...]


SCENARIO_FACTS = {
    "traction": ScenarioFacts(("stable_time", "traction_time", "ramp_time"), ("stable_time", "traction_time")),
    "constant": ScenarioFacts(("duration", "motor_torque"), ("duration",)),
}
"""The built-in scenarios of `vehicle.SCENARIOS`, by name."""


def registered(module: str, registry: str, builtin: Iterable[str]) -> tuple[str, ...]:
    """The names of a registry a user may extend (`register_indicator`, a new scenario class):
    the live registry's keys once its module is imported, else the built-in names (nothing
    can have been registered in a module that was never imported)."""
    loaded = sys.modules.get(module)
    return tuple(getattr(loaded, registry)) if loaded is not None else tuple(builtin)


@functools.cache
def vehicle_leaf_paths() -> tuple[str, ...]:
    """The dotted paths of `Vehicle().leaf_paths()`, read from the classes' source.

    A leaf is a field annotated ``float | Array``; a field annotated with a module class
    (``gear: GearPair``) contributes that class's leaves under its name. Static fields (tooth
    counts) have other annotations and are not leaves.
    """
    root = pathlib.Path(__file__).parent
    classes = {
        **_annotations(root / "vehicle" / "_vehicle.py"),
        **_annotations(root / "gear" / "_geometry.py"),
    }

    def leaves(cls: str, prefix: str):
        for name, annotation in classes[cls]:
            if annotation == "float | Array":
                yield prefix + name
            elif annotation in classes:
                yield from leaves(annotation, prefix + name + ".")

    return tuple(leaves("Vehicle", ""))


def _annotations(path: pathlib.Path) -> dict[str, list[tuple[str, str]]]:
    """class name -> [(field, annotation source)] of the annotated fields of each class."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {
        node.name: [
            (item.target.id, ast.unparse(item.annotation))
            for item in node.body
            if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name)
        ]
        for node in tree.body
        if isinstance(node, ast.ClassDef)
    }
