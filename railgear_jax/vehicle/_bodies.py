"""The vehicle's bodies and coordinates: the body table, index ranges, sizes, sides, gravity.

Bodies (index ranges of the (27, 3) coordinate array, from the table `BODY_GROUPS`; each
body has x, z, beta):

    0       car body
    1-2     bogie frames (front, rear)
    3-6     axleboxes (one per wheelset; each stands for the left and right box: mass x 2)
    7-10    wheelsets (with the gear wheel)
    11-14   pinions
    15-18   gearbox housings
    19-22   motor rotors
    23-26   motor housings

Wheelset i (0..3) sits on bogie i // 2, in front of the bogie centre when i is even. Every
gearbox has its pinion and motor towards the bogie centre, so neighbouring drives are
mirrored (the paper's (-1)^i factors in eqs. 1, 5, 6, 9, 10, 14c-16c).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: Gravitational acceleration on the bodies, m/s^2.
GRAVITY = 9.81
N_WHEELSETS = 4


class BodyGroup(NamedTuple):
    """A group of identical bodies: name, how many, the Vehicle fields of their mass (kg)
    and pitch inertia (kg m^2), and the physical bodies each stands for (2: left and right)."""

    name: str
    count: int
    mass: str
    inertia: str
    multiplicity: float = 1.0


#: The bodies, in the order of the (N_BODIES, 3) coordinate array. Adding a body is one
#: entry here (its elements go in `LINEAR_ELEMENTS`, its forces in `NONLINEAR_FORCES`).
BODY_GROUPS: tuple[BodyGroup, ...] = (
    BodyGroup("car_body", 1, "car_mass", "car_inertia"),
    BodyGroup("bogie", 2, "bogie_mass", "bogie_inertia"),
    BodyGroup("axlebox", N_WHEELSETS, "axlebox_mass", "axlebox_inertia", 2.0),
    BodyGroup("wheelset", N_WHEELSETS, "wheelset_mass", "wheelset_inertia"),
    BodyGroup("pinion", N_WHEELSETS, "pinion_mass", "pinion_inertia"),
    BodyGroup("gearbox", N_WHEELSETS, "gearbox_mass", "gearbox_inertia"),
    BodyGroup("rotor", N_WHEELSETS, "rotor_mass", "rotor_inertia"),
    BodyGroup("motor", N_WHEELSETS, "motor_mass", "motor_inertia"),
)


def body_index(name: str) -> np.ndarray:
    """Indices of the bodies of group `name` in the coordinate array."""
    start = 0
    for g in BODY_GROUPS:
        if g.name == name:
            return np.arange(start, start + g.count)
        start += g.count
    raise ValueError(f"unknown body group {name!r}; known: {[g.name for g in BODY_GROUPS]}")


N_BODIES = sum(g.count for g in BODY_GROUPS)
N_DOF = 3 * N_BODIES
CAR = int(body_index("car_body")[0])
BOGIE = body_index("bogie")
AXLEBOX = body_index("axlebox")
WHEELSET = body_index("wheelset")
PINION = body_index("pinion")
GEARBOX = body_index("gearbox")
ROTOR = body_index("rotor")
MOTOR = body_index("motor")
BODY_NAMES = [g.name if g.count == 1 else f"{g.name}_{i + 1}" for g in BODY_GROUPS for i in range(g.count)]

# Wheelset -> its bogie, and its side of the bogie (+1 front, -1 rear).
WHEELSET_BOGIE = np.array([0, 0, 1, 1])
WHEELSET_SIDE = np.array([1.0, -1.0, 1.0, -1.0])
BOGIE_SIDE = np.array([1.0, -1.0])
