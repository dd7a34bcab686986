"""Property: valid-looking random input never gives status 0 with a non-finite or exploding result.

Hypothesis (derandomised, a fixed number of examples) draws cases as a user might write them:
speed 5-120 km/h, spall sizes across their allowed range including its edges (and a little
past them), a track class and seed, a step near and past RK4's stability limit and an output
rate near twice the mesh frequency. Each draw ends in one of three ways:

* refused before anything is compiled, the message naming the parameter (past a limit);
* run, with status 0 and every signal finite, the gearbox accelerations' RMS below
  `ACC_RMS_BOUND`;
* run, with a non-zero status that has a meaning.

The accepted draws are run in two vmapped `simulate` calls, one per static configuration
(the default step and output rate; a step at 0.999 of the limit with an output rate 1.16
times twice the mesh frequency at 120 km/h), so the property costs two compilations.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from railgear_jax import STATUS_MEANING, Status
from railgear_jax.gear import Spall, spall_bounds
from railgear_jax.simulation import SIGNALS, max_stable_step, simulate, track_extent, validate_inputs
from railgear_jax.track import TrackProfile, sample_track
from railgear_jax.vehicle import ConstantSpeed, mesh_frequency

KMH = 1 / 3.6
from _shared import VEHICLE as VEH
PAIR = VEH.gear
DURATION = 0.02  # s simulated per case
V_MAX = 120 * KMH
TRACKS = ("none", "fra3", "fra5", "fra6")
N_EXAMPLES = 18

# "Exploding": a gearbox-housing acceleration RMS no physical run of this model reaches, m/s^2
# (100 g). The housing hangs on the axle, so it follows the wheelset vertically: its vibration is
# the wheel-rail and mesh force fluctuations over the unsprung mass. The worst valid-looking
# input found by this search, FRA class 3 track at 108 km/h, lifts wheels 2 and 3 off the rail
# (normal force 0, then up to 208 kN) and gives RMS 116, 344, 166, 126 m/s^2 on the four
# housings, converged in the step (344.09, 344.38, 344.52 m/s^2 at dt = 2e-5, 1e-5, 5e-6 s):
# the model's physics, not a numerical blow-up, which grows exponentially past any such level
# (a smooth track gives 8.8 m/s^2, the 0.1 s runs past the step limit of the issue 82-265 m/s^2
# before their growth was capped by tooth separation; those are refused before the run).
ACC_RMS_BOUND = 100 * 9.81


def _dt_used(sample_rate: float, dt: float) -> float:
    """The step the simulator takes: dt rounded so that the output falls on steps (documented)."""
    n_sub = max(int(round(1.0 / (sample_rate * dt))), 1)
    return 1.0 / (sample_rate * n_sub)


LIMIT = max_stable_step(VEH)
# The edge configuration: 3 steps per output sample at 0.999 of the limit.
EDGE_RATE = 1.0 / (3 * 0.999 * LIMIT)
GROUPS = {"default": (1e4, 2e-5), "edge": (EDGE_RATE, 1.0 / (3 * EDGE_RATE))}


@st.composite
def cases(draw):
    speed_kmh = draw(st.floats(5.0, 120.0))
    face = float(PAIR.face_width)
    length = draw(st.one_of(st.just(0.0), st.just(face * (1 - 1e-6)), st.floats(0.0, face), st.just(face)))
    width = draw(st.one_of(st.just(4e-3), st.floats(0.2e-3, 8e-3)))
    depth_frac = draw(st.one_of(st.just(1 - 1e-6), st.floats(0.01, 1.0), st.just(1.0)))
    return dict(
        speed=speed_kmh * KMH,
        length=length,
        width=width,
        depth_frac=depth_frac,
        track=draw(st.sampled_from(TRACKS)),
        seed=draw(st.integers(0, 2**32 - 1)),
        group=draw(st.sampled_from(sorted(GROUPS))),
        dt_factor=draw(st.one_of(st.floats(0.5, 0.999), st.floats(1.001, 2.0))),
        rate_factor=draw(st.one_of(st.floats(0.8, 0.999), st.floats(1.001, 1.5))),
    )


def _spall_or_refusal(c):
    """The case's Spall, or the refusal (an error naming a size) if a size is past its bound."""
    w_max = float(spall_bounds(PAIR, Spall(0.0, 4e-3, 4e-3))["width"][1])  # at the pitch circle
    probe = Spall(0.0, min(c["width"], w_max), 1e-4)
    d_max = float(spall_bounds(PAIR, probe)["depth"][1])
    depth = c["depth_frac"] * d_max
    outside = []
    if c["length"] >= float(PAIR.face_width):
        outside.append("length")
    if c["width"] > w_max:
        outside.append("active flank")
    if c["width"] <= w_max and c["depth_frac"] >= 1.0:
        outside.append("depth")
    sp = Spall(c["length"], c["width"], depth)
    scenario = ConstantSpeed(c["speed"], duration=DURATION)
    if outside:
        with pytest.raises(ValueError) as info:
            validate_inputs(VEH, scenario, sp, sample_rate=1e4, dt=2e-5)
        assert any(word in str(info.value) for word in outside), (outside, str(info.value))
        return None
    validate_inputs(VEH, scenario, sp, sample_rate=1e4, dt=2e-5)
    return sp


