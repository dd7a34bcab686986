"""mesh_stiffness's one-spall path against the table and the quadrature reference; bad input
(non-finite angles, traced invalid sizes, points_per_mesh, Spall leaves) and spall_bounds."""

import math
import pathlib
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax import gear
from railgear_jax.gear import _tvms

PAIR = rg.GearPair()
Z1, Z2 = PAIR.pinion_teeth, PAIR.gear_teeth
MESH = 2 * math.pi / Z1
PPM = 16
RNG = np.random.default_rng(7)


def mm(*v):
    return tuple(1e-3 * x for x in v)


# ---- the one-spall path equals the table, at arbitrary (unsorted, shifted) angles ----------
@pytest.fixture(scope="module")
def pinion_case():
    n = 6
    batch = rg.Spall(
        jnp.asarray(RNG.uniform(1e-3, 20e-3, n)),
        jnp.asarray(RNG.uniform(1e-3, 5e-3, n)),
        jnp.asarray(RNG.uniform(0.5e-3, 4e-3, n)),
        tooth=jnp.asarray([0, 21, 3, 10, 0, 21]),
    )
    tables = jax.vmap(lambda s: rg.stiffness_table(PAIR, s, PPM).values)(batch)
    return batch, np.asarray(tables)


def _shuffled_table_points(period, n_points, revolutions):
    """Table sample indices in random order, with angles shifted by whole periods (both signs)."""
    idx = RNG.permutation(n_points)
    shift = RNG.integers(-revolutions, revolutions + 1, n_points)
    angles = idx * (period / n_points) + shift * period
    return idx, angles


def test_pinion_spalls_at_shuffled_angles_equal_the_table(pinion_case):
    batch, tables = pinion_case
    idx, angles = _shuffled_table_points(2 * math.pi, Z1 * PPM, 3)
    k = jax.vmap(lambda s: rg.mesh_stiffness(PAIR, angles, s))(batch)
    np.testing.assert_allclose(np.asarray(k), tables[:, idx], rtol=1e-12)
    # The spall changed something (else the comparison would not test the spalled pair).
    healthy = np.asarray(rg.stiffness_table(PAIR, None, PPM).values)
    assert np.all(np.max(healthy[None, idx] - np.asarray(k), axis=1) > 1e6)


def test_gear_spall_equals_the_table_over_a_gear_revolution():
    sp = rg.Spall(*mm(14, 4, 3), tooth=97, on="gear")
    table = rg.stiffness_table(PAIR, sp, PPM)
    idx, angles = _shuffled_table_points(table.period, Z2 * PPM, 1)
    k = rg.mesh_stiffness(PAIR, angles.reshape(7, -1), sp)  # any shape
    np.testing.assert_allclose(np.asarray(k).ravel(), np.asarray(table.values)[idx], rtol=1e-12)
    d = np.asarray(rg.stiffness_table(PAIR, None, PPM).values)[:PPM].max() - np.asarray(table.values).min()
    assert d > 1e7


def test_window_is_the_contact_only_and_traced_angles_give_the_same_numbers():
    sp = rg.Spall(*mm(12, 4, 4), tooth=5)
    angles = np.asarray(rg.stiffness_table(PAIR, None, 64).angles)
    w = _tvms._window_size(PAIR, angles, (sp,), 2)
    # The tooth's contact, eps = 1.73 mesh periods of 64 samples (+ the quantum): not the
    # 1,408 angles.
    eps = float(PAIR.contact_ratio)
    assert eps * 64 <= w <= eps * 64 + 9
    f = jax.jit(lambda th: rg.mesh_stiffness(PAIR, th, sp))  # traced angles: every angle a candidate
    np.testing.assert_allclose(np.asarray(f(angles)), np.asarray(rg.mesh_stiffness(PAIR, angles, sp)), rtol=1e-13)


