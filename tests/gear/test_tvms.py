"""TVMS by the potential energy method: published numbers, limits, independent methods, gradients."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate

import railgear_jax as rg
from railgear_jax.gear import mesh_state, tooth_compliance

PAIR = rg.GearPair()
Z1 = PAIR.pinion_teeth
MESH = 2 * math.pi / Z1  # one mesh period in pinion angle
# Two mesh periods from the entry of pinion tooth 0 cover every contact of that tooth.
THETA = jnp.linspace(0.0, 2 * MESH, 257)


@eqx.filter_jit
def stiffness(pair, spall):
    return rg.mesh_stiffness(pair, THETA, spall)


HEALTHY = stiffness(PAIR, None)


def mm(*v):
    return tuple(1e-3 * x for x in v)


def loss(spall, pair=PAIR):
    """Relative stiffness loss at each angle of THETA."""
    return np.asarray(1.0 - stiffness(pair, spall) / HEALTHY)


# ---- geometry ----------------------------------------------------------------------------
def test_contact_ratio_of_the_paper_pair():
    assert abs(float(rg.gear.contact_ratio(PAIR)) - 1.7308) < 5e-4


@pytest.mark.parametrize("z, below", [(22, True), (41, True), (42, False), (133, False)])
def test_root_circle_against_base_circle(z, below):
    # r_f < r_b  <=>  z (1 - cos 20 deg) < 2 * 1.25  <=>  z < 41.45
    pair = rg.GearPair(pinion_teeth=z, gear_teeth=133 if z < 133 else 150)
    assert bool(pair.pinion.root_below_base) is below
    assert below is (z * (1 - math.cos(math.radians(20))) < 2.5)


def test_mean_stiffness_against_iso_6336():
    # ISO 6336-1 method B, x = 0 (docs/design.md sec. 7), computed here from the standard.
    q = 0.04723 + 0.15551 / 22 + 0.25791 / 133
    c_b = 1 + 0.5 * (1.2 - 1.25)
    c_prime = (1 / q) * 0.8 * 1.0 * c_b
    c_gamma = c_prime * (0.75 * 1.7308 + 0.25)  # N/(mm um)
    iso = c_gamma * 70.0 * 1e6  # N/m for b = 70 mm
    assert iso == pytest.approx(1.50e9, rel=0.01)
    theta = jnp.linspace(0.0, MESH, 513)[:-1]
    mean = float(jnp.mean(rg.mesh_stiffness(PAIR, theta)))
    assert abs(mean / iso - 1) < 0.15


def test_double_and_single_contact_zones():
    eps = float(PAIR.contact_ratio)
    theta = jnp.linspace(0.0, MESH, 1001)[:-1]
    pairs = np.asarray(mesh_state(PAIR, theta).active.sum(axis=-1))
    double = np.asarray(theta) < (eps - 1) * MESH
    np.testing.assert_array_equal(pairs, np.where(double, 2, 1))
    start, end = PAIR.single_contact_zone()
    assert float(start) == pytest.approx((eps - 1) * MESH)
    k = np.asarray(rg.mesh_stiffness(PAIR, theta))
    # Two pairs in parallel are stiffer than one pair anywhere.
    assert k[double].min() > k[~double].max()


def test_bending_compliance_against_scipy_quad_of_the_paper_integrand():
    # The healthy eq. 29a written the paper's way, in phi, integrated adaptively: an
    # independent implementation of the same physics (gear: scenario II).
    g = PAIR.gear
    E, L = 206e9, 0.07
    a2 = float(g.half_base_angle)
    t_c = 0.38  # on the gear's active flank (roll 0.327..0.408)
    a1 = t_c - a2
    t5 = float(g.involute_start_roll)  # the root circle: phi5 = alpha2 - t5

    def integrand(phi):
        num = 3 * (1 + math.cos(a1) * ((a2 - phi) * math.sin(phi) - math.cos(phi))) ** 2 * (a2 - phi) * math.cos(phi)
        return num / (2 * E * L * (math.sin(phi) + (a2 - phi) * math.cos(phi)) ** 3)

    ref, _ = integrate.quad(integrand, -a1, a2 - t5, epsabs=0, epsrel=1e-13)
    cb, cs, ca, cf = tooth_compliance(PAIR, g, jnp.asarray(t_c))
    assert float(cb) == pytest.approx(ref, rel=1e-10)

    def shear(phi):
        return 1.2 * 1.3 * (a2 - phi) * math.cos(phi) * math.cos(a1) ** 2 / (E * L * (math.sin(phi) + (a2 - phi) * math.cos(phi)))

    ref_s, _ = integrate.quad(shear, -a1, a2 - t5, epsabs=0, epsrel=1e-13)
    assert float(cs) == pytest.approx(ref_s, rel=1e-10)


# ---- the spall: limits -------------------------------------------------------------------
def test_zero_length_spall_gives_the_healthy_stiffness():
    k = stiffness(PAIR, rg.Spall(0.0, *mm(4, 4)))
    np.testing.assert_allclose(np.asarray(k), np.asarray(HEALTHY), rtol=1e-12)


def test_hertz_term_scales_with_the_remaining_contact_length():
    # A spall so shallow that its section loss is negligible changes only the Hertzian
    # compliance, by the factor L / (L - a_s) while the contact is well inside it.
    a = 0.02
    theta = jnp.asarray([0.88 * MESH])  # single contact near the pitch point
    r_c = float(PAIR.contact_radius(mesh_state(PAIR, theta).s[0, 0], "pinion"))
    sp = rg.Spall(a, 4e-3, 1e-9, position=r_c)
    k_s = float(rg.mesh_stiffness(PAIR, theta, sp)[0])
    k_h = float(rg.mesh_stiffness(PAIR, theta)[0])
    c_h = 4 * (1 - 0.3**2) / (math.pi * 206e9 * 0.07)  # eq. 26, by hand
    assert 1 / k_s - 1 / k_h == pytest.approx(c_h * (0.07 / (0.07 - a) - 1), rel=1e-6)


def test_loss_grows_with_length_and_depth():
    by_length = [loss(rg.Spall(*mm(a, 4, 4))).max() for a in (4, 8, 12, 16, 20)]
    by_depth = [loss(rg.Spall(*mm(10, 4, c))).max() for c in (1, 2, 3, 4, 5)]
    assert np.all(np.diff(by_length) > 0) and by_length[0] > 0
    assert np.all(np.diff(by_depth) > 0) and by_depth[0] > 0


def test_width_widens_the_loss_but_hardly_deepens_it():
    losses = [loss(rg.Spall(*mm(10, b, 4))) for b in (2, 3, 4, 5, 6)]
    extent = [int((d > 1e-3).sum()) for d in losses]  # samples with more than 0.1 % loss
    assert np.all(np.diff(extent) > 0)
    peaks = np.array([d.max() for d in losses])
    by_length = np.array([loss(rg.Spall(*mm(a, 4, 4))).max() for a in (4, 20)])
    # Paper, Sec. 4.1: width changes the peak far less than length does.
    assert (peaks.max() - peaks.min()) < 0.25 * (by_length[1] - by_length[0])


def test_spall_only_where_its_tooth_is_in_contact():
    tooth = 3
    theta = jnp.linspace(0.0, 2 * math.pi, 22 * 32, endpoint=False)
    sp = rg.Spall(*mm(10, 4, 4), tooth=tooth)
    d = np.asarray(rg.mesh_stiffness(PAIR, theta) - rg.mesh_stiffness(PAIR, theta, sp))
    eps = float(PAIR.contact_ratio)
    inside = (np.asarray(theta) >= tooth * MESH) & (np.asarray(theta) < (tooth + eps) * MESH)
    # No effect outside (up to round-off: the spalled and healthy programs are compiled apart).
    assert np.all(np.abs(d[~inside]) <= 1e-14 * np.asarray(rg.mesh_stiffness(PAIR, theta))[~inside])
    assert d[inside].max() > 1e-3 * float(HEALTHY.max())


def test_gear_spall_repeats_once_per_gear_revolution():
    sp = rg.Spall(*mm(10, 4, 4), tooth=5, on="gear")
    table = rg.stiffness_table(PAIR, sp, points_per_mesh=16)
    assert table.period == pytest.approx(2 * math.pi * 133 / 22)
    healthy = np.tile(np.asarray(rg.stiffness_table(PAIR, None, points_per_mesh=16).values[:16]), 133)
    d = healthy - np.asarray(table.values)
    # (separately compiled programs agree to a few ulps: compare against 1e-9 of K)
    cycles = np.nonzero(d.reshape(133, 16).max(axis=1) > 1e-9 * healthy.max())[0]
    # Gear tooth 5 meets the pinion at mesh cycle 5 (cycle m meets gear tooth m mod 133).
    assert cycles.min() == 5 and cycles.max() <= 6


# ---- the table -----------------------------------------------------------------------------
def test_table_equals_the_direct_evaluation_and_is_periodic():
    sp = rg.Spall(*mm(12, 4, 4), tooth=21)
    table = rg.stiffness_table(PAIR, sp, points_per_mesh=32)
    direct = rg.mesh_stiffness(PAIR, table.angles, sp)
    np.testing.assert_allclose(np.asarray(table.values), np.asarray(direct), rtol=1e-13)
    x = jnp.asarray([0.123, 1.7, 4.0])
    np.testing.assert_allclose(np.asarray(table(x)), np.asarray(table(x + 3 * table.period)), rtol=1e-12)


# ---- JAX transformations ---------------------------------------------------------------
def test_gradients_against_central_differences():
    def mean_k(a, b, c, u):
        return jnp.mean(rg.mesh_stiffness(PAIR, THETA, rg.Spall(a, b, c, position=u)))

    x = tuple(jnp.asarray(v) for v in (10e-3, 4e-3, 4e-3, 0.0555))
    f = eqx.filter_jit(mean_k)
    grads = eqx.filter_jit(jax.grad(mean_k, argnums=(0, 1, 2, 3)))(*x)
    for i, g in enumerate(grads):
        h = 1e-6
        xp, xm = list(x), list(x)
        xp[i] += h
        xm[i] -= h
        fd = (f(*xp) - f(*xm)) / (2 * h)
        assert np.isfinite(float(g)) and float(g) != 0.0
        assert float(g) == pytest.approx(float(fd), rel=1e-4)


def test_vmap_over_64_spalls_equals_a_loop():
    rng = np.random.default_rng(0)
    lengths = rng.uniform(1e-3, 20e-3, 64)
    widths = rng.uniform(1e-3, 5e-3, 64)
    depths = rng.uniform(0.5e-3, 4e-3, 64)
    batch = rg.Spall(jnp.asarray(lengths), jnp.asarray(widths), jnp.asarray(depths))
    theta = THETA[::8]
    vm = jax.vmap(lambda s: rg.mesh_stiffness(PAIR, theta, s))(batch)
    f = eqx.filter_jit(lambda s: rg.mesh_stiffness(PAIR, theta, s))
    loop = np.stack([np.asarray(f(rg.Spall(lengths[i], widths[i], depths[i]))) for i in range(64)])
    np.testing.assert_allclose(np.asarray(vm), loop, rtol=1e-13)


def test_jit_and_vmap_over_gear_parameters():
    widths = jnp.asarray([0.05, 0.07, 0.09])
    k = jax.jit(jax.vmap(lambda w: jnp.mean(rg.mesh_stiffness(rg.GearPair(face_width=w), THETA[:128]))))(widths)
    # Every compliance is inversely proportional to the face width: K is proportional to L.
    np.testing.assert_allclose(np.asarray(k / widths), float(k[0] / widths[0]), rtol=1e-12)


# ---- errors ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(length=-1e-3, width=4e-3, depth=4e-3), "length"),
        (dict(length=4e-3, width=0.0, depth=4e-3), "width"),
        (dict(length=4e-3, width=4e-3, depth=-1.0), "depth"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, on="wheel"), "pinion' or 'gear"),
        (dict(length=4e-3, width=4e-3, depth=4e-3, tooth=-1), "tooth"),
    ],
)
def test_bad_spall_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rg.Spall(**kwargs)


@pytest.mark.parametrize(
    "spall, match",
    [
        (rg.Spall(0.07, 4e-3, 4e-3), "face width"),
        (rg.Spall(10e-3, 4e-3, 4e-3, tooth=22), "does not exist"),
        (rg.Spall(10e-3, 12e-3, 4e-3), "active flank"),
        (rg.Spall(10e-3, 2e-3, 4e-3, position=0.0595), "active flank"),
        (rg.Spall(10e-3, 2e-3, 6e-3, position=0.058), "too deep"),
        ([rg.Spall(5e-3, 4e-3, 1e-3), rg.Spall(5e-3, 4e-3, 1e-3, position=0.056)], "overlap"),
    ],
)
def test_spalls_that_do_not_fit(spall, match):
    with pytest.raises(ValueError, match=match):
        rg.mesh_stiffness(PAIR, THETA[:4], spall)


@pytest.mark.parametrize(
    "kwargs, match",
    [(dict(pinion_teeth=8), "pinion_teeth"), (dict(module=-1.0), "module"), (dict(pinion_teeth=14, pinion_bore_radius=0.01), "undercut")],
)
def test_bad_gear_pairs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rg.GearPair(**kwargs)


def test_spalled_stiffness_against_an_independent_scipy_quad_implementation():
    # benchmarks/quad_reference.py: scalar Python, adaptive quad with the spall's edges as
    # breakpoints, written from the equations without any of the package's code.
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).parents[2] / "benchmarks"))
    import quad_reference

    angles = np.linspace(0.02, 1.7, 13) * MESH
    for sizes in ((12.0, 4.0, 4.0), (20.0, 6.0, 5.0)):  # the second thins the tooth to 1.5 mm
        ref = np.array([quad_reference.mesh_stiffness_point(a, sizes) for a in angles])
        k = np.asarray(rg.mesh_stiffness(PAIR, angles, rg.Spall(*mm(*sizes))))
        np.testing.assert_allclose(k, ref, rtol=1e-9)
