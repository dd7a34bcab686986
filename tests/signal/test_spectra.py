"""Spectra (amplitude, power, STFT, mesh sidebands) and order tracking, against closed forms
and scipy.signal.stft."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

from railgear_jax.signal import order_spectrum, resample_to_angle, revolutions_available
from railgear_jax.signal import (
    MeshComponents,
    amplitude_spectrum,
    hann_window,
    mesh_harmonic_energy,
    power_spectrum,
    sideband_energy,
    spectrogram,
    stft,
)

FS = 1000.0
N = 1000
T = np.arange(N) / FS


def _onesided(n):
    c = np.full(n // 2 + 1, 2.0)
    c[0] = 1.0
    if n % 2 == 0:
        c[-1] = 1.0
    return c


# ---- amplitude and power spectra ---------------------------------------------------------


@pytest.mark.parametrize("window", [None, "hann"])
def test_sine_on_a_bin_reads_its_amplitude(window):
    x = np.stack([2.5 * np.sin(2 * np.pi * 50.0 * T + 0.4), 0.7 + 0.0 * T, np.cos(np.pi * FS * T)])
    w = None if window is None else hann_window(N)
    freqs, amp = amplitude_spectrum(x, FS, w)
    assert freqs.shape == (N // 2 + 1,) and amp.shape == (3, N // 2 + 1)
    assert float(freqs[50]) == pytest.approx(50.0)
    assert float(amp[0, 50]) == pytest.approx(2.5, rel=1e-12)
    assert float(amp[1, 0]) == pytest.approx(0.7, rel=1e-12)  # DC: not doubled
    if window is None:
        assert float(amp[2, -1]) == pytest.approx(1.0, rel=1e-12)  # Nyquist: not doubled
        other = np.delete(np.asarray(amp[0]), 50)
        assert np.max(other) < 1e-12  # no leakage on a bin, rectangular window


def test_hann_is_scipys_periodic_hann():
    np.testing.assert_allclose(hann_window(64), scipy.signal.get_window("hann", 64), atol=1e-15)


@pytest.mark.parametrize("n", [1000, 999])
def test_parseval_power_spectrum(n):
    x = np.random.default_rng(n).standard_normal((2, 3, n)) + 0.3
    freqs, power = power_spectrum(x, FS)
    np.testing.assert_allclose(np.asarray(power.sum(-1)), np.mean(x**2, axis=-1), rtol=1e-12)
    assert freqs.shape == (n // 2 + 1,)


# ---- mesh sidebands ----------------------------------------------------------------------

F_MESH, F_SHAFT = 100.0, 10.0
AM_A, AM_M = 1.5, 0.4
AM = AM_A * (1 + AM_M * np.cos(2 * np.pi * F_SHAFT * T)) * np.cos(2 * np.pi * F_MESH * T)


def test_am_sidebands_closed_form():
    """A (1 + m cos w_s t) cos w_m t = A cos w_m t + (m A / 2)[cos (w_m - w_s) t + cos (w_m + w_s) t]."""
    freqs, amp = amplitude_spectrum(AM, FS)
    assert float(amp[100]) == pytest.approx(AM_A, rel=1e-12)
    for k in (90, 110):
        assert float(amp[k]) == pytest.approx(AM_M * AM_A / 2, rel=1e-12)

    comp = MeshComponents(mesh=jnp.array(F_MESH), shaft=jnp.array(F_SHAFT), n_harmonics=2, n_sidebands=2)
    energy = np.asarray(sideband_energy(AM, FS, comp))
    assert energy.shape == (2, 5)
    expected = np.zeros((2, 5))
    expected[0, 2] = AM_A**2 / 2
    expected[0, 1] = expected[0, 3] = (AM_M * AM_A) ** 2 / 8
    np.testing.assert_allclose(energy, expected, rtol=1e-12, atol=1e-25)
    np.testing.assert_allclose(np.asarray(mesh_harmonic_energy(AM, FS, comp)), expected[:, 2], rtol=1e-12, atol=1e-25)


def test_sideband_bands_with_width_collect_leaked_energy():
    """Off-bin carrier (100.5 Hz): a band of +-5 Hz around it collects nearly all its energy."""
    x = np.cos(2 * np.pi * 100.5 * T)
    comp = MeshComponents(mesh=jnp.array(100.5), shaft=jnp.array(F_SHAFT), half_width=jnp.array(5.0), n_harmonics=1)
    e = float(mesh_harmonic_energy(x, FS, comp)[0])
    narrow = MeshComponents(mesh=jnp.array(100.5), shaft=jnp.array(F_SHAFT), n_harmonics=1)
    # Half a bin off, the rectangular window's leakage falls off as 1/k^2: 96 % lies within
    # +-5 bins, 81 % in the two nearest bins.
    assert 0.475 < e <= 0.5 + 1e-12
    assert float(mesh_harmonic_energy(x, FS, narrow)[0]) < 0.42


def test_sideband_bands_that_tile_the_spectrum_satisfy_parseval():
    """Bands 99 k + 9 n +- 4.5 Hz (k = 1..5, n = -5..5) tile 49.5..544.5 Hz with edges on
    half-integers, so each 1 Hz bin from 50 Hz up is counted exactly once."""
    x = np.random.default_rng(1).standard_normal((2, N))
    comp = MeshComponents(mesh=jnp.array(99.0), shaft=jnp.array(9.0), half_width=jnp.array(4.5), n_harmonics=5, n_sidebands=5)
    energy = np.asarray(sideband_energy(x, FS, comp))
    spec = np.fft.rfft(x, axis=-1)
    low = (_onesided(N) * np.abs(spec) ** 2 / N**2)[:, :50].sum(-1)
    np.testing.assert_allclose(energy.sum((-2, -1)) + low, np.mean(x**2, axis=-1), rtol=1e-12)


def test_sideband_energy_gradient_is_the_band_projection():
    """E = mean(x_band^2) with x_band the projection on the band's bins, so dE/dx = 2 x_band / n."""
    x = np.random.default_rng(2).standard_normal(N)
    comp = MeshComponents(mesh=jnp.array(F_MESH), shaft=jnp.array(F_SHAFT), half_width=jnp.array(1.0), n_harmonics=1, n_sidebands=1)
    grad = jax.jit(jax.grad(lambda x: sideband_energy(x, FS, comp)[0, 1]))(jnp.asarray(x))  # n = 0
    spec = np.fft.rfft(x)
    keep = np.zeros_like(spec)
    keep[99:102] = spec[99:102]
    np.testing.assert_allclose(np.asarray(grad), 2 * np.fft.irfft(keep, n=N) / N, atol=1e-15)