def _check_limits(c):
    """The step and the output rate: refused past their limits, naming them; accepted inside."""
    scenario = ConstantSpeed(c["speed"], duration=DURATION)
    # a step near the limit, one step per output sample (so the rounding keeps it as drawn, and
    # the output rate 1/dt >= 1 / (2 LIMIT) = 5.9 kHz is above twice the mesh frequency at 120 km/h)
    dt = c["dt_factor"] * LIMIT
    fs = 1.0 / dt
    assert _dt_used(fs, dt) == pytest.approx(dt, rel=1e-12)
    if c["dt_factor"] > 1:
        with pytest.raises(ValueError, match=r"dt .* exceeds RK4's stability limit"):
            validate_inputs(VEH, scenario, sample_rate=fs, dt=dt)
    else:
        validate_inputs(VEH, scenario, sample_rate=fs, dt=dt)
    # an output rate near twice the mesh frequency, with a step well inside the limit
    fs = c["rate_factor"] * 2 * float(mesh_frequency(VEH, c["speed"]))
    dt = 1.0 / (fs * math.ceil(1.0 / (fs * 0.9 * LIMIT)))
    if c["rate_factor"] < 1:
        with pytest.raises(ValueError, match="sample_rate .* below twice the highest mesh frequency"):
            validate_inputs(VEH, scenario, sample_rate=fs, dt=dt)
    else:
        validate_inputs(VEH, scenario, sample_rate=fs, dt=dt)


def _tracks(members, length, start):
    """One periodic profile per case on a common grid (the extent of the fastest speed drawn)."""
    profiles = [sample_track(c["track"], jax.random.PRNGKey(c["seed"]), length, start=start) for c in members]
    ref = profiles[0]
    return TrackProfile(
        values=jnp.stack([p.values for p in profiles]),
        slopes=jnp.stack([p.slopes for p in profiles]),
        start=ref.start,
        dx=ref.dx,
        periodic=True,
    )


@pytest.mark.slow
def test_random_valid_looking_inputs_never_give_status_ok_with_a_bad_result():
    accepted: dict[str, list] = {g: [] for g in GROUPS}

    @settings(max_examples=N_EXAMPLES, derandomize=True, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(cases())
    def draw_and_check(c):
        _check_limits(c)
        sp = _spall_or_refusal(c)
        if sp is not None:
            accepted[c["group"]].append((c, sp))

    draw_and_check()
    n_run = sum(len(v) for v in accepted.values())
    assert n_run >= N_EXAMPLES // 3, f"only {n_run} of {N_EXAMPLES} draws were valid: the strategy tests little"

    # the track extent of the fastest possible case, so that every case shares one grid
    length, start = track_extent(VEH, ConstantSpeed(V_MAX, duration=DURATION))
    worst = 0.0
    for group, members in accepted.items():
        if not members:
            continue
        fs, dt = GROUPS[group]
        cs = [c for c, _ in members]
        spalls = Spall(
            jnp.array([float(s.length) for _, s in members]),
            jnp.array([float(s.width) for _, s in members]),
            jnp.array([float(s.depth) for _, s in members]),
        )
        ds = simulate(
            VEH,
            ConstantSpeed(jnp.array([c["speed"] for c in cs]), duration=DURATION),
            spalls,
            track=_tracks(cs, length, start),
            sample_rate=fs,
            dt=dt,
        )
        status = ds.status.values
        for i, c in enumerate(cs):
            code = int(status[i])
            assert code in {int(k) for k in STATUS_MEANING}, (c, code)
            if code != Status.OK:
                continue  # a run that says why it is not usable: allowed
            for name in SIGNALS:
                v = ds[name].isel(case=i).values
                assert np.all(np.isfinite(v)), (group, c, name)
            for name in ("gearbox_acc_z", "gearbox_acc_x"):
                a = ds[name].isel(case=i).values
                rms = float(np.sqrt(np.mean(a**2)))
                worst = max(worst, rms)
                assert rms < ACC_RMS_BOUND, (group, c, name, rms)
        # a valid-looking case inside every limit is expected to run cleanly
        assert np.mean(status == Status.OK) >= 0.5, (group, status)
    assert worst > 0.0  # at least one run was checked against the bound
