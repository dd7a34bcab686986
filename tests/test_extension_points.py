"""Each extension point is one place: a track spectrum is one registry entry, an indicator one
`register_indicator` call, a scenario one subclass. (A force element is one table entry:
tests/vehicle/test_physics_tables.py.) Each new piece is checked against an independent result."""

from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax.signal import _registry
from railgear_jax.study.sweep import SweepSpec, _compute
from railgear_jax.track import _spectra


def test_a_new_track_spectrum_is_one_entry(monkeypatch):
    """A flat PSD S0 over [Omega_1, Omega_2] registered by name: the simulator's validation
    accepts the name, and the sampled profile's variance is S0 (Omega_2 - Omega_1)."""
    s0 = 1e-8  # m^2/(rad/m)
    flat = rg.track.CallableSpectrum(lambda omega: jnp.full_like(omega, s0))
    monkeypatch.setitem(_spectra.TRACK_SPECTRA, "flat_test_line", flat)
    assert rg.track_spectrum("flat_test_line") is flat
    band = (0.5, 20.0)  # wavelengths, m
    expect = s0 * (2 * np.pi / band[0] - 2 * np.pi / band[1])
    np.testing.assert_allclose(float(rg.track.band_variance("flat_test_line", band)), expect, rtol=1e-9)
    prof = rg.sample_track("flat_test_line", jax.random.PRNGKey(3), 2000.0, wavelength_band=band)
    z = np.asarray(prof.values)
    # random phases, deterministic amplitudes: the variance over the period is the band's
    np.testing.assert_allclose(np.var(z), expect, rtol=0.02)
    rg.simulation.validate_inputs(rg.Vehicle(), rg.ConstantSpeed(speed=10.0, duration=0.01), track="flat_test_line", sample_rate=10_000.0, dt=2e-5)


def _impulse_factor(x):
    """max|x| / mean|x|: a shape factor of impacts (not one of the paper's four)."""
    return jnp.max(jnp.abs(x), axis=-1) / jnp.mean(jnp.abs(x), axis=-1)


def test_a_new_indicator_is_one_entry(monkeypatch):
    """One register_indicator call: the sweep spec accepts its name and the sweep's compiled
    analysis computes it (checked against numpy), with the unit from its template."""
    monkeypatch.setattr(_registry, "_REGISTRY", dict(_registry._REGISTRY))
    monkeypatch.setattr(_registry, "INDICATORS", _registry.MappingProxyType(_registry._REGISTRY))
    rg.register_indicator(rg.Indicator("impulse_factor", _impulse_factor, "1", "impulse factor"), replace=False)
    with pytest.raises(ValueError, match="already registered"):
        _registry.register_indicator(rg.Indicator("impulse_factor", _impulse_factor, "1", "impulse factor"))
    assert _registry.indicator_unit("impulse_factor", "m/s^2") == "1"
    spec = SweepSpec.from_dict(
        {"sweep": {"duration_s": 0.05, "indicators": ["rms", "impulse_factor"]}, "grid": {"speed_kmh": [40.0]}}
    )
    assert spec.settings.indicators == ("rms", "impulse_factor")
    x = np.random.default_rng(0).standard_normal((2, 1, 1, 500))
    ind, finite = _compute.analysis_program(("rms", "impulse_factor"), 400)(jnp.asarray(x), None)
    w = x[..., -400:]
    want = np.stack([np.sqrt(np.mean(w**2, -1)), np.max(np.abs(w), -1) / np.mean(np.abs(w), -1)], axis=1)
    np.testing.assert_allclose(np.asarray(ind), want, rtol=1e-12)
    assert bool(np.all(np.asarray(finite)))


class Coasting(rg.vehicle.AbstractScenario):
    """Motors off: the vehicle coasts from `speed`, decelerated by its running resistance."""

    name: ClassVar[str] = "coasting_test"
    settings_defaults: ClassVar[dict[str, Any]] = {"duration": 0.1}

    speed: Any
    duration_s: float = 0.1

    @classmethod
    def from_settings(cls, speed, settings):
        return cls(speed=speed, duration_s=cls._settings(settings)["duration"])

    @property
    def duration(self):
        return self.duration_s

    @property
    def initial_speed(self):
        return self.speed

    def target_speed(self, t):
        return self.speed

    def feedforward_torque(self, vehicle):
        return jnp.zeros(())

    def load_force(self, vehicle):
        return jnp.zeros(())

    def drive_torque(self, t, v, integral, omega, vehicle):
        return jnp.zeros_like(omega)

    def max_speed_bound(self, vehicle):
        return float(jnp.max(jnp.asarray(self.speed)))


def test_a_new_scenario_is_one_class():
    """A subclass registers itself by name; simulate runs it; the coasting vehicle decelerates
    at R(v) / (M + M_rot), R the Davis resistance, M_rot the rotating parts' equivalent mass."""
    assert rg.vehicle.SCENARIOS["coasting_test"] is Coasting
    v0 = 60.0 / 3.6
    sc = rg.vehicle.SCENARIOS["coasting_test"].from_settings(v0, {"duration": 0.05})
    veh = rg.Vehicle()
    ds = rg.simulate(veh, sc, track="none", sample_rate=2_000.0, progress=False)
    assert int(ds["status"]) == 0
    from railgear_jax.vehicle import running_resistance

    expect = -float(running_resistance(veh, v0)) / float(veh.total_mass + veh.rotating_equivalent_mass)
    acc = ds["acceleration"].values[len(ds.time) // 2 :].mean()
    np.testing.assert_allclose(acc, expect, rtol=0.02)
    assert float(ds["speed"][-1]) < v0
    # a sweep spec names it, and takes its simulated time from the class
    spec = SweepSpec.from_dict({"sweep": {"duration_s": 0.07, "scenario": "coasting_test"}, "grid": {"spall_length_mm": [0.0, 4.0]}})
    assert spec.scenario_names() == ["coasting_test"] and spec.record_s("coasting_test") == pytest.approx(0.07)
