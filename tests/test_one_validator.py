"""One validator per check: the Python API, the command line and a sweep spec refuse the same
bad value with the library's own message (each front end only adds where the value came
from: a flag, a spec key). A spall that does not fit its tooth is refused by the API and the
CLI; in a sweep it is one case's status (INVALID_INPUT), so the other cases still run."""

import pytest

import railgear_jax as rg
from railgear_jax import cli
from railgear_jax.gear import validate_spalls
from railgear_jax.identification import check_wheelset
from railgear_jax.simulation import check_seed, check_track_name


def _message(call) -> str:
    with pytest.raises((TypeError, ValueError)) as e:
        call()
    return str(e.value)


def _spec(**fixed):
    return {"sweep": {"duration_s": 0.05}, "fixed": fixed, "grid": {"speed_kmh": [60.0]}}


CASES = {
    "unknown track": (
        lambda: check_track_name("cobblestones"),
        ["--track", "cobblestones"],
        _spec(track="cobblestones"),
    ),
    "seed past PRNGKey's range": (
        lambda: check_seed(2**32),
        None,  # argparse refuses it first (the same bound, MAX_SEED), before the library is reached
        _spec(seed=2**32),
    ),
    "spall too deep": (
        lambda: validate_spalls(rg.GearPair(), (rg.Spall(5e-3, 4e-3, 9e-3),)),
        ["--spall-length-mm", "5", "--spall-depth-mm", "9"],
        None,  # a sweep stores such a case with status INVALID_INPUT instead of refusing the spec
    ),
    "no such tooth": (
        lambda: validate_spalls(rg.GearPair(), (rg.Spall(5e-3, 4e-3, 4e-3, tooth=22),)),
        ["--spall-length-mm", "5", "--spall-tooth", "22"],
        None,
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_api_the_cli_and_a_sweep_spec_refuse_with_the_same_message(case, tmp_path, capsys):
    api, flags, spec = CASES[case]
    message = _message(api)
    if flags is not None:
        argv = ["simulate", "--speed-kmh", "60", "--duration", "0.05", *flags, "--out", str(tmp_path / "x.nc")]
        assert cli.main(argv) == 2
        line = capsys.readouterr().err.strip()
        assert line.endswith(": " + message), (line, message)
    if spec is not None:
        with pytest.raises(rg.SweepSpecError) as e:
            rg.SweepSpec.from_dict(spec)
        assert str(e.value).endswith(message), (str(e.value), message)


@pytest.mark.parametrize("bad", ["5", "0", "x", "2.5"])
def test_identify_and_its_command_refuse_a_drive_with_the_same_message(bad, tmp_path, capsys):
    """`--wheelset` is read by the library's `check_wheelset`, before the records are opened."""
    message = _message(lambda: check_wheelset(bad))
    assert "'auto' or a drive number 1..4" in message
    assert cli.main(["identify", str(tmp_path / "missing.nc"), "--wheelset", bad, "--out", str(tmp_path / "r.json")]) == 2
    line = capsys.readouterr().err.strip()
    assert line.endswith(": " + message), (line, message)
    with pytest.raises(ValueError) as e:
        rg.identify(None, wheelset=bad)
    assert str(e.value) == message
