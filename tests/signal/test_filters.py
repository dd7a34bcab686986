"""The zero-phase Butterworth filter against scipy.signal.sosfiltfilt, its response and adjoint."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

from railgear_jax.signal import ButterworthFilter, sosfilt, sosfiltfilt

FS = 10_000.0
HP = ButterworthFilter.paper_highpass(FS)  # 4th order, 350 Hz

_apply = eqx.filter_jit(lambda f, x: f(x))


def _sos(f):
    return np.array(f.sos)  # a writable numpy copy: scipy's sosfilt writes into its buffers


def _close(y, ref, rtol):
    """Agreement relative to the signal's scale (pointwise ratios explode at zero crossings)."""
    y, ref = np.asarray(y), np.asarray(ref)
    assert y.shape == ref.shape
    err = np.max(np.abs(y - ref)) / np.max(np.abs(ref))
    assert err < rtol, err


def test_paper_highpass_design():
    assert HP.cutoff_hz == 350.0 and HP.order == 4 and HP.btype == "highpass"
    ref = scipy.signal.butter(4, 350.0, btype="highpass", fs=FS, output="sos")
    np.testing.assert_allclose(np.asarray(HP.sos), ref, rtol=0, atol=0)
    # scipy's default padlen for 2 full biquads: 3 * (2 * 2 + 1)
    assert HP.padlen == 15


@pytest.mark.parametrize(
    "order, cutoff, btype",
    [(4, 350.0, "highpass"), (3, 350.0, "highpass"), (5, 1200.0, "lowpass"), (2, (300.0, 900.0), "bandpass")],
)
def test_matches_scipy_sosfiltfilt_random_batched(order, cutoff, btype):
    """Random signals with a (cases, channels) batch; odd orders exercise the first-order
    section (b2 = a2 = 0) that shortens scipy's default padding."""
    filt = ButterworthFilter(order, cutoff, FS, btype=btype)
    x = np.random.default_rng(order).standard_normal((3, 2, 1200)) + 0.7
    _close(_apply(filt, x), scipy.signal.sosfiltfilt(_sos(filt), x), 1e-12)


def test_matches_scipy_sosfiltfilt_sinusoids_everywhere():
    """Sines across the cut-off, compared pointwise including the ends (same algorithm)."""
    t = np.arange(2000) / FS
    freqs = np.array([50.0, 300.0, 350.0, 420.0, 1500.0])
    x = np.sin(2 * np.pi * freqs[:, None] * t[None, :] + 0.3) + 0.1 * np.cos(2 * np.pi * 60.0 * t)[None, :]
    y = np.asarray(_apply(HP, x))
    ref = scipy.signal.sosfiltfilt(_sos(HP), x)
    np.testing.assert_allclose(y, ref, rtol=1e-6, atol=1e-12 * np.max(np.abs(ref)))
    _close(y, ref, 1e-12)


@pytest.mark.parametrize("padtype, padlen", [("even", None), ("constant", 40), (None, None), ("odd", 0)])
def test_padding_options_match_scipy(padtype, padlen):
    filt = ButterworthFilter(4, 350.0, FS, padtype=padtype, padlen=padlen)
    x = np.random.default_rng(5).standard_normal((2, 600))
    ref = scipy.signal.sosfiltfilt(_sos(filt), x, padtype=padtype, padlen=padlen)
    _close(filt(x), ref, 1e-12)


def test_causal_pass_matches_scipy_sosfilt():
    x = np.random.default_rng(6).standard_normal((2, 3, 500))
    _close(HP.causal(x), scipy.signal.sosfilt(_sos(HP), x), 1e-12)
    zi = np.random.default_rng(7).standard_normal((2, 2, 3))
    ref = scipy.signal.sosfilt(_sos(HP), x[0], zi=np.moveaxis(zi, -1, 1))[0]
    _close(sosfilt(HP.sos, x[0], zi=zi), ref, 1e-12)


