"""The named output signals of a simulation, with units: one table for `simulate`, sweeps,
identification and the docs. The force signals come from the nonlinear force table
(`railgear_jax.vehicle._forces.NONLINEAR_FORCES`), so adding a force with a signal is one entry."""

from __future__ import annotations

from ..vehicle._forces import NONLINEAR_FORCES, Signal


#: name -> Signal(unit, per_wheelset, description), in output order.
SIGNALS: dict[str, Signal] = {
    "gearbox_acc_x": Signal("m/s^2", True, "gearbox housing longitudinal acceleration (absolute, includes the vehicle's)"),
    "gearbox_acc_z": Signal("m/s^2", True, "gearbox housing vertical acceleration, z downward"),
    **{name: sig for force in NONLINEAR_FORCES for name, sig in force.signals.items()},
    "speed": Signal("m/s", False, "vehicle speed ds/dt"),
    "acceleration": Signal("m/s^2", False, "vehicle (centre of mass) acceleration"),
    "distance": Signal("m", False, "distance travelled s"),
}