def test_angles_all_inside_the_window_against_the_quadrature_reference():
    # Every angle in the spalled tooth's contact (window = all angles), against scipy quad.
    sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / "benchmarks"))
    import quad_reference

    tooth = 4
    frac = RNG.permutation(np.linspace(0.03, 1.69, 9))
    angles = (tooth + frac) * MESH + 2 * math.pi  # one revolution on
    # The reference puts its spall on pinion tooth 0: the same contact, tooth mesh periods earlier.
    ref = np.array([quad_reference.mesh_stiffness_point(f * MESH, (16.0, 5.0, 4.5)) for f in frac])
    k = np.asarray(rg.mesh_stiffness(PAIR, angles, rg.Spall(*mm(16, 5, 4.5), tooth=tooth)))
    np.testing.assert_allclose(k, ref, rtol=1e-9)


def test_traced_gear_pair_with_a_spall_equals_a_loop():
    # Traced pair: the contact ratio is unknown before compiling, the window spans max_pairs.
    sp = rg.Spall(*mm(12, 4, 4), tooth=2)
    angles = np.linspace(0.0, 4 * MESH, 40)
    widths = jnp.asarray([0.06, 0.08])
    vm = jax.vmap(lambda w: rg.mesh_stiffness(rg.GearPair(face_width=w), angles, sp))(widths)
    loop = [rg.mesh_stiffness(rg.GearPair(face_width=float(w)), angles, sp) for w in widths]
    np.testing.assert_allclose(np.asarray(vm), np.stack([np.asarray(x) for x in loop]), rtol=1e-13)


# ---- non-finite angles ------------------------------------------------------------------
@pytest.mark.parametrize(
    "spalls",
    [None, rg.Spall(*mm(10, 4, 4)), [rg.Spall(*mm(10, 4, 4)), rg.Spall(*mm(6, 3, 2), tooth=1)]],
    ids=["healthy", "one spall", "two spalls"],
)
def test_non_finite_angle_gives_nan_and_leaves_the_others_alone(spalls):
    good = np.linspace(0.0, 2 * MESH, 9)
    angles = np.concatenate([good[:3], [np.nan, np.inf, -np.inf], good[3:]])
    k = np.asarray(rg.mesh_stiffness(PAIR, angles, spalls))
    assert np.all(np.isnan(k[3:6]))
    ref = np.asarray(rg.mesh_stiffness(PAIR, good, spalls))
    np.testing.assert_allclose(np.concatenate([k[:3], k[6:]]), ref, rtol=1e-13)
    assert np.all(ref > 1e8)


# ---- traced invalid sizes raise at run time ------------------------------------------------
THETA = jnp.linspace(0.0, 2 * MESH, 33)


@eqx.filter_jit
def _k_of_sizes(a, b, c):
    return rg.mesh_stiffness(PAIR, THETA, rg.Spall(a, b, c))


@eqx.filter_jit
def _table_mean(a, b, c):
    return jnp.mean(rg.stiffness_table(PAIR, rg.Spall(a, b, c), points_per_mesh=PPM).values)


@pytest.mark.parametrize(
    "sizes, match",
    [
        ((-0.5e-3, 4e-3, 4e-3), "length"),
        ((float("nan"), 4e-3, 4e-3), "length"),
        ((0.07, 4e-3, 4e-3), "length"),
        ((10e-3, -1e-3, 4e-3), "width"),
        ((10e-3, 12e-3, 4e-3), "active flank"),
        ((10e-3, 4e-3, 0.0), "depth"),
        ((10e-3, 4e-3, 9e-3), "depth"),
        ((10e-3, 4e-3, float("nan")), "depth"),
    ],
)
def test_traced_invalid_sizes_raise_at_run_time(sizes, match):
    with pytest.raises(Exception, match=match):
        jax.block_until_ready(_k_of_sizes(*(jnp.asarray(v) for v in sizes)))
    with pytest.raises(Exception, match=match):
        jax.block_until_ready(_table_mean(*(jnp.asarray(v) for v in sizes)))


@eqx.filter_jit
def _table_mean_nan(a, b, c):
    return jnp.mean(rg.stiffness_table(PAIR, rg.Spall(a, b, c), points_per_mesh=PPM, on_invalid="nan").values)


