"""Track irregularity: spectra (units, registry), sampled profiles (variance, PSD, keys),
the interpolant (slope = d elevation / ds), measured profiles and wheelset delays.

Independent references: the published formulas re-typed here in their original units,
scipy.integrate.quad for band integrals, scipy.signal.welch for the sample PSD, numpy FFTs
for the exact band-limited interpolant and its derivative.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.integrate
import scipy.signal

import railgear_jax  # noqa: F401  (float64)
from railgear_jax.track import (
    DEFAULT_TRACK,
    DEFAULT_WAVELENGTH_BAND,
    TRACK_SPECTRA,
    BandJoinedSpectrum,
    CallableSpectrum,
    FRASpectrum,
    TabulatedSpectrum,
    TrackProfile,
    as_spectrum,
    band_variance,
    sample_track,
    track_spectrum,
    wheelset_offsets,
)

TWO_PI = 2 * math.pi

# one small configuration shared by most tests, so _synthesise compiles once per spectrum
BAND = (0.5, 20.0)
LENGTH = 200.0
DX = 0.125


def quad_band(psd, band):
    """Band integral of a numpy-callable PSD by adaptive quadrature in log(Omega)."""
    u_lo, u_hi = math.log(TWO_PI / band[1]), math.log(TWO_PI / band[0])
    val, _ = scipy.integrate.quad(lambda u: float(psd(math.exp(u))) * math.exp(u), u_lo, u_hi, limit=400, epsrel=1e-10)
    return val


def spec_np(name):
    spec = track_spectrum(name)
    return lambda w: np.asarray(spec(jnp.asarray(w)))


@pytest.fixture(scope="module")
def fra6_profile():
    return sample_track("fra6", jax.random.key(3), LENGTH, dx=DX, wavelength_band=BAND)


# ---- registry and names -------------------------------------------------------------------


def test_registry_holds_the_published_spectra_and_they_are_positive():
    required = [f"fra{c}" for c in range(1, 7)] + ["german_low", "german_high", "china_mainline", "china_60kg_welded"]
    for name in required + ["none"]:
        assert name in TRACK_SPECTRA
    assert DEFAULT_TRACK in TRACK_SPECTRA and DEFAULT_TRACK != "none"
    omega = jnp.geomspace(TWO_PI / 100, TWO_PI / 0.1, 64)
    for name in required:
        s = np.asarray(track_spectrum(name)(omega))
        assert s.shape == omega.shape and np.all(np.isfinite(s)) and np.all(s > 0), name
    np.testing.assert_array_equal(np.asarray(track_spectrum("none")(omega)), 0.0)
    # FRA classes are ordered: class 6 is the smoothest track
    levels = [float(track_spectrum(f"fra{c}")(1.0)) for c in range(1, 7)]
    assert levels == sorted(levels, reverse=True)


def test_unknown_name_gives_a_clear_error():
    with pytest.raises(ValueError) as err:
        track_spectrum("shanghai_metro")
    msg = str(err.value)
    assert "'shanghai_metro'" in msg
    for name in TRACK_SPECTRA:
        assert repr(name) in msg
    with pytest.raises(ValueError, match="'fra7'"):
        sample_track("fra7", jax.random.key(0), LENGTH, dx=DX, wavelength_band=BAND)
    with pytest.raises(ValueError, match="class"):
        FRASpectrum.from_class(7)
    assert track_spectrum(" FRA6 ") is TRACK_SPECTRA["fra6"]
    with pytest.raises(TypeError):
        as_spectrum(3.0)


# ---- unit conversions, checked by hand in the published units -----------------------------


def test_fra_spectrum_equals_the_published_formula_in_cm():
    # by hand, class 6 at Omega = 1 rad/m, in the published units (cm^2/(rad/m)):
    # 0.25 * 0.0339 * 0.8245^2 / (1 * (1 + 0.8245^2)) = 3.42976e-3 cm^2/(rad/m) = 3.42976e-7 m^2/(rad/m)
    assert float(track_spectrum("fra6")(1.0)) == pytest.approx(3.42976e-7, rel=1e-5)
    av_cm2 = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}
    omega = np.array([0.05, 0.3, 1.0, 2.5, 10.0])
    for c, av in av_cm2.items():
        s_cm2 = 0.25 * av * 0.8245**2 / (omega**2 * (omega**2 + 0.8245**2))
        np.testing.assert_allclose(np.asarray(track_spectrum(f"fra{c}")(omega)), s_cm2 * 1e-4, rtol=1e-13)


def test_german_spectrum_equals_the_published_formula():
    # by hand, low disturbance at Omega = 1 rad/m: 4.032e-7 0.8246^2 / ((1 + 0.0206^2)(1 + 0.8246^2))
    assert float(track_spectrum("german_low")(1.0)) == pytest.approx(1.631258e-7, rel=1e-6)
    omega = np.array([0.01, 0.2, 1.0, 7.0])
    for name, av in [("german_low", 4.032e-7), ("german_high", 1.080e-6)]:
        ref = av * 0.8246**2 / ((omega**2 + 0.0206**2) * (omega**2 + 0.8246**2))
        np.testing.assert_allclose(np.asarray(track_spectrum(name)(omega)), ref, rtol=1e-13)


def test_chinese_fits_convert_from_mm2_per_cycle_per_metre():
    # by hand, main line at f = 0.1 1/m: 1.1029 (0.01 - 0.14709 + 0.5941)
    #   / (1e-4 + 0.848e-3 + 0.038016 - 0.025 + 0.0112) = 20.03006 mm^2/(1/m),
    # i.e. 20.03006e-6 / (2 pi) = 3.187882e-6 m^2/(rad/m) at Omega = 2 pi 0.1
    assert float(track_spectrum("china_mainline")(TWO_PI * 0.1)) == pytest.approx(3.187882e-6, rel=1e-6)
    # short-wave fit at f = 2 1/m: 0.036 * 2^-3.15 = 4.055627e-3 mm^2/(1/m) -> 6.454731e-10 m^2/(rad/m)
    assert float(track_spectrum("china_60kg_welded")(TWO_PI * 2.0)) == pytest.approx(6.454731e-10, rel=1e-6)

    # the Jacobian: the variance is the same whether integrated in f (published units) or Omega
    def s_f_mm2(f):
        return 1.1029 * (f * f - 1.4709 * f + 0.5941) / (f**4 + 0.8480 * f**3 + 3.8016 * f**2 - 0.25 * f + 0.0112)

    f_var_mm2, _ = scipy.integrate.quad(s_f_mm2, 1 / 50, 1 / 2, limit=200)
    assert float(band_variance("china_mainline", (2.0, 50.0))) == pytest.approx(f_var_mm2 * 1e-6, rel=1e-9)
    g_var_mm2, _ = scipy.integrate.quad(lambda f: 0.036 * f**-3.15, 1.0, 10.0)
    assert float(band_variance("china_60kg_welded", (0.1, 1.0))) == pytest.approx(g_var_mm2 * 1e-6, rel=1e-9)


@pytest.mark.parametrize("name", ["fra1", "fra6", "german_high", "china_mainline"])
def test_band_variance_matches_adaptive_quadrature(name):
    for band in [DEFAULT_WAVELENGTH_BAND, (3.0, 25.0)]:
        assert float(band_variance(name, band)) == pytest.approx(quad_band(spec_np(name), band), rel=1e-8)


def test_default_stand_in_has_urban_track_rms():
    # the documented rationale: FRA 6 over EN 13848 D1 (3-25 m) has rms about 1.4 mm; closed form
    # of the integral of k A Wc^2 / (W^2 (W^2 + Wc^2)) = k A [1/W - atan(W/Wc)/Wc] between limits
    kav, wc = 0.25 * 0.0339e-4, 0.8245
    w1, w2 = TWO_PI / 25, TWO_PI / 3
    var = kav * ((1 / w1 - 1 / w2) - (math.atan(w2 / wc) - math.atan(w1 / wc)) / wc)
    assert float(band_variance(DEFAULT_TRACK, (3.0, 25.0))) == pytest.approx(var, rel=1e-9)
    assert 1.3e-3 < math.sqrt(var) < 1.5e-3


# ---- sampled profiles ---------------------------------------------------------------------


@pytest.mark.parametrize("name", ["fra6", "german_low", "china_mainline"])
def test_sample_variance_equals_band_integral_for_every_key(name):
    target = quad_band(spec_np(name), BAND)
    for seed in range(3):
        p = sample_track(name, jax.random.key(seed), LENGTH, dx=DX, wavelength_band=BAND)
        z = np.asarray(p.values)
        assert abs(z.mean()) < 1e-12 * math.sqrt(target)
        assert np.var(z) == pytest.approx(target, rel=1e-7)


def test_short_wave_sample_variance():
    band = (0.05, 1.0)
    target = quad_band(spec_np("china_60kg_welded"), band)
    p = sample_track("china_60kg_welded", jax.random.key(0), 20.0, wavelength_band=band)
    assert p.dx == pytest.approx(0.05 / 4)
    assert np.var(np.asarray(p.values)) == pytest.approx(target, rel=1e-7)


def test_gaussian_amplitudes_match_the_variance_on_average_over_keys():
    keys = jax.random.split(jax.random.key(11), 256)
    values = jax.vmap(
        lambda k: sample_track("fra6", k, LENGTH, dx=DX, wavelength_band=BAND, random_amplitudes=True).values
    )(keys)
    var = np.var(np.asarray(values), axis=1)
    target = quad_band(spec_np("fra6"), BAND)
    # each sample scatters (Rayleigh amplitudes), the mean over 256 keys is within 5 %
    assert np.std(var) / target > 0.05
    assert np.mean(var) == pytest.approx(target, rel=0.05)


def test_welch_periodogram_follows_the_psd():
    band, length, dx = (0.5, 50.0), 2000.0, 0.05
    keys = jax.random.split(jax.random.key(5), 4)
    for name in ["fra6", "china_mainline"]:
        values = jax.vmap(lambda k: sample_track(name, k, length, dx=dx, wavelength_band=band).values)(keys)
        f, pxx = scipy.signal.welch(np.asarray(values), fs=1 / dx, nperseg=4000, axis=-1)
        pxx = pxx.mean(axis=0)
        omega, s_est = TWO_PI * f, pxx / TWO_PI  # per cycle/m -> per rad/m, one-sided both
        # compare away from the band edges, where the Hann window's resolution (0.03 rad/m)
        # smears the sharp cut of the band
        sel = (omega > 2 * TWO_PI / band[1]) & (omega < 0.7 * TWO_PI / band[0])
        log_ratio = np.log10(s_est[sel] / np.asarray(track_spectrum(name)(omega[sel])))
        assert abs(np.mean(log_ratio)) < 0.02, name  # no bias: within 5 % (a 2 or 2 pi slip reads 0.3 / 0.8)
        assert np.max(np.abs(log_ratio)) < 0.15, name  # every bin within a factor 1.4


def test_same_key_same_profile_different_key_different(fra6_profile):
    again = sample_track("fra6", jax.random.key(3), LENGTH, dx=DX, wavelength_band=BAND)
    np.testing.assert_array_equal(np.asarray(again.values), np.asarray(fra6_profile.values))
    np.testing.assert_array_equal(np.asarray(again.slopes), np.asarray(fra6_profile.slopes))
    other = sample_track("fra6", jax.random.key(4), LENGTH, dx=DX, wavelength_band=BAND)
    rms = np.std(np.asarray(fra6_profile.values))
    assert np.max(np.abs(np.asarray(other.values) - np.asarray(fra6_profile.values))) > 0.5 * rms
    # vmapped generation gives the same profiles as one at a time
    batch = jax.vmap(lambda k: sample_track("fra6", k, LENGTH, dx=DX, wavelength_band=BAND).values)(
        jnp.stack([jax.random.key(3), jax.random.key(4)])
    )
    np.testing.assert_allclose(np.asarray(batch[1]), np.asarray(other.values), rtol=0, atol=1e-15)


def test_none_is_a_smooth_track():
    p = sample_track("none", jax.random.key(0), LENGTH, dx=DX, wavelength_band=BAND)
    assert p.n == 1600 and p.periodic
    s = jnp.linspace(-50.0, 300.0, 11)
    np.testing.assert_array_equal(np.asarray(p.elevation(s)), 0.0)
    np.testing.assert_array_equal(np.asarray(p.slope(s)), 0.0)
    np.testing.assert_array_equal(np.asarray(TrackProfile.flat(10.0, dx=0.5).values), 0.0)


def test_bad_sampling_arguments_are_rejected():
    key = jax.random.key(0)
    with pytest.raises(ValueError, match="wavelength_band"):
        sample_track("fra6", key, LENGTH, wavelength_band=(20.0, 0.5))
    with pytest.raises(ValueError, match="longest wavelength"):
        sample_track("fra6", key, 10.0, wavelength_band=BAND)
    with pytest.raises(ValueError, match="dx"):
        sample_track("fra6", key, LENGTH, dx=0.3, wavelength_band=BAND)


# ---- user spectra -------------------------------------------------------------------------


def test_callable_psd_is_sampled_with_its_integral():
    def psd(w):
        return 2e-7 / (w**2 + 1.0)

    p = sample_track(psd, jax.random.key(1), LENGTH, dx=DX, wavelength_band=BAND)
    lo, hi = TWO_PI / BAND[1], TWO_PI / BAND[0]
    exact = 2e-7 * (math.atan(hi) - math.atan(lo))
    assert np.var(np.asarray(p.values)) == pytest.approx(exact, rel=1e-9)
    assert isinstance(as_spectrum(psd), CallableSpectrum)


def test_table_psd_is_interpolated_log_log():
    # a power law is a straight line in log-log: interpolation and extrapolation are exact
    omega = np.array([0.5, 2.0, 8.0])
    table = TabulatedSpectrum(omega, 3e-8 * omega**-3)
    w = np.array([0.1, 0.7, 1.3, 5.0, 30.0])
    np.testing.assert_allclose(np.asarray(table(w)), 3e-8 * w**-3, rtol=1e-12)
    assert table.valid_wavelengths == pytest.approx((TWO_PI / 8.0, TWO_PI / 0.5))
    # a finely tabulated FRA 6 reproduces the formula between the table points
    w_tab = np.geomspace(0.05, 50.0, 200)
    tab = as_spectrum((w_tab, np.asarray(track_spectrum("fra6")(w_tab))))
    w_mid = np.sqrt(w_tab[1:] * w_tab[:-1])
    np.testing.assert_allclose(np.asarray(tab(w_mid)), np.asarray(track_spectrum("fra6")(w_mid)), rtol=2e-3)
    assert float(band_variance(tab, BAND)) == pytest.approx(float(band_variance("fra6", BAND)), rel=1e-3)
    p = sample_track(tab, jax.random.key(2), LENGTH, dx=DX, wavelength_band=BAND)
    # (both quadratures straddle the table's log-log kinks, so they agree to ~1e-6, not 1e-12)
    assert np.var(np.asarray(p.values)) == pytest.approx(float(band_variance(tab, BAND)), rel=1e-5)
    with pytest.raises(ValueError, match="positive"):
        TabulatedSpectrum(omega, np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="increasing"):
        TabulatedSpectrum(omega[::-1], omega)


def test_band_joined_spectrum_switches_at_the_join():
    joined = BandJoinedSpectrum(track_spectrum("fra5"), track_spectrum("china_60kg_welded"), 1.0)
    w_long, w_short = np.array([0.5, 6.0]), np.array([6.5, 60.0])
    np.testing.assert_allclose(np.asarray(joined(w_long)), np.asarray(track_spectrum("fra5")(w_long)), rtol=1e-14)
    np.testing.assert_allclose(
        np.asarray(joined(w_short)), np.asarray(track_spectrum("china_60kg_welded")(w_short)), rtol=1e-14
    )
    band = (0.1, 20.0)
    split = float(band_variance("fra5", (1.0, 20.0))) + float(band_variance("china_60kg_welded", (0.1, 1.0)))
    assert float(band_variance(joined, band, panels=512)) == pytest.approx(split, rel=1e-4)


# ---- the interpolant ----------------------------------------------------------------------


def test_grad_of_elevation_equals_slope(fra6_profile):
    s = jnp.asarray(np.random.default_rng(0).uniform(-30.0, 260.0, 64))
    grad = jax.vmap(jax.grad(fra6_profile.elevation))(s)
    np.testing.assert_allclose(np.asarray(grad), np.asarray(fra6_profile.slope(s)), rtol=1e-12, atol=1e-18)
    # and slope is a true derivative: central differences of the elevation
    h = 1e-5
    fd = (fra6_profile.elevation(s + h) - fra6_profile.elevation(s - h)) / (2 * h)
    scale = np.std(np.asarray(fra6_profile.slopes))
    np.testing.assert_allclose(np.asarray(fd), np.asarray(fra6_profile.slope(s)), rtol=0, atol=1e-6 * scale)


def test_nodes_hold_the_exact_band_limited_profile(fra6_profile):
    p = fra6_profile
    z = np.asarray(p.values)
    np.testing.assert_allclose(np.asarray(p.elevation(jnp.asarray(p.distances))), z, rtol=0, atol=1e-17)
    np.testing.assert_array_equal(np.asarray(p(jnp.asarray(p.distances))), np.asarray(p.elevation(p.distances)))
    # node slopes are the exact derivative of the (band-limited, periodic) sample: numpy spectral derivative
    coef = np.fft.rfft(z)
    omega_k = TWO_PI * np.fft.rfftfreq(p.n, p.dx)
    slope_ref = np.fft.irfft(coef * 1j * omega_k, p.n)
    np.testing.assert_allclose(np.asarray(p.slopes), slope_ref, rtol=0, atol=1e-9 * np.std(slope_ref))
    # between nodes the Hermite interpolant follows the exact Fourier series closely
    s = np.random.default_rng(1).uniform(0.0, p.length, 200)
    exact = (coef[None, :] * np.exp(1j * omega_k[None, :] * s[:, None])).real @ np.where(
        np.arange(omega_k.size) == 0, 1.0, 2.0
    ) / p.n
    err = np.asarray(p.elevation(jnp.asarray(s))) - exact
    assert np.sqrt(np.mean(err**2)) < 3e-4 * np.std(z)


def test_sampled_profile_repeats_with_its_period(fra6_profile):
    p = fra6_profile
    assert p.periodic and p.length == pytest.approx(LENGTH)
    s = jnp.linspace(0.0, 37.0, 23)
    np.testing.assert_allclose(np.asarray(p.elevation(s + p.length)), np.asarray(p.elevation(s)), atol=1e-15)
    np.testing.assert_allclose(np.asarray(p.elevation(s - 2 * p.length)), np.asarray(p.elevation(s)), atol=1e-15)
    # jit (with the profile as a traced argument) and vmap give the same numbers as eager evaluation
    jitted = jax.jit(lambda prof, x: prof.elevation(x))(p, s)
    np.testing.assert_allclose(np.asarray(jitted), np.asarray(p.elevation(s)), atol=1e-18)
    np.testing.assert_allclose(np.asarray(jax.vmap(p.slope)(s)), np.asarray(p.slope(s)), atol=1e-18)


def test_under_wheelsets_is_the_delayed_profile(fra6_profile):
    p = fra6_profile
    off = wheelset_offsets(1.1, 6.3)
    np.testing.assert_allclose(off, [-7.4, -5.2, 5.2, 7.4])
    np.testing.assert_allclose(wheelset_offsets(1.1, 6.3, reference="leading"), [0.0, 2.2, 12.6, 14.8])
    # jitted once each: eager evaluation would compile every primitive for every new shape
    under = jax.jit(lambda x: p.under_wheelsets(x, off))
    under_slope = jax.jit(lambda x: p.slopes_under_wheelsets(x, off))
    elev, slope = jax.jit(p.elevation.__call__), jax.jit(p.slope.__call__)
    s = jnp.linspace(10.0, 60.0, 5)
    z, dz = under(s), under_slope(s)
    assert z.shape == dz.shape == (5, 4)
    shifted = s[:, None] - jnp.asarray(off)[None, :]
    np.testing.assert_array_equal(np.asarray(z), np.asarray(elev(shifted)))
    np.testing.assert_array_equal(np.asarray(dz), np.asarray(slope(shifted)))
    # wheelset i meets now what wheelset 0 met (off[i] - off[0]) m of travel earlier
    for i in range(1, 4):
        earlier = under(s - (off[i] - off[0]))[:, 0]
        np.testing.assert_allclose(np.asarray(z[:, i]), np.asarray(earlier), atol=1e-16)
    assert p.under_wheelsets(12.0, off).shape == (4,)
    with pytest.raises(ValueError, match="offsets"):
        p.under_wheelsets(s, np.zeros((2, 2)))


# ---- measured profiles --------------------------------------------------------------------


def test_file_round_trip(tmp_path, fra6_profile):
    path = tmp_path / "profile.csv"
    fra6_profile.to_file(path)
    assert path.read_text().splitlines()[0] == "distance_m,elevation_m"
    back = TrackProfile.from_file(path)
    assert not back.periodic and back.start == 0.0 and back.dx == pytest.approx(DX, rel=1e-12)
    assert back.n == fra6_profile.n
    np.testing.assert_array_equal(np.asarray(back.values), np.asarray(fra6_profile.values))
    # a read profile has central-difference node slopes: on the interior their error against
    # the exact spectral slopes is the Fourier multiplier i (Omega - sin(Omega dx) / dx)
    z = np.asarray(fra6_profile.values)
    omega_k = TWO_PI * np.fft.rfftfreq(z.size, DX)
    predicted = np.fft.irfft(np.fft.rfft(z) * 1j * (np.sin(omega_k * DX) / DX - omega_k), z.size)
    err = np.asarray(back.slopes) - np.asarray(fra6_profile.slopes)
    np.testing.assert_allclose(err[1:-1], predicted[1:-1], rtol=0, atol=1e-9 * np.std(predicted))
    assert np.std(predicted) < 0.1 * np.std(np.asarray(fra6_profile.slopes))


def test_file_formats_and_resampling(tmp_path):
    path = tmp_path / "measured.txt"
    path.write_text(
        "# measured profile, SI\n"
        "distance elevation\n"
        "10.0; 0.0010\n"
        "\n"
        "10.3\t0.0013   # a comment\n"
        "10.5  0.0015\n"
        "11.5,0.0025\n"
        "12.0 0.0030\n"
    )
    p = TrackProfile.from_file(path, dx=0.25)
    # elevation = 1e-3 (s - 9): linear resampling of a straight line is exact
    np.testing.assert_allclose(p.distances, [10.0, 10.25, 10.5, 10.75, 11.0, 11.25, 11.5, 11.75, 12.0])
    np.testing.assert_allclose(np.asarray(p.values), 1e-3 * (p.distances - 9.0), atol=1e-15)
    np.testing.assert_allclose(np.asarray(p.slopes), 1e-3, atol=1e-12)
    # beyond the record the elevation is held and the slope (and its gradient) is zero
    out = jnp.array([5.0, 20.0])
    np.testing.assert_allclose(np.asarray(p.elevation(out)), [1e-3, 3e-3], atol=1e-15)
    np.testing.assert_array_equal(np.asarray(p.slope(out)), 0.0)
    np.testing.assert_array_equal(np.asarray(jax.vmap(jax.grad(p.elevation))(out)), 0.0)
    # default dx: the median spacing of the samples
    assert TrackProfile.from_file(path).dx == pytest.approx(0.4)  # median of 0.3, 0.2, 1.0, 0.5


@pytest.mark.parametrize(
    "text, match",
    [
        ("d,z\n0,0\n1,0.001\n0.5,0.002\n2,0\n", "strictly increasing"),
        ("d,z\n0,0\n1,0.001\n1,0.002\n2,0\n", "strictly increasing"),
        ("0,0\n1,0.001\n", "at least 3"),
        ("d,z\n0,0\n1,nan\n2,0\n3,0\n", r":3: non-finite"),
        ("0,0,1\n1,0.001,1\n2,0,1\n", "two columns"),
        ("0,0\n1,0.001\nend of data\n2,0\n", r":3: expected two numbers"),
    ],
)
def test_bad_files_give_clear_errors(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        TrackProfile.from_file(path)


def test_bad_samples_give_clear_errors():
    with pytest.raises(ValueError, match="non-finite"):
        TrackProfile.from_samples([0.0, 1.0, 2.0], [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="same length"):
        TrackProfile.from_samples([0.0, 1.0, 2.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="dx"):
        TrackProfile.from_samples([0.0, 1.0, 2.0], [0.0, 0.0, 0.0], dx=-1.0)


def test_profile_is_differentiable_in_the_roughness_level():
    # var is proportional to A_v, so d var / d A_v = var / A_v: gradients flow through sampling
    key = jax.random.key(8)

    def var(a_v):
        p = sample_track(FRASpectrum(a_v=a_v), key, LENGTH, dx=DX, wavelength_band=BAND)
        return jnp.var(p.values)

    a_v = jnp.asarray(0.0339e-4)
    assert float(jax.grad(var)(a_v)) == pytest.approx(float(var(a_v)) / float(a_v), rel=1e-9)
