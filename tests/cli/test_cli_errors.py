"""Bad input on the command line: exit status 2, one line on stderr naming the parameter, no
traceback, and nothing computed (each case answers within seconds, long before a run could
finish; output paths are refused before any model is built). A bad value is refused by the
library's own validators, with the library's message, before anything is compiled.

Most cases run in-process through `railgear_jax.cli.main` (fast); a few as a real process.
"""

import ast
import json
import os
import pathlib
import re
import subprocess
import sys
import time

import pytest

from railgear_jax import cli
from _cli_args import fill, sim_args

FAST_S = 3.0  # an in-process refusal takes milliseconds; a simulation compiles for 10+ s


@pytest.fixture(scope="module", autouse=True)
def _package_imported(tmp_path_factory):
    """JAX and the package imported and `Vehicle()` built once, as by a session's first
    command: the cases below time the refusal itself (a value refusal runs the library's
    validators on the model's objects)."""
    out = tmp_path_factory.mktemp("warm") / "x.nc"
    assert cli.main(["simulate", "--speed-kmh", "60", "--track", "nosuch", "--out", str(out)]) == 2


SIMULATE_CASES = {
    # silently wrong before: a negative or NaN spall ran a healthy gear
    "spall-length-negative": (sim_args("--spall-length-mm", "-5"), "--spall-length-mm"),
    "spall-length-nan": (sim_args("--spall-length-mm", "nan"), "--spall-length-mm"),
    "spall-length-inf": (sim_args("--spall-length-mm", "inf"), "--spall-length-mm"),
    "spall-length-text": (sim_args("--spall-length-mm", "four"), "--spall-length-mm"),
    "spall-length-over-face-width": (sim_args("--spall-length-mm", "400"), "--spall-length-mm"),
    "spall-width-zero": (sim_args("--spall-length-mm", "4", "--spall-width-mm", "0"), "--spall-width-mm"),
    "spall-depth-negative": (sim_args("--spall-length-mm", "4", "--spall-depth-mm", "-1"), "--spall-depth-mm"),
    "spall-depth-too-deep": (sim_args("--spall-length-mm", "4", "--spall-depth-mm", "40"), "--spall-depth-mm"),
    "spall-tooth-negative": (sim_args("--spall-length-mm", "4", "--spall-tooth", "-1"), "--spall-tooth"),
    "spall-tooth-past-last": (sim_args("--spall-length-mm", "4", "--spall-tooth", "22"), "--spall-tooth"),
    "spall-tooth-without-spall": (sim_args("--spall-tooth", "3"), "--spall-tooth"),
    "spall-on-unknown": (sim_args("--spall-length-mm", "4", "--spall-on", "wheel"), "--spall-on"),
    "spall-wheelset-5": (sim_args("--spall-length-mm", "4", "--spall-wheelset", "5"), "--spall-wheelset"),
    "spall-wheelset-0": (sim_args("--spall-length-mm", "4", "--spall-wheelset", "0"), "--spall-wheelset"),
    "speed-zero": (["simulate", "--speed-kmh", "0", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-negative": (["simulate", "--speed-kmh", "-60", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-text": (["simulate", "--speed-kmh", "fast", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-and-traction": (sim_args("--traction"), "--traction"),
    "start-speed-nan": (["simulate", "--start-speed-kmh", "nan", "--out", "OUT/x.nc"], "--start-speed-kmh"),
    "start-speed-with-constant-speed": (sim_args("--start-speed-kmh", "20"), "--start-speed-kmh"),
    "duration-zero": (sim_args("--duration", "0"), "--duration"),
    "duration-negative-exponent": (sim_args("--duration", "-1e-1"), "--duration"),
    # "--dt -2e-5" is read as a (negative) value, not as an unknown option
    "dt-negative-exponent": (sim_args("--dt", "-2e-5"), "--dt"),
    "dt-nan": (sim_args("--dt", "nan"), "--dt"),
    "sample-rate-zero": (sim_args("--sample-rate", "0"), "--sample-rate"),
    "sample-rate-below-mesh": (sim_args("--sample-rate", "100"), "--sample-rate-hz"),
    "seed-negative": (sim_args("--seed", "-1"), "--seed"),
    "seed-text": (sim_args("--seed", "abc"), "--seed"),
    "seed-too-big": (sim_args("--seed", str(2**70)), "--seed"),
    # silently ignored before: a traction run follows the motor curve
    "motor-torque-in-traction": (["simulate", "--motor-torque", "500", "--out", "OUT/x.nc"], "--motor-torque"),
    "motor-torque-nm-in-traction": (["simulate", "--traction", "--motor-torque-nm", "500", "--out", "OUT/x.nc"], "--motor-torque-nm"),
    "motor-torque-nan": (sim_args("--motor-torque-nm", "nan"), "--motor-torque-nm"),
    "track-unknown": (sim_args("--track", "cobblestones"), "--track"),
    "solver-unknown": (sim_args("--solver", "euler"), "--solver"),
    "out-missing": (sim_args(out=None), "--out"),
    "unknown-flag": (sim_args("--speed", "60"), "--speed"),
}

OUTPUT_CASES = {
    "out-in-missing-directory": (sim_args(out="/nonexistent/dir/x.nc"), "--out"),
    "out-is-a-directory": (sim_args(out="OUT"), "--out"),
    "out-in-proc": (sim_args(out="/proc/x.nc"), "--out"),
    "out-parent-is-a-file": (sim_args(out="OUT/file.txt/x.nc"), "--out"),
    "plot-in-missing-directory": (sim_args("--plot", "/nonexistent/p.png"), "--plot"),
    "plot-unknown-suffix": (sim_args("--plot", "OUT/p.txt"), "--plot"),
    "plot-is-out": (sim_args("--plot", "OUT/x.nc"), "--plot"),
    "out-not-netcdf": (sim_args(out="OUT/x.csv"), "--out"),
    "tvms-json-not-json": (["tvms", "--spall-length-mm", "4", "--json", "OUT/case.txt"], "--json"),
    "tvms-json-in-proc": (["tvms", "--spall-length-mm", "4", "--json", "/proc/case.json"], "--json"),
    "tvms-out-is-a-file": (["tvms", "--out", "OUT/file.txt"], "--out"),
    "reproduce-out-in-proc": (["reproduce", "--quick", "--out", "/proc/railgear"], "--out"),
    "reproduce-out-is-a-file": (["reproduce", "--quick", "--out", "OUT/file.txt"], "--out"),
    "reproduce-out-under-a-file": (["reproduce", "--quick", "--out", "OUT/file.txt/sub"], "--out"),
}

VEHICLE_SPECS = {
    "spec-missing": (None, "--vehicle-spec"),
    "spec-not-toml": ("kzp = = 3\n", "--vehicle-spec"),
    "spec-empty": ("", "--vehicle-spec"),
    "spec-unknown-parameter": ("kzpp = 1.2e6\n", "kzpp"),
    "spec-unknown-nested-parameter": ('"gear.face_widthh" = 0.03\n', "gear.face_widthh"),
    "spec-text-value": ('kzp = "stiff"\n', "kzp"),
    "spec-negative-stiffness": ("kzp = -1.0\n", "kzp"),
}


def _assert_refused(capsys, argv, name, t0):
    rc = cli.main(argv)
    wall = time.perf_counter() - t0
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err and "Traceback" not in out
    assert name in lines[0], lines[0]
    assert lines[0].startswith("railgear"), lines[0]
    assert wall < FAST_S, f"{wall:.1f} s: work was done before the refusal"
    return lines[0]


@pytest.mark.parametrize("argv,name", list(SIMULATE_CASES.values()), ids=list(SIMULATE_CASES))
def test_simulate_refuses_bad_arguments(argv, name, tmp_path, capsys):
    _assert_refused(capsys, fill(argv, tmp_path), name, time.perf_counter())
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize("argv,name", list(OUTPUT_CASES.values()), ids=list(OUTPUT_CASES))
def test_output_paths_are_checked_before_any_work(argv, name, tmp_path, capsys):
    before = sorted(p.name for p in tmp_path.iterdir()) + ["file.txt"]
    _assert_refused(capsys, fill(argv, tmp_path), name, time.perf_counter())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(before)), "a refused command left files"


def _never_called(*args, **kwargs):
    raise AssertionError("the command went past its argument checks")


@pytest.mark.parametrize(
    "argv,flag,suffix",
    [
        (sim_args(out="OUT/run.txt"), "--out", ".nc"),
        (sim_args("--plot", "OUT/look.nc"), "--plot", ".png"),
        (["tvms", "--spall-length-mm", "4", "--json", "OUT/case.csv"], "--json", ".json"),
    ],
    ids=["simulate-out", "simulate-plot", "tvms-json"],
)
def test_simulate_out_with_wrong_suffix_is_refused_before_compiling(argv, flag, suffix, tmp_path, capsys, monkeypatch):
    """A file name the command would not write in its format is refused by the argument
    checks, before the model is built (the validation and the run are never reached), with
    the suffixes allowed."""
    from railgear_jax.cli import _simulate, _tvms

    for module in (_simulate, _tvms):
        monkeypatch.setattr(module, "validate_arguments", _never_called)
    monkeypatch.setattr(_simulate, "main", _never_called)
    monkeypatch.setattr(_tvms, "run", _never_called)
    line = _assert_refused(capsys, fill(argv, tmp_path), flag, time.perf_counter())
    assert "suffix" in line and suffix in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


@pytest.mark.parametrize("text,name", list(VEHICLE_SPECS.values()), ids=list(VEHICLE_SPECS))
def test_reproduce_refuses_a_bad_vehicle_spec_before_any_work(text, name, tmp_path, capsys):
    spec = tmp_path / "vehicle.toml"
    if text is not None:
        spec.write_text(text)
    out = tmp_path / "study"
    line = _assert_refused(capsys, ["reproduce", "--quick", "--vehicle-spec", str(spec), "--out", str(out)], name, time.perf_counter())
    assert "--vehicle-spec" in line
    assert not out.exists(), "the output folder was made for a refused spec"


def test_unknown_command_is_one_line(capsys):
    assert cli.main(["simulat"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "simulat" in err


def test_negative_values_parse_in_every_notation():
    """`--flag -2e-5` reads as the value -2e-5 (argparse alone takes it for an option)."""
    parser = cli.build_parser()
    for text, value in (("-2e-5", -2e-5), ("-5", -5.0), ("-.5", -0.5), ("-1E+3", -1e3)):
        args = parser.parse_args(["simulate", "--speed-kmh", "60", "--motor-torque", text, "--out", "x.nc"])
        assert args.motor_torque_nm == value
    # the contract's name and the old one are the same option
    a = parser.parse_args(["simulate", "--motor-torque-nm", "-3", "--duration-s", "2", "--sample-rate-hz", "8000", "--dt-s", "1e-5", "--out", "x.nc"])
    b = parser.parse_args(["simulate", "--motor-torque", "-3", "--duration", "2", "--sample-rate", "8000", "--dt", "1e-5", "--out", "x.nc"])
    assert vars(a) == vars(b)


def test_a_valid_vehicle_spec_changes_the_vehicle(tmp_path):
    from railgear_jax import Vehicle
    from railgear_jax.study.reproduce import vehicle_from_spec

    spec = tmp_path / "v.toml"
    spec.write_text('kzp = 1.5e6\n[gear]\nface_width = 0.05\n')
    v = vehicle_from_spec(spec)
    assert float(v.kzp) == 1.5e6 and float(v.gear.face_width) == 0.05
    d = Vehicle()
    assert float(v.kxp) == float(d.kxp) and float(d.kzp) != 1.5e6


SUBPROCESS_CASES = {
    "dt-negative-exponent": (["simulate", "--speed-kmh", "60", "--dt", "-2e-5", "--out", "x.nc"], "--dt"),
    "out-in-missing-directory": (["simulate", "--speed-kmh", "60", "--duration", "0.05", "--out", "/nonexistent/dir/x.nc"], "--out"),
    "motor-torque-in-traction": (["simulate", "--motor-torque", "500", "--out", "x.nc"], "--motor-torque"),
}


@pytest.mark.parametrize("argv,name", list(SUBPROCESS_CASES.values()), ids=list(SUBPROCESS_CASES))
def test_refusals_as_a_real_process(argv, name, tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "railgear_jax.cli", *argv], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    wall = time.perf_counter() - t0
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in p.stderr, p.stderr
    assert not (tmp_path / "x.nc").exists()
    assert wall < 30.0  # interpreter and package import only: no compilation


def _package_functions() -> set[str]:
    """Names of the functions the package defines that are not also names of jax.numpy or
    jax.lax (whose one-operation programs JAX compiles when it runs an operation eagerly)."""
    import jax
    import jax.numpy as jnp

    import railgear_jax

    names = set()
    for path in pathlib.Path(railgear_jax.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                names.add(node.name)
    return names - set(dir(jnp)) - set(dir(jax.lax))


def _run_logging_compiles(argv, cwd):
    """`railgear argv` in a fresh process with JAX_LOG_COMPILES=1: (exit status, its error
    lines, the package's programs that were compiled)."""
    env = {**os.environ, "JAX_LOG_COMPILES": "1"}
    env["PYTHONPATH"] = os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])
    p = subprocess.run([sys.executable, "-m", "railgear_jax.cli", *argv], capture_output=True, text=True, cwd=cwd,
                       env=env, timeout=300)
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("railgear")]
    compiled = set(re.findall(r"Finished XLA compilation of jit\(([^)]*)\)", p.stderr))
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    return p.returncode, errors, compiled & _package_functions()


def test_the_compile_log_sees_the_packages_programs(tmp_path):
    """The probe the refusals below rely on: a command that computes (one case of
    `railgear tvms`) shows its compiled programs in the log as package functions."""
    rc, errors, compiled = _run_logging_compiles(
        ["tvms", "--spall-length-mm", "12", "--json", str(tmp_path / "c.json"), "--points-per-mesh", "16"], tmp_path
    )
    assert rc == 0 and errors == [], errors
    assert compiled, "no package program in the compile log"


def test_an_unstable_cli_step_is_refused_before_the_simulation_compiles(tmp_path):
    """The step limit needs the model's highest natural frequency, with the healthy mesh
    stiffness's peak evaluated eagerly (tests/test_bad_inputs.py
    `test_stability_check_runs_no_compiled_program`): no program of the package is compiled."""
    rc, errors, compiled = _run_logging_compiles(
        ["simulate", "--speed-kmh", "60", "--duration", "0.1", "--dt", "1.5e-4", "--sample-rate", "3333.3333333333",
         "--out", str(tmp_path / "x.nc")], tmp_path,
    )
    assert rc == 2
    assert len(errors) == 1 and "--dt-s" in errors[0] and "stability limit" in errors[0], errors
    assert compiled == set(), compiled
    assert not (tmp_path / "x.nc").exists()


REFUSED_BEFORE_COMPILATION = {
    "simulate track": (["simulate", "--speed-kmh", "60", "--track", "nosuch"], "--track"),
    "simulate length": (["simulate", "--speed-kmh", "60", "--spall-length-mm", "500"], "face width"),
    "simulate width": (["simulate", "--speed-kmh", "60", "--spall-length-mm", "5", "--spall-width-mm", "20"], "active flank"),
    "simulate depth": (["simulate", "--speed-kmh", "60", "--spall-length-mm", "5", "--spall-depth-mm", "9"], "too deep"),
    "simulate gear depth": (["simulate", "--speed-kmh", "60", "--spall-length-mm", "5", "--spall-on", "gear",
                             "--spall-depth-mm", "9"], "too deep"),
    "simulate tooth": (["simulate", "--speed-kmh", "60", "--spall-length-mm", "5", "--spall-tooth", "22"], "--spall-tooth"),
    "simulate sample rate": (["simulate", "--speed-kmh", "60", "--sample-rate-hz", "1500"], "--sample-rate-hz"),
    "traction sample rate": (["simulate", "--traction", "--sample-rate-hz", "2000"], "--sample-rate-hz"),
    "held torque": (["simulate", "--speed-kmh", "150", "--motor-torque-nm", "800"], "--motor-torque-nm"),
    "tvms depth": (["tvms", "--spall-length-mm", "5", "--spall-depth-mm", "9"], "--spall-depth-mm"),
    "tvms position": (["tvms", "--spall-length-mm", "5", "--spall-position-mm", "59"], "--spall-position-mm"),
    "tvms tooth": (["tvms", "--spall-length-mm", "5", "--on", "gear", "--tooth", "133"], "--tooth"),
    "identify record": (["identify", "missing.nc", "--out", "r.json"], "does not exist"),
    "identify track": (["identify", "missing.nc", "--out", "r.json", "--track-class", "nosuch"], "--track-class"),
    "identify wheelset 5": (["identify", "missing.nc", "--out", "r.json", "--wheelset", "5"],
                            "--wheelset: wheelset must be 'auto' or a drive number 1..4, got 5"),
    "identify wheelset x": (["identify", "missing.nc", "--out", "r.json", "--wheelset", "x"],
                            "--wheelset: wheelset must be 'auto' or a drive number 1..4, got 'x'"),
}


_OUTPUT_FLAGS = {"simulate": ["--out", "x.nc"], "tvms": ["--json", "x.json"], "identify": [], "sweep": ["--out", "store"]}


@pytest.fixture(scope="module")
def refusals(tmp_path_factory):
    """Every case of REFUSED_BEFORE_COMPILATION and SWEEP_REFUSALS run by `railgear` in one
    fresh process with JAX_LOG_COMPILES=1, each in its own empty directory: case id ->
    (exit status, its error lines, the package's programs compiled while it ran, the files it
    left). One process pays JAX's start once; a program compiled by one case would be
    logged under that case, so a refusal that compiles is still seen as such."""
    cases = []
    for cid, (argv, _) in [*REFUSED_BEFORE_COMPILATION.items(), *SWEEP_REFUSALS.items()]:
        d = tmp_path_factory.mktemp("refusal")
        cases.append((cid, str(d), [*argv, *_OUTPUT_FLAGS[argv[0]]]))
    probe = (
        "import json, os, sys\n"
        "from railgear_jax.cli import main\n"
        "for cid, d, argv in json.loads(sys.argv[1]):\n"
        "    os.chdir(d)\n"
        "    print('@@case', cid, file=sys.stderr, flush=True)\n"
        "    rc = main(argv)\n"
        "    print('@@rc', rc, file=sys.stderr, flush=True)\n"
    )
    env = {**os.environ, "JAX_LOG_COMPILES": "1"}
    env["PYTHONPATH"] = os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])
    p = subprocess.run([sys.executable, "-c", probe, json.dumps(cases)], capture_output=True, text=True, env=env,
                       timeout=600)
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    package = _package_functions()
    out = {}
    for (cid, d, _), block in zip(cases, p.stderr.split("@@case ")[1:]):
        assert block.startswith(cid + "\n"), (cid, block[:200])
        rc = int(re.search(r"^@@rc (-?\d+)$", block, flags=re.MULTILINE).group(1))
        errors = [ln for ln in block.splitlines() if ln.startswith("railgear")]
        compiled = set(re.findall(r"Finished XLA compilation of jit\(([^)]*)\)", block)) & package
        out[cid] = (rc, errors, compiled, sorted(x.name for x in pathlib.Path(d).iterdir()))
    assert len(out) == len(cases), p.stderr[-3000:]
    return out


@pytest.mark.parametrize("case", list(REFUSED_BEFORE_COMPILATION))
def test_argument_errors_are_refused_before_compilation(case, refusals):
    """Each argument error the model would refuse is refused before any of the package's
    programs is compiled (compiles logged): one line naming it, exit 2, no output file."""
    words = REFUSED_BEFORE_COMPILATION[case][1]
    rc, errors, compiled, files = refusals[case]
    assert rc == 2, errors
    assert len(errors) == 1 and words in errors[0], errors
    assert compiled == set(), compiled
    assert files == []


SWEEP_REFUSALS = {
    "sweep speed": (["sweep", "--set", "duration_s=0.1", "--grid", "speed_kmh=40,-40"], "speed_kmh = -40.0: ConstantSpeed.speed must be finite and > 0"),
    "sweep vehicle leaf": (["sweep", "--set", "duration_s=0.1", "--grid", "speed_kmh=40", "--grid", "vehicle.kzpp=1e6,2e6"],
                           "'vehicle.kzp'"),
    "sweep vehicle static": (["sweep", "--set", "duration_s=0.1", "--grid", "speed_kmh=40", "--grid", "vehicle.gear.pinion_teeth=21,22"],
                             "not a float leaf"),
    "sweep indicator": (["sweep", "--set", "duration_s=0.1", "--set", "indicators=impulse", "--grid", "speed_kmh=40"], "impulse"),
    "sweep channel": (["sweep", "--set", "duration_s=0.1", "--set", "channels=axle_acc", "--grid", "speed_kmh=40"], "axle_acc"),
    "sweep track": (["sweep", "--set", "duration_s=0.1", "--set", "track=cobbles", "--grid", "speed_kmh=40"], "cobbles"),
    "sweep scenario": (["sweep", "--set", "duration_s=0.1", "--set", "scenario=braking", "--grid", "speed_kmh=40"], "braking"),
    "sweep traction window": (["sweep", "--set", "scenario=traction", "--set", "duration_s=9", "--set", "window_s=9",
                               "--set", "traction_stable_s=1", "--set", "traction_time_s=2", "--grid", "spall_length_mm=0,4"],
                              "longer than the simulated time 3 s"),
    "sweep traction torque": (["sweep", "--set", "duration_s=0.1", "--set", "scenario=traction", "--grid", "motor_torque_nm=100,200"],
                              "motor_torque_nm applies"),
}


@pytest.mark.parametrize("case", list(SWEEP_REFUSALS))
def test_sweep_spec_errors_are_refused_before_anything_is_compiled(case, refusals):
    """A bad sweep spec is refused by the library's own validators before any of the
    package's programs is compiled (compiles logged): one line naming it as a spec error,
    exit 2, no store."""
    words = SWEEP_REFUSALS[case][1]
    rc, errors, compiled, files = refusals[case]
    assert rc == 2, errors
    assert len(errors) == 1 and words in errors[0] and "spec error" in errors[0], errors
    assert compiled == set(), compiled
    assert files == []


def test_every_leaf_of_the_vehicle_is_a_scalar():
    """`Vehicle().leaf_paths()` names every leaf, each a scalar (what a sweep's
    'vehicle.<field>' key may vary)."""
    import jax
    import numpy as np

    import railgear_jax as rg

    v = rg.Vehicle()
    leaves = jax.tree_util.tree_leaves(v)
    assert len(leaves) == len(v.leaf_paths()) and all(np.ndim(x) == 0 for x in leaves)


def _api_message(call) -> str:
    with pytest.raises(ValueError) as e:
        call()
    return str(e.value)


def _validate(**kw):
    import railgear_jax as rg
    from railgear_jax.simulation import validate_inputs

    spall = kw.pop("spall", None)
    scenario = kw.pop("scenario", rg.ConstantSpeed(speed=60 / 3.6, duration=0.05))
    settings = {"sample_rate": 10_000.0, "dt": 2e-5, **kw}
    return lambda: validate_inputs(rg.Vehicle(), scenario, spall, **settings)


def _same_refusal_cases():
    import railgear_jax as rg
    from railgear_jax.gear import Spall

    kmh = 1 / 3.6
    return {
        "spall too deep": (["--spall-length-mm", "5", "--spall-depth-mm", "9"], "--spall-depth-mm",
                           _validate(spall=Spall(5e-3, 4e-3, 9e-3))),
        "spall too deep on the gear": (["--spall-length-mm", "5", "--spall-on", "gear", "--spall-depth-mm", "9"],
                                       "--spall-depth-mm", _validate(spall=Spall(5e-3, 4e-3, 9e-3, on="gear"))),
        "no such tooth": (["--spall-length-mm", "5", "--spall-tooth", "22"], "--spall-tooth",
                          _validate(spall=Spall(5e-3, 4e-3, 4e-3, tooth=22))),
        "spall off the flank": (["--spall-length-mm", "5", "--spall-width-mm", "20"], "--spall-width-mm",
                                _validate(spall=Spall(5e-3, 20e-3, 4e-3))),
        "step past the stability limit": (["--dt-s", "1.5e-4", "--sample-rate-hz", "3333.3333333333"], "--dt-s",
                                          _validate(dt=1.5e-4, sample_rate=3333.3333333333)),
        "sample rate below twice the mesh frequency": (["--sample-rate-hz", "1500"], "--sample-rate-hz",
                                                       _validate(sample_rate=1500.0)),
        "held torque above the motor curve": (
            ["--speed-kmh", "150", "--motor-torque-nm", "800"], "--motor-torque-nm",
            _validate(scenario=rg.ConstantSpeed(speed=150 * kmh, duration=0.05, motor_torque=800.0)),
        ),
        "unknown track": (["--track", "cobblestones"], "--track", _validate(track="cobblestones")),
    }


@pytest.mark.parametrize("case", [
    "spall too deep", "spall too deep on the gear", "no such tooth", "spall off the flank",
    "step past the stability limit", "sample rate below twice the mesh frequency",
    "held torque above the motor curve", "unknown track",
])
def test_the_cli_and_the_api_refuse_with_the_same_message(case, tmp_path, capsys):
    """The command line refuses a bad value with the library's own message (under the flag),
    the one `validate_inputs` raises for the same objects."""
    flags, flag, api = _same_refusal_cases()[case]
    base = ["simulate", "--duration", "0.05", "--out", str(tmp_path / "x.nc")]
    argv = base + (flags if "--speed-kmh" in flags else ["--speed-kmh", "60", *flags])
    assert cli.main(argv) == 2
    line = capsys.readouterr().err.strip()
    assert line == f"railgear simulate: error: {flag}: {_api_message(api)}"


def test_the_tvms_cli_and_the_api_refuse_with_the_same_message(tmp_path, capsys):
    """`railgear tvms` refuses a spall with `validate_spalls`' message (GearPair())."""
    from railgear_jax.gear import GearPair, Spall, validate_spalls

    json_path = str(tmp_path / "c.json")
    for flags, flag, spall in (
        (["--spall-depth-mm", "9"], "--spall-depth-mm", Spall(5e-3, 4e-3, 9e-3)),
        (["--on", "gear", "--tooth", "133"], "--tooth", Spall(5e-3, 4e-3, 4e-3, tooth=133, on="gear")),
        (["--spall-position-mm", "59"], "--spall-width-mm/--spall-position-mm", Spall(5e-3, 4e-3, 4e-3, 59e-3)),
    ):
        assert cli.main(["tvms", "--spall-length-mm", "5", *flags, "--json", json_path]) == 2
        line = capsys.readouterr().err.strip()
        assert line == f"railgear tvms: error: {flag}: {_api_message(lambda: validate_spalls(GearPair(), (spall,)))}"


@pytest.mark.parametrize("on", ["pinion", "gear"])
def test_the_cli_spall_check_is_the_librarys(on):
    """On a grid of sizes and positions that crosses every limit, `railgear tvms` refuses
    exactly the spalls `validate_spalls` refuses, with the same message."""
    from railgear_jax.cli import _tvms
    from railgear_jax.cli import CliError
    from railgear_jax.gear import GearPair, Spall
    from railgear_jax.gear import validate_spalls

    pair = GearPair()
    g = getattr(pair, on)
    sap, tip = float(pair.start_of_active_profile(on)), float(g.tip_radius)
    parser = cli.build_parser()
    refused = 0
    for length in (5e-3, 0.069, 0.07):
        for width in (1e-3, 4e-3, 2 * (tip - float(g.pitch_radius)) * 1.01):
            for depth in (1e-3, 6.2e-3, 6.6e-3):
                for pos in (None, sap + 0.4e-3, tip - 1.5e-3):
                    mm = [x * 1e3 for x in (length, width, depth)] + [None if pos is None else pos * 1e3]
                    si = [None if x is None else x * 1e-3 for x in mm]  # as the command line converts
                    try:
                        validate_spalls(pair, (Spall(*si, 0, on),))
                        lib = None
                    except ValueError as e:
                        lib = str(e)
                    argv = ["tvms", "--spall-length-mm", repr(mm[0]), "--spall-width-mm", repr(mm[1]),
                            "--spall-depth-mm", repr(mm[2]), "--on", on, "--json", "c.json"]
                    if pos is not None:
                        argv += ["--spall-position-mm", repr(mm[3])]
                    try:
                        _tvms.validate_arguments(parser.parse_args(argv))
                        got = None
                    except CliError as e:
                        got = str(e).split(": ", 1)[1]
                    assert got == lib, (length, width, depth, pos)
                    refused += lib is not None
    assert 0 < refused < 81


def test_main_after_jax_has_started_keeps_its_devices(tmp_path):
    """`railgear_jax.cli.main` called from a program whose JAX already runs (one CPU device,
    in a fresh process): the command runs on that device instead of failing on the device
    count it would otherwise choose; its result is written."""
    import subprocess
    import sys

    out = tmp_path / "case.json"
    probe = (
        "import sys, jax\n"
        "jax.numpy.ones(1).block_until_ready()\n"
        "from railgear_jax.cli import main\n"
        "rc = main(['tvms', '--spall-length-mm', '12', '--json', sys.argv[1], '--points-per-mesh', '16'])\n"
        "print(rc, jax.local_device_count())"
    )
    r = subprocess.run([sys.executable, "-c", probe, str(out)], capture_output=True, text=True, timeout=300)
    assert r.stdout.split()[-2:] == ["0", "1"], r.stderr[-2000:]
    assert out.exists()