def _lowered_text(f, *sizes):
    return jax.jit(f).lower(*(jnp.asarray(v) for v in sizes)).as_text()


def test_on_invalid_nan_gives_nan_without_a_host_callback_and_valid_sizes_unchanged():
    valid = [jnp.asarray(v) for v in mm(10, 4, 4)]
    assert float(_table_mean_nan(*valid)) == float(_table_mean(*valid))
    assert np.isnan(float(_table_mean_nan(*(jnp.asarray(v) for v in (-0.5e-3, 4e-3, 4e-3)))))
    # the persistent compilation cache does not store a program that holds a host callback
    assert "callback" in _lowered_text(_table_mean, *mm(10, 4, 4))
    assert "callback" not in _lowered_text(_table_mean_nan, *mm(10, 4, 4))
    with pytest.raises(ValueError, match="on_invalid must be one of 'raise', 'nan', got 'off'"):
        rg.stiffness_table(PAIR, rg.Spall(*mm(10, 4, 4)), points_per_mesh=PPM, on_invalid="off")


def test_traced_negative_length_no_longer_stiffer_than_healthy_and_valid_sizes_run():
    k = np.asarray(_k_of_sizes(*(jnp.asarray(v) for v in mm(10, 4, 4))))
    healthy = np.asarray(rg.mesh_stiffness(PAIR, THETA))
    assert np.all(k <= healthy * (1 + 1e-12)) and np.any(k < healthy * (1 - 1e-3))


def test_vmap_raises_if_any_member_is_invalid_and_not_otherwise():
    f = jax.jit(jax.vmap(lambda a: rg.mesh_stiffness(PAIR, THETA, rg.Spall(a, 4e-3, 4e-3))))
    ok = np.asarray(f(jnp.asarray([2e-3, 8e-3, 16e-3])))
    assert np.all(np.diff(ok.min(axis=1)) < 0)  # longer spall, lower minimum
    with pytest.raises(Exception, match="length"):
        jax.block_until_ready(f(jnp.asarray([2e-3, -0.5e-3, 16e-3])))


def test_gradient_through_the_checks_against_central_differences():
    x = [jnp.asarray(v) for v in mm(10, 4, 3)]
    g = jax.grad(_table_mean, argnums=(0, 1, 2))(*x)
    for i in range(3):
        h = 1e-7
        xp, xm = list(x), list(x)
        xp[i] = xp[i] + h
        xm[i] = xm[i] - h
        fd = float(_table_mean(*xp) - _table_mean(*xm)) / (2 * h)
        assert float(g[i]) < 0  # every size softens the mesh
        assert float(g[i]) == pytest.approx(fd, rel=1e-4)
    # Forward mode (what identification may use) through the checks: the same derivatives.
    fwd = jax.jacfwd(lambda v: _table_mean(v[0], v[1], v[2]))(jnp.stack(x))
    np.testing.assert_allclose(np.asarray(fwd), np.asarray(g), rtol=1e-10)


# ---- spall_bounds -----------------------------------------------------------------------
@pytest.mark.parametrize("on, position", [("pinion", None), ("pinion", 0.0565), ("gear", None)])
def test_spall_bounds_are_the_validation_limits(on, position):
    base = dict(length=8e-3, width=3e-3, depth=2e-3, position=position, on=on)
    b = gear.spall_bounds(PAIR, rg.Spall(**base))
    assert set(b) == {"length", "width", "depth", "position"}
    assert float(b["length"][1]) == pytest.approx(0.07)
    for name, (lo, hi) in b.items():
        lo, hi = float(lo), float(hi)
        assert lo < hi
        span = hi - lo
        inside = dict(base, **{name: lo + 1e-3 * span if name != "length" else lo})
        inside_hi = dict(base, **{name: hi - 1e-3 * span})
        outside = dict(base, **{name: hi + 1e-3 * span})
        for ok in (inside, inside_hi):
            rg.mesh_stiffness(PAIR, THETA[:2], rg.Spall(**ok))
        with pytest.raises(ValueError):
            rg.mesh_stiffness(PAIR, THETA[:2], rg.Spall(**outside))
    # The spall's own centre sits inside its position range; the depth bound is the tooth
    # thickness at the outer edge, below the thickness at the pitch circle.
    g = getattr(PAIR, on)
    assert float(b["depth"][1]) < float(g.thickness(g.pitch_radius)) + 1e-12


