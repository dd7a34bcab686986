"""Indicators against closed forms, scipy.stats and numpy references; FM0/FM4/NA4 on a
synthetic gear signal; gradients against central differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats

from railgear_jax.signal import (
    Windows,
    crest_factor,
    difference_signal,
    fm0,
    fm4,
    kurtosis,
    last_seconds,
    na4,
    paper_indicators,
    peak_to_peak,
    relative_change,
    residual_signal,
    rms,
    skewness,
    sliding_windows,
    variance,
)
from railgear_jax.signal import MeshComponents

# ---- closed forms ------------------------------------------------------------------------


def test_sine_closed_forms():
    """A sin over whole periods, sampled at its peaks: RMS A/sqrt2, variance A^2/2,
    kurtosis 3/2, crest factor sqrt2, peak-to-peak 2A, skewness 0."""
    a = 3.0
    t = np.arange(4000) / 4000.0
    x = a * np.sin(2 * np.pi * 10 * t + 0.25)  # 400 samples per period
    x = np.stack([x, a * np.sin(2 * np.pi * 10 * t)])
    np.testing.assert_allclose(np.asarray(rms(x)), a / np.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(variance(x)), a**2 / 2, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(kurtosis(x)), 1.5, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(skewness(x)), 0.0, atol=1e-12)
    # sampled exactly at the peak only in the second row (phase 0, 400 samples per period)
    assert float(crest_factor(x[1])) == pytest.approx(np.sqrt(2), rel=1e-12)
    assert float(peak_to_peak(x[1])) == pytest.approx(2 * a, rel=1e-12)
    assert float(crest_factor(x[0])) == pytest.approx(np.sqrt(2), rel=1e-4)


def test_square_wave_and_offset():
    """A square wave of +-1: kurtosis 1, crest factor 1; an offset enters RMS, not variance."""
    x = np.tile([1.0, -1.0], 500)
    assert float(kurtosis(x)) == pytest.approx(1.0, rel=1e-12)
    assert float(crest_factor(x)) == pytest.approx(1.0, rel=1e-12)
    y = x + 2.0
    assert float(rms(y)) == pytest.approx(np.sqrt(5.0), rel=1e-12)
    assert float(variance(y)) == pytest.approx(1.0, rel=1e-12)


def test_gaussian_large_sample_limit():
    """Kurtosis -> 3, skewness -> 0, variance -> sigma^2 (standard errors sqrt(24/n), sqrt(6/n))."""
    x = 2.0 * np.random.default_rng(0).standard_normal(400_000)
    assert float(kurtosis(x)) == pytest.approx(3.0, abs=0.04)
    assert float(skewness(x)) == pytest.approx(0.0, abs=0.02)
    assert float(variance(x)) == pytest.approx(4.0, rel=0.01)


def test_moments_match_scipy_stats_batched():
    x = np.random.default_rng(1).gamma(2.0, size=(3, 4, 500))
    np.testing.assert_allclose(np.asarray(kurtosis(x)), scipy.stats.kurtosis(x, axis=-1, fisher=False, bias=True), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(skewness(x)), scipy.stats.skew(x, axis=-1, bias=True), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(variance(x)), np.var(x, axis=-1), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(rms(x)), np.sqrt(np.mean(x**2, axis=-1)), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(crest_factor(x)), np.max(np.abs(x), -1) / np.sqrt(np.mean(x**2, -1)), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(peak_to_peak(x)), np.ptp(x, axis=-1), rtol=1e-12)
    ind = paper_indicators(x)
    assert set(ind) == {"rms", "kurtosis", "crest_factor", "variance"}
    assert all(v.shape == (3, 4) for v in ind.values())


def test_relative_change_eq30():
    y = jnp.array([[2.0, 4.0], [3.0, 2.0], [1.0, 5.0]])
    np.testing.assert_allclose(np.asarray(relative_change(y)), [[0, 0], [50, -50], [-50, 25]])
    np.testing.assert_allclose(np.asarray(relative_change(y, axis=1)), [[0, 100], [0, -100 / 3], [0, 400]])
    np.testing.assert_allclose(np.asarray(relative_change(y, y[1:2])), [[-100 / 3, 100], [0, 0], [-200 / 3, 150]])


# ---- windows -----------------------------------------------------------------------------


def _numpy_windows(x, length, hop, from_end):
    n = x.shape[-1]
    starts = list(range(0, n - length + 1, hop))
    shift = (n - length - starts[-1]) if from_end else 0
    return np.stack([x[..., s + shift : s + shift + length] for s in starts], axis=-2)


@pytest.mark.parametrize("hop_s, from_end", [(0.2, False), (0.2, True), (None, False), (None, True)])
def test_windows_against_numpy(hop_s, from_end):
    fs = 100.0
    x = np.random.default_rng(2).standard_normal((2, 3, 1003))
    w = Windows.from_seconds(fs, 0.5, hop_s, from_end)
    hop = 50 if hop_s is None else 20
    assert (w.length, w.hop) == (50, hop)
    ref = _numpy_windows(x, 50, hop, from_end)
    got = np.asarray(sliding_windows(x, fs, 0.5, hop_s, from_end))
    np.testing.assert_array_equal(got, ref)
    assert w.count(1003) == ref.shape[-2]
    np.testing.assert_allclose(w.centre_times(1003, fs), (w.starts(1003) + 24.5) / fs)


def test_paper_windows_every_2s_and_last_2s():
    fs = 500.0
    x = np.random.default_rng(3).standard_normal((2, 5100))  # 10.2 s
    every = Windows.from_seconds(fs, 2.0)
    assert every(x).shape == (2, 5, 1000)
    np.testing.assert_array_equal(np.asarray(every(x)[:, 1]), x[:, 1000:2000])
    last = last_seconds(x, fs, 2.0)
    np.testing.assert_array_equal(np.asarray(last), x[:, -1000:])
    aligned = Windows.from_seconds(fs, 2.0, from_end=True)(x)
    np.testing.assert_array_equal(np.asarray(aligned[:, -1]), np.asarray(last))
    # indicators over windows: one value per case and window, equal to the direct ones
    cf = crest_factor(every(x))
    assert cf.shape == (2, 5)
    assert float(cf[1, 3]) == pytest.approx(float(crest_factor(x[1, 3000:4000])), rel=1e-14)


def test_windows_reject_too_short_records():
    with pytest.raises(ValueError):
        Windows(length=100, hop=10)(np.zeros(99))
    with pytest.raises(ValueError):
        last_seconds(np.zeros(10), 100.0, 0.2)


# ---- gear-diagnosis parameters on a synthetic gear signal (order domain) -----------------

SPR, NREV, Z = 256, 16, 22  # samples per revolution, revolutions, pinion teeth
THETA = 2 * np.pi * np.arange(SPR * NREV) / SPR
COMP = MeshComponents.from_teeth(Z, n_harmonics=3, n_sidebands=1, n_shaft_harmonics=3)


def _regular(theta):
    """Mesh harmonics, first sidebands, shaft orders 1-2 (all on bins: whole revolutions)."""
    mesh = 1.0 * np.cos(Z * theta + 0.3) + 0.5 * np.cos(2 * Z * theta + 1.1) + 0.2 * np.cos(3 * Z * theta)
    sidebands = 0.1 * (np.cos((Z - 1) * theta) + np.cos((Z + 1) * theta)) + 0.05 * np.cos((2 * Z + 1) * theta + 0.2)
    shaft = 0.3 * np.cos(theta + 0.5) + 0.1 * np.cos(2 * theta)
    return mesh, sidebands, shaft


def _impulses(theta, amplitude):
    """A decaying ring once per revolution, at 1.3 rad: a spalled tooth entering mesh."""
    phase = np.mod(theta - 1.3, 2 * np.pi)
    return amplitude * np.exp(-phase / 0.05) * np.sin(phase * 2 * np.pi / 0.1)


def _gear_signals():
    mesh, sidebands, shaft = _regular(THETA)
    noise = 0.05 * np.random.default_rng(4).standard_normal(THETA.size)
    healthy = mesh + sidebands + shaft + noise
    return healthy, healthy + _impulses(THETA, 1.0)


HEALTHY, FAULTY = _gear_signals()
_fm4 = jax.jit(fm4)
_fm0 = jax.jit(fm0)


def test_difference_and_residual_signals_remove_exactly_the_regular_components():
    mesh, sidebands, shaft = _regular(THETA)
    d = np.asarray(difference_signal(mesh + sidebands + shaft, SPR, COMP))
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    r = np.asarray(residual_signal(mesh + sidebands + shaft, SPR, COMP))
    np.testing.assert_allclose(r, sidebands, atol=1e-12)
    # An off-component order (5) passes both untouched.
    other = np.cos(5 * THETA)
    np.testing.assert_allclose(np.asarray(difference_signal(other, SPR, COMP)), other, atol=1e-12)


def test_fm4_healthy_about_3_and_raised_by_an_impulse():
    healthy, faulty = float(_fm4(HEALTHY, SPR, COMP)), float(_fm4(FAULTY, SPR, COMP))
    assert healthy == pytest.approx(3.0, abs=0.3)  # Gaussian noise; s.e. sqrt(24/4096) = 0.08
    assert faulty > 10.0
    # The raw signal is dominated by the mesh tones: its kurtosis (about 2.5) barely moves.
    assert float(kurtosis(FAULTY)) / float(kurtosis(HEALTHY)) < 1.05


def test_fm0_closed_form_and_impulse():
    """Mesh harmonics only: FM0 = PP / (1 + 0.5 + 0.2), PP from the samples."""
    mesh, _, _ = _regular(THETA)
    got = float(_fm0(mesh, SPR, COMP))
    assert got == pytest.approx(np.ptp(mesh) / 1.7, rel=1e-12)
    assert float(_fm0(FAULTY, SPR, COMP)) > float(_fm0(HEALTHY, SPR, COMP))


def test_na4_closed_form_for_scaled_records():
    """Records r_j = c_j r_0: NA4_j = kurt(res(r_0)) c_j^4 / (mean_{i<=j} c_i^2)^2."""
    c = np.array([1.0, 1.0, 1.5, 2.0, 0.5])
    records = c[:, None] * FAULTY[None, :]
    got = np.asarray(na4(records, SPR, COMP))
    k0 = float(kurtosis(residual_signal(FAULTY, SPR, COMP)))
    expected = k0 * c**4 / (np.cumsum(c**2) / np.arange(1, 6)) ** 2
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_na4_stationary_healthy_run_about_3_and_grows_with_damage():
    """Without sidebands the healthy residual is the Gaussian noise (NA4 keeps sidebands,
    which would make it sub-Gaussian)."""
    rng = np.random.default_rng(5)
    mesh, _, shaft = _regular(THETA)
    regular = mesh + shaft
    amplitudes = np.array([0.0, 0.0, 0.0, 0.0, 0.3, 0.6])
    records = np.stack([regular + 0.05 * rng.standard_normal(THETA.size) + _impulses(THETA, a) for a in amplitudes])
    got = np.asarray(jax.jit(na4)(records, SPR, COMP))
    np.testing.assert_allclose(got[:4], 3.0, atol=0.35)
    assert 3.5 < got[4] < got[5] and got[5] > 10.0
    # The run-averaged variance lags the growing damage, so NA4 exceeds the record's own
    # normalised kurtosis (here FM4's, since the records carry no sidebands).
    own = np.asarray(fm4(records, SPR, COMP))
    assert got[5] > 1.3 * own[5]
    # Batched over cases: the same as one run at a time.
    both = np.asarray(na4(np.stack([records, records[::-1]]), SPR, COMP))
    np.testing.assert_allclose(both[0], got, rtol=1e-12)


def test_per_case_components_vmap_and_broadcast_agree():
    """Mesh frequencies per case (Hz): leaves of shape (cases,), vmap, and a loop agree."""
    fs, n = 2048.0, 2048
    t = np.arange(n) / fs
    shaft = np.array([10.0, 12.0])
    x = np.stack([np.cos(2 * np.pi * Z * f * t) + 0.2 * np.cos(2 * np.pi * (Z * f + f) * t) for f in shaft])
    x = x + 0.05 * np.random.default_rng(6).standard_normal(x.shape)
    x[:, 100] += 2.0
    comps = MeshComponents.from_teeth(Z, shaft=shaft, n_harmonics=2)
    batched = np.asarray(fm4(x, fs, comps))
    mapped = np.asarray(jax.vmap(lambda xi, ci: fm4(xi, fs, ci))(x, comps))
    looped = [float(fm4(x[i], fs, MeshComponents.from_teeth(Z, shaft=shaft[i], n_harmonics=2))) for i in range(2)]
    np.testing.assert_allclose(batched, looped, rtol=1e-12)
    np.testing.assert_allclose(mapped, looped, rtol=1e-12)


# ---- gradients ---------------------------------------------------------------------------

_X = np.random.default_rng(7).standard_normal((2, 256)) + 0.2
_V = np.random.default_rng(8).standard_normal((2, 256))
_SMALL = MeshComponents.from_teeth(22, n_harmonics=3)  # on 1-revolution records of 256 samples

_GRAD_CASES = {
    "rms": rms,
    "variance": variance,
    "peak_to_peak": peak_to_peak,
    "skewness": skewness,
    "kurtosis": kurtosis,
    "crest_factor": crest_factor,
    "fm0": lambda x: fm0(x, 256.0, _SMALL),
    "fm4": lambda x: fm4(x, 256.0, _SMALL),
    "na4": lambda x: na4(x, 256.0, _SMALL),
}


@pytest.mark.parametrize("name", list(_GRAD_CASES))
def test_gradients_match_central_differences(name):
    f = _GRAD_CASES[name]
    loss = lambda x: jnp.sum(f(x) * jnp.array([1.0, -0.7]))
    grad = jax.jit(jax.grad(loss))(jnp.asarray(_X))
    assert np.all(np.isfinite(np.asarray(grad)))
    h = 1e-5
    fd = (float(loss(_X + h * _V)) - float(loss(_X - h * _V))) / (2 * h)
    assert float(jnp.sum(grad * _V)) == pytest.approx(fd, rel=1e-6)


def test_rms_gradient_finite_at_zero():
    g = jax.grad(lambda x: rms(x))(jnp.zeros(8))
    np.testing.assert_array_equal(np.asarray(g), 0.0)
