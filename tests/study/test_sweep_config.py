"""Sweep configuration refused, not ignored: a key given twice, a setting that does nothing in
the chosen scenario, a negative count, a seed `simulate` would refuse, an unreachable
scheduler. Each refusal names the field, the value and what is allowed, and leaves nothing
on disk."""

from __future__ import annotations

import time

import pytest

from railgear_jax import SweepSpec, SweepSpecError, load_sweep_spec, run_sweep
from railgear_jax.cli import main
from railgear_jax.study.sweep import SweepClusterError, spec_from_flags

BASE = {"sweep": {"duration_s": 0.05, "chunk_size": 2}, "grid": {"speed_kmh": [40.0, 60.0]}}
FLAGS = ["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--quiet"]


def _with(**settings):
    return {"sweep": {**BASE["sweep"], **settings}, "grid": dict(BASE["grid"])}


@pytest.mark.parametrize(
    "flags, words",
    [
        ({"grid": ["speed_kmh=40", "speed_kmh=60"]}, ["--grid speed_kmh", "twice", "'60'", "--grid speed_kmh=V1,V2"]),
        ({"fixed": ["spall_width_mm=4", "spall_width_mm=5"]}, ["--fixed spall_width_mm", "twice", "'5'"]),
        ({"settings": ["chunk_size=4", "chunk_size=8"]}, ["--set chunk_size", "twice", "'8'"]),
    ],
)
def test_a_flag_key_given_twice_is_refused_naming_it(flags, words):
    with pytest.raises(SweepSpecError) as e:
        spec_from_flags(**flags)
    assert all(w in str(e.value) for w in words), str(e.value)


def test_the_cli_refuses_a_repeated_grid_key_with_the_library_message(tmp_path, capsys):
    argv = ["sweep", "--set", "duration_s=0.05", "--grid", "speed_kmh=40", "--grid", "speed_kmh=60", "--out", str(tmp_path / "s")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--grid speed_kmh is given twice" in err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("table", ["grid", "case"])
def test_a_toml_key_given_twice_is_refused_showing_the_line(tmp_path, table):
    body = "[grid]\nspeed_kmh = [40]\nspeed_kmh = [60]\n" if table == "grid" else "[[case]]\nspeed_kmh = 40\nspeed_kmh = 60\n"
    path = tmp_path / "spec.toml"
    path.write_text("[sweep]\nduration_s = 0.05\n" + body)
    with pytest.raises(SweepSpecError, match=r"not valid TOML.*line 5.*'speed_kmh = \[?60"):
        load_sweep_spec(path)


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("traction_stable_s", 1.0, ["traction_stable_s = 1.0", "['traction']", "['constant']"]),
        ("traction_time_s", 2.0, ["traction_time_s = 2.0", "['traction']"]),
        ("traction_ramp_s", 0.1, ["traction_ramp_s = 0.1", "['traction']"]),
        ("highpass_order", 2, ["highpass_order = 2", "without highpass_hz"]),
        ("signal_rate_hz", 5000, ["signal_rate_hz = 5000", "without signals"]),
    ],
)
def test_a_setting_that_does_nothing_here_is_refused(key, value, words):
    with pytest.raises(SweepSpecError) as e:
        SweepSpec.from_dict(_with(**{key: value}))
    assert all(w in str(e.value) for w in words), str(e.value)


def test_the_settings_that_do_something_are_accepted():
    assert SweepSpec.from_dict(_with(highpass_hz=350.0, highpass_order=2)).settings.highpass_order == 2
    traction = {"sweep": {"duration_s": 0.05, "scenario": "traction", "traction_stable_s": 0.05, "traction_time_s": 0.1},
                "grid": {"spall_length_mm": [0.0, 4.0]}}
    assert SweepSpec.from_dict(traction).settings.traction_stable_s == 0.05


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"max_chunks": -1}, ["max_chunks", ">= 0", "-1"]),
        ({"max_chunks": 1.5}, ["max_chunks", "integer", "1.5"]),
        ({"workers": -2}, ["workers", "positive", "-2"]),
    ],
)
def test_a_negative_count_is_refused_before_any_work(tmp_path, kw, words):
    with pytest.raises(ValueError) as e:
        run_sweep(BASE, tmp_path / "s", progress=False, **kw)
    assert all(w in str(e.value) for w in words), str(e.value)
    assert not (tmp_path / "s").exists()


def test_the_cli_refuses_a_negative_max_chunks_with_the_library_message(tmp_path, capsys):
    assert main([*FLAGS, "--out", str(tmp_path / "s"), "--max-chunks", "-1"]) == 2
    assert "max_chunks must be >= 0" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
    with pytest.raises(SweepSpecError, match=r"chunk_size must be >= 1, got -4"):
        SweepSpec.from_dict(_with(chunk_size=-4))


@pytest.mark.parametrize("seed", [2**40, -1])
def test_a_seed_simulate_refuses_is_refused_with_its_message(seed):
    from railgear_jax.simulation import check_seed

    with pytest.raises(ValueError) as want:
        check_seed(seed)
    with pytest.raises(SweepSpecError) as got:
        SweepSpec.from_dict({"sweep": {"duration_s": 0.05}, "fixed": {"speed_kmh": 40}, "grid": {"seed": [0, seed], "track": ["fra6"]}})
    assert str(want.value) in str(got.value) and "[grid] seed" in str(got.value)


def test_an_unreachable_scheduler_fails_within_10_s_and_creates_nothing(tmp_path, capsys):
    t0 = time.perf_counter()
    with pytest.raises(SweepClusterError, match="scheduler 'tcp://127.0.0.1:9': cannot connect.*nothing was written"):
        run_sweep(BASE, tmp_path / "s", scheduler="tcp://127.0.0.1:9", progress=False)
    assert time.perf_counter() - t0 < 10.0
    assert not (tmp_path / "s").exists()
    t0 = time.perf_counter()
    assert main([*FLAGS, "--out", str(tmp_path / "c"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert time.perf_counter() - t0 < 10.0
    assert "cluster error: scheduler 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize(
    "text, words",
    [
        ("sweep = 0.02\n", ["sweep = 0.02", "[sweep] must be a table", "got float"]),
        ("grid = [1, 2]\n[sweep]\nduration_s = 0.05\n", ["grid = [1, 2]", "[grid] must be a table", "got list"]),
        ("fixed = 3\n[sweep]\nduration_s = 0.05\n[grid]\nspeed_kmh = [40]\n", ["fixed = 3", "[fixed] must be a table", "got int"]),
    ],
)
def test_a_section_written_as_a_value_is_refused_naming_it(tmp_path, text, words):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(SweepSpecError) as e:
        load_sweep_spec(path)
    assert all(w in str(e.value) for w in words), str(e.value)


def test_a_compilation_cache_that_is_a_file_is_refused_before_the_store_is_made(tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    argv = [*FLAGS[:-1], "--out", str(tmp_path / "s"), "--jax-cache", str(tmp_path / "afile"), "--max-chunks", "0"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--jax-cache" in err and "is not a directory" in err
    assert not (tmp_path / "s").exists()