def test_spall_bounds_of_a_batch_are_traceable():
    batch = rg.Spall(jnp.asarray([4e-3, 8e-3]), jnp.asarray([2e-3, 5e-3]), 2e-3)
    b = jax.jit(lambda s: gear.spall_bounds(PAIR, s))(batch)
    assert b["width"][1].shape == (2,)
    # A wider spall must sit further from the flank's ends: a narrower position range.
    lo, hi = np.asarray(b["position"][0]), np.asarray(b["position"][1])
    assert (hi - lo)[1] < (hi - lo)[0]
    np.testing.assert_allclose((hi - lo), (hi - lo)[0] - (np.asarray([2e-3, 5e-3]) - 2e-3), rtol=1e-12)


# ---- points_per_mesh ------------------------------------------------------------------
@pytest.mark.parametrize("ppm, exc", [(0, ValueError), (1, ValueError), (7, ValueError), (-64, ValueError),
                                      (8.0, TypeError), ("64", TypeError), (True, TypeError)])
def test_points_per_mesh_is_validated(ppm, exc):
    with pytest.raises(exc, match="points_per_mesh"):
        rg.stiffness_table(PAIR, None, points_per_mesh=ppm)


def test_the_minimum_table_still_resolves_single_and_double_contact():
    t = np.asarray(rg.stiffness_table(PAIR, None, points_per_mesh=gear.MIN_POINTS_PER_MESH).values)
    eps = float(PAIR.contact_ratio)
    frac = np.arange(gear.MIN_POINTS_PER_MESH) / gear.MIN_POINTS_PER_MESH
    double = frac < eps - 1
    per = t[: gear.MIN_POINTS_PER_MESH]
    assert double.sum() >= 2 and (~double).sum() >= 2
    assert per[double].min() > per[~double].max()


# ---- Spall leaves ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(length=np.full(3, 4e-3), width=np.full(2, 4e-3), depth=4e-3), ValueError, r"length \(3,\), width \(2,\)"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, position=np.full(2, 0.055), tooth=0), None, None),
        (dict(length=np.full(3, 4e-3), width=4e-3, depth=4e-3, position=np.full(2, 0.055)), ValueError, "position"),
        (dict(length=np.full(3, 4e-3), width=4e-3, depth=4e-3, tooth=np.arange(2)), ValueError, "tooth"),
        (dict(length="4e-3", width=4e-3, depth=4e-3), TypeError, "length"),
        (dict(length=4e-3, width=4e-3, depth=b"x"), TypeError, "depth"),
        (dict(length=4e-3, width=[4e-3, None], depth=4e-3), TypeError, "width"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, position="pitch"), TypeError, "position"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, tooth="0"), TypeError, "tooth"),
        (dict(length=True, width=4e-3, depth=4e-3), TypeError, "length"),
        (dict(length=4e-3, width=float("nan"), depth=4e-3), ValueError, "width"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, position=float("nan")), ValueError, "position"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, on=1), TypeError, "on"),
    ],
)
def test_bad_spall_leaves_name_the_field(kwargs, exc, match):
    if exc is None:
        # A position batch without a size batch: the sizes are scalars, shapes (2,) vs ().
        with pytest.raises(ValueError, match="position"):
            rg.Spall(**kwargs)
        return
    with pytest.raises(exc, match=match):
        rg.Spall(**kwargs)


def test_default_spall_size_is_the_papers_4_mm():
    assert gear.DEFAULT_SPALL_SIZE == 4e-3


def test_entry_points_require_float64():
    with jax.enable_x64(False):
        for f in (lambda: rg.mesh_stiffness(PAIR, [0.1]), lambda: rg.stiffness_table(PAIR, None, 8)):
            with pytest.raises(RuntimeError, match="float64"):
                f()