def test_functional_form_equals_module():
    x = np.random.default_rng(8).standard_normal(400)
    np.testing.assert_array_equal(np.asarray(sosfiltfilt(_sos(HP), x)), np.asarray(HP(x)))


def test_too_short_signal_raises_like_scipy():
    with pytest.raises(ValueError):
        HP(np.zeros(15))
    with pytest.raises(ValueError):
        scipy.signal.sosfiltfilt(_sos(HP), np.zeros(15))
    HP(np.zeros(16))


def test_invalid_design_raises():
    with pytest.raises(ValueError):
        ButterworthFilter(4, 6000.0, FS)  # above Nyquist
    with pytest.raises(ValueError):
        ButterworthFilter(4, 350.0, FS, btype="notch")


def test_response_minus_6db_at_cutoff_and_matches_sosfreqz():
    assert 20 * np.log10(float(HP.response(350.0))) == pytest.approx(-6.0206, abs=1e-4)
    f = np.array([10.0, 100.0, 349.0, 700.0, 3000.0])
    _, h = scipy.signal.sosfreqz(_sos(HP), worN=f, fs=FS)
    np.testing.assert_allclose(np.asarray(HP.response(f)), np.abs(h) ** 2, rtol=1e-9)
    # Digital Butterworth (bilinear, pre-warped): one pass |H|^2 = 1 / (1 + (tan(pi fc/fs) /
    # tan(pi f/fs))^(2N)); filtfilt's gain is that |H|^2.
    ratio = np.tan(np.pi * 350.0 / FS) / np.tan(np.pi * f / FS)
    np.testing.assert_allclose(np.asarray(HP.response(f)), 1 / (1 + ratio**8), rtol=1e-9)


def test_steady_sine_at_cutoff_is_halved():
    """The applied filter (not just the formula) halves a steady sine at the cut-off."""
    t = np.arange(6000) / FS
    y = np.asarray(HP(np.sin(2 * np.pi * 350.0 * t)))
    mid = slice(2000, 4000)  # 140 periods, far from both ends
    basis = np.stack([np.sin(2 * np.pi * 350.0 * t[mid]), np.cos(2 * np.pi * 350.0 * t[mid])], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, y[mid], rcond=None)
    assert np.hypot(a, b) == pytest.approx(0.5, abs=1e-4)
    assert abs(b) < 1e-4  # zero phase


def test_gradient_is_the_adjoint_filter():
    """F is linear: grad_x <w, F x> = F^T w, with F built column by column by scipy."""
    filt = ButterworthFilter(2, 500.0, FS)
    n = 60
    matrix = scipy.signal.sosfiltfilt(_sos(filt), np.eye(n), axis=0)  # column j = F e_j
    rng = np.random.default_rng(9)
    x, w = rng.standard_normal(n), rng.standard_normal(n)
    grad = jax.jit(jax.grad(lambda x: jnp.dot(w, filt(x))))(jnp.asarray(x))
    np.testing.assert_allclose(np.asarray(grad), matrix.T @ w, rtol=1e-10, atol=1e-13)
    jac = jax.jit(jax.jacfwd(filt))(jnp.asarray(x))
    np.testing.assert_allclose(np.asarray(jac), matrix, rtol=1e-10, atol=1e-13)


def test_gradient_of_filtered_rms_matches_central_differences():
    rng = np.random.default_rng(10)
    x = rng.standard_normal((2, 300))
    v = rng.standard_normal((2, 300))

    def loss(x):
        y = HP(x)
        return jnp.sum(jnp.sqrt(jnp.mean(y * y, axis=-1)))

    grad = jax.jit(jax.grad(loss))(jnp.asarray(x))
    h = 1e-5
    fd = (float(loss(x + h * v)) - float(loss(x - h * v))) / (2 * h)
    assert float(jnp.sum(grad * v)) == pytest.approx(fd, rel=1e-6)