def test_per_case_mesh_frequencies_broadcast():
    """Leaves of shape (cases,) against x of shape (cases, n): same as case by case."""
    fm = np.array([100.0, 150.0])
    x = np.stack([AM, np.cos(2 * np.pi * 150.0 * T) + 0.2 * np.cos(2 * np.pi * 160.0 * T)])
    comp = MeshComponents(mesh=jnp.asarray(fm), shaft=jnp.array(F_SHAFT), n_harmonics=2, n_sidebands=1)
    batched = np.asarray(jax.jit(sideband_energy, static_argnums=1)(x, FS, comp))
    for i in range(2):
        one = MeshComponents(mesh=jnp.array(fm[i]), shaft=jnp.array(F_SHAFT), n_harmonics=2, n_sidebands=1)
        np.testing.assert_allclose(batched[i], np.asarray(sideband_energy(x[i], FS, one)), rtol=1e-14)
    assert batched[1, 0, 1] == pytest.approx(0.5) and batched[1, 0, 2] == pytest.approx(0.02)


def test_mesh_components_from_teeth():
    comp = MeshComponents.from_teeth(22, shaft=2.0, n_harmonics=3, n_sidebands=1)
    np.testing.assert_allclose(np.asarray(comp.harmonic_frequencies()), [44.0, 88.0, 132.0])
    np.testing.assert_allclose(np.asarray(comp.sideband_frequencies())[1], [86.0, 88.0, 90.0])
    np.testing.assert_allclose(np.asarray(comp.shaft_frequencies()), [2.0, 4.0, 6.0])


# ---- STFT ----------------------------------------------------------------------------------


def test_stft_matches_scipy_and_reads_amplitude():
    x = np.random.default_rng(3).standard_normal((2, 3, N))
    times, freqs, z = stft(x, FS, 0.128, 0.032)
    ref_f, ref_t, ref = scipy.signal.stft(
        x, FS, "hann", 128, 128 - 32, boundary=None, padded=False, scaling="spectrum"
    )
    np.testing.assert_allclose(times, ref_t, atol=1e-15)
    np.testing.assert_allclose(np.asarray(freqs), ref_f, atol=1e-12)
    np.testing.assert_allclose(np.asarray(z), np.swapaxes(ref, -1, -2) * _onesided(128), atol=1e-14)

    sine = 3.0 * np.sin(2 * np.pi * 125.0 * T)  # 125 Hz = bin 16 of a 128-sample frame
    _, freqs, amp = spectrogram(sine, FS, 0.128, 0.064)
    assert float(freqs[16]) == pytest.approx(125.0)
    np.testing.assert_allclose(np.asarray(amp[:, 16]), 3.0, rtol=1e-12)


