"""The identification's programs kept on disk (`_programs`): a stored program gives what the
jitted function gives, from this process and from the file; every static value, shape, dtype,
setting and the package's source is in the key, so a change never reuses a stale program; the
real fit through a stored program equals the direct fit."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import record

import railgear_jax as rg
from railgear_jax.identification import _programs


class Cfg(eqx.Module):
    a: jax.Array
    n: int = eqx.field(static=True)


class Out(eqx.Module):
    y: jax.Array
    state: Cfg


def f(cfg, x, scale):
    return Out(jnp.cumsum(x) ** cfg.n * scale + cfg.a, Cfg(2.0 * x, cfg.n + 1))


def _args(n=2, scale=1.5, size=3, dtype=np.float64):
    return Cfg(np.asarray(0.25), n), np.linspace(1.0, 2.0, size).astype(dtype), scale


def test_a_stored_program_equals_the_function_and_is_read_back_from_its_file(tmp_path, monkeypatch):
    monkeypatch.setattr(_programs, "store_dir", lambda: tmp_path)
    monkeypatch.setattr(_programs, "_LOADED", {})
    args = _args()
    want = f(*args)  # eager: the reference, not produced by the stored program
    prog = _programs.stored_program("t", f, "settings")
    got = prog(*args)
    files = list(tmp_path.glob(f"t-*{_programs.SUFFIX}"))
    assert len(files) == 1
    _programs._LOADED.clear()
    _, how, _ = _programs.load_or_export("t", f, args, tmp_path, "settings")
    again = prog(*args)
    assert how == "disk"
    for out in (got, again):
        assert isinstance(out, Out) and isinstance(out.state, Cfg) and out.state.n == 3
        np.testing.assert_allclose(out.y, want.y, rtol=1e-15)
        np.testing.assert_array_equal(out.state.a, want.state.a)
        assert out.y.dtype == np.float64


def test_every_static_value_shape_dtype_setting_and_the_source_are_in_the_key(monkeypatch):
    def key(args, settings="s"):
        return _programs.program_key("t", args, settings)[0]

    base = key(_args())
    assert key(_args()) == base  # equal values, other array objects: the same program
    changed = [key(_args(n=3)), key(_args(scale=2.5)), key(_args(size=4)), key(_args(dtype=np.float32)),
               key(_args(), settings="other")]
    monkeypatch.setattr(_programs, "source_hash", lambda: "another source")
    changed.append(key(_args()))
    assert len({base, *changed}) == 1 + len(changed)


def test_an_unreadable_stored_program_is_traced_again(tmp_path):
    _programs._LOADED.clear()
    args = _args(n=4)
    _programs.load_or_export("u", f, args, tmp_path)
    (path,) = tmp_path.glob(f"u-*{_programs.SUFFIX}")
    path.write_bytes(b"not a program")
    _programs._LOADED.clear()
    stored, how, leaves = _programs.load_or_export("u", f, args, tmp_path)
    assert how == "traced"
    np.testing.assert_allclose(stored(leaves).y, f(*args).y, rtol=1e-15)


@pytest.mark.slow
def test_the_fit_through_a_stored_program_equals_the_direct_fit(tmp_path, monkeypatch):
    """The real fit (0.4 s record, drive given, 2 iterations, 5 profile points): direct, then
    exported and stored, then read back from the file in a cleared process cache."""
    ds = record(duration=0.4, fs=10_000.0, v=64.0 * rg.KMH)
    kw = {"wheelset": 1, "iterations": 2, "profile_points": 5}
    monkeypatch.setattr(_programs, "store_dir", lambda: None)
    direct = rg.identify(ds, **kw)
    monkeypatch.setattr(_programs, "store_dir", lambda: tmp_path)
    monkeypatch.setattr(_programs, "_LOADED", {})
    traced = rg.identify(ds, **kw)
    assert sorted(p.name.split("-")[0] for p in tmp_path.iterdir()) == ["fit", "profile"]
    _programs._LOADED.clear()
    loaded = rg.identify(ds, **kw)
    for r in (traced, loaded):
        for name in direct.estimate:
            assert r.estimate[name] == pytest.approx(direct.estimate[name], rel=1e-9, abs=1e-15)
        np.testing.assert_allclose(r.interval_95["length"], direct.interval_95["length"], rtol=1e-9)
        np.testing.assert_allclose(r.profile_deviance, direct.profile_deviance, rtol=1e-9, atol=1e-9)
        assert r.loss == pytest.approx(direct.loss, rel=1e-9)
        assert r.status == direct.status and r.detected == direct.detected