def test_spectrogram_tracks_a_chirp():
    """Frame peaks follow the instantaneous frequency f(t) = 50 + 200 t within one bin."""
    t = np.arange(2000) / FS
    x = np.cos(2 * np.pi * (50.0 * t + 100.0 * t**2))
    times, freqs, amp = spectrogram(x, FS, 0.128, 0.064)
    peak = np.asarray(freqs)[np.argmax(np.asarray(amp), axis=-1)]
    np.testing.assert_allclose(peak, 50.0 + 200.0 * times, atol=FS / 128)


# ---- order tracking ------------------------------------------------------------------------

FS_OT = 10_000.0
T_OT = np.arange(10_000) / FS_OT
# Shaft speed ramps from 5 to 25 rev/s: theta = 2 pi (5 t + 10 t^2), just short of 15
# revolutions in the 10 000 samples (t <= 0.9999 s), so 14 whole ones.
THETA = 2 * np.pi * (5.0 * T_OT + 10.0 * T_OT**2)
ORDER = 22


def test_chirp_becomes_a_pure_order_line():
    x = np.cos(ORDER * THETA)
    _, time_amp = amplitude_spectrum(x, FS_OT)
    assert float(np.max(time_amp)) < 0.1  # smeared over 110..550 Hz

    n_revs = revolutions_available(THETA)
    assert n_revs == 14
    angles, resampled = resample_to_angle(x, THETA, 64, n_revs)
    assert resampled.shape == (64 * 14,)
    np.testing.assert_allclose(np.asarray(angles), np.arange(64 * 14) * 2 * np.pi / 64, atol=1e-12)
    orders, amp = order_spectrum(resampled, 64)
    amp = np.asarray(amp)
    k = int(np.argmax(amp))
    assert float(orders[k]) == pytest.approx(ORDER)
    # Linear interpolation attenuates by about (pi f / fs)^2 / 6, here < 0.5 %.
    assert amp[k] > 0.99
    assert np.max(np.delete(amp, k)) < 0.01


def test_order_tracking_batched_over_speed_profiles():
    """Two cases with different speed profiles both give the order-22 line."""
    theta = np.stack([THETA, 2 * np.pi * (15.0 * T_OT + 2.0 * T_OT**2)])
    x = np.cos(ORDER * theta) + 0.5 * np.cos(3 * theta)
    n_revs = revolutions_available(theta)
    assert n_revs == 14  # the slower case limits
    _, resampled = jax.jit(resample_to_angle, static_argnums=(2, 3))(x, theta, 128, n_revs)
    orders, amp = order_spectrum(resampled, 128)
    for case in range(2):
        assert float(amp[case, 22 * n_revs]) > 0.99
        assert float(amp[case, 3 * n_revs]) == pytest.approx(0.5, rel=1e-3)
    assert float(orders[22 * n_revs]) == pytest.approx(22.0)


def test_resampling_is_exact_for_signals_linear_in_angle():
    """Linear interpolation in angle reproduces a + b theta exactly, with a shared angle."""
    x = np.stack([1.0 + 0.3 * THETA, -2.0 * THETA])
    angles, resampled = resample_to_angle(x, THETA, 16, 10)
    assert angles.shape == (2, 160)
    np.testing.assert_allclose(np.asarray(resampled), np.stack([1.0 + 0.3 * angles[0], -2.0 * angles[1]]), rtol=1e-12)


def test_resampling_gradients_are_finite():
    x = jnp.asarray(np.cos(ORDER * THETA))
    loss = lambda x, th: jnp.sum(resample_to_angle(x, th, 64, 14)[1] ** 2)
    gx, gth = jax.jit(jax.grad(loss, argnums=(0, 1)))(x, jnp.asarray(THETA))
    assert np.all(np.isfinite(np.asarray(gx))) and np.all(np.isfinite(np.asarray(gth)))
    # The resampled signal is a linear map of x with interpolation weights in [0, 1]
    # that sum to one per output sample: d(sum of outputs)/dx sums to the output count.
    g1 = jax.jit(jax.grad(lambda x: jnp.sum(resample_to_angle(x, THETA, 64, 14)[1])))(x)
    assert float(jnp.sum(g1)) == pytest.approx(64 * 14, rel=1e-12)
