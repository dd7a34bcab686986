"""Bad input on the command line: exit status 2, one line on stderr naming the parameter, no
traceback, and nothing computed (each case answers within seconds, long before a run could
finish; output paths are refused before any model is built).

Most cases run in-process through `railgear_jax.cli.main` (fast); a few as a real process.
"""

import os
import subprocess
import sys
import time

import pytest

from railgear_jax import cli

FAST_S = 3.0  # an in-process refusal takes milliseconds; a simulation compiles for 10+ s


def _sim(*extra, out="OUT/x.nc"):
    args = ["simulate", "--speed-kmh", "60", "--duration", "0.05"]
    return args + list(extra) + (["--out", out] if out is not None else [])


SIMULATE_CASES = {
    # silently wrong before: a negative or NaN spall ran a healthy gear
    "spall-length-negative": (_sim("--spall-length-mm", "-5"), "--spall-length-mm"),
    "spall-length-nan": (_sim("--spall-length-mm", "nan"), "--spall-length-mm"),
    "spall-length-inf": (_sim("--spall-length-mm", "inf"), "--spall-length-mm"),
    "spall-length-text": (_sim("--spall-length-mm", "four"), "--spall-length-mm"),
    "spall-length-over-face-width": (_sim("--spall-length-mm", "400"), "--spall-length-mm"),
    "spall-width-zero": (_sim("--spall-length-mm", "4", "--spall-width-mm", "0"), "--spall-width-mm"),
    "spall-depth-negative": (_sim("--spall-length-mm", "4", "--spall-depth-mm", "-1"), "--spall-depth-mm"),
    "spall-depth-too-deep": (_sim("--spall-length-mm", "4", "--spall-depth-mm", "40"), "--spall-depth-mm"),
    "spall-tooth-negative": (_sim("--spall-length-mm", "4", "--spall-tooth", "-1"), "--spall-tooth"),
    "spall-tooth-past-last": (_sim("--spall-length-mm", "4", "--spall-tooth", "22"), "--spall-tooth"),
    "spall-tooth-without-spall": (_sim("--spall-tooth", "3"), "--spall-tooth"),
    "spall-on-unknown": (_sim("--spall-length-mm", "4", "--spall-on", "wheel"), "--spall-on"),
    "spall-wheelset-5": (_sim("--spall-length-mm", "4", "--spall-wheelset", "5"), "--spall-wheelset"),
    "spall-wheelset-0": (_sim("--spall-length-mm", "4", "--spall-wheelset", "0"), "--spall-wheelset"),
    "speed-zero": (["simulate", "--speed-kmh", "0", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-negative": (["simulate", "--speed-kmh", "-60", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-text": (["simulate", "--speed-kmh", "fast", "--out", "OUT/x.nc"], "--speed-kmh"),
    "speed-and-traction": (_sim("--traction"), "--traction"),
    "start-speed-nan": (["simulate", "--start-speed-kmh", "nan", "--out", "OUT/x.nc"], "--start-speed-kmh"),
    "start-speed-with-constant-speed": (_sim("--start-speed-kmh", "20"), "--start-speed-kmh"),
    "duration-zero": (_sim("--duration", "0"), "--duration"),
    "duration-negative-exponent": (_sim("--duration", "-1e-1"), "--duration"),
    # "--dt -2e-5" is read as a (negative) value, not as an unknown option
    "dt-negative-exponent": (_sim("--dt", "-2e-5"), "--dt"),
    "dt-nan": (_sim("--dt", "nan"), "--dt"),
    "sample-rate-zero": (_sim("--sample-rate", "0"), "--sample-rate"),
    "sample-rate-below-mesh": (_sim("--sample-rate", "100"), "--sample-rate-hz"),
    "seed-negative": (_sim("--seed", "-1"), "--seed"),
    "seed-text": (_sim("--seed", "abc"), "--seed"),
    "seed-too-big": (_sim("--seed", str(2**70)), "--seed"),
    # silently ignored before: a traction run follows the motor curve
    "motor-torque-in-traction": (["simulate", "--motor-torque", "500", "--out", "OUT/x.nc"], "--motor-torque"),
    "motor-torque-nm-in-traction": (["simulate", "--traction", "--motor-torque-nm", "500", "--out", "OUT/x.nc"], "--motor-torque-nm"),
    "motor-torque-nan": (_sim("--motor-torque-nm", "nan"), "--motor-torque-nm"),
    "track-unknown": (_sim("--track", "cobblestones"), "--track"),
    "solver-unknown": (_sim("--solver", "euler"), "--solver"),
    "out-missing": (_sim(out=None), "--out"),
    "unknown-flag": (_sim("--speed", "60"), "--speed"),
}

OUTPUT_CASES = {
    "out-in-missing-directory": (_sim(out="/nonexistent/dir/x.nc"), "--out"),
    "out-is-a-directory": (_sim(out="OUT"), "--out"),
    "out-in-proc": (_sim(out="/proc/x.nc"), "--out"),
    "out-parent-is-a-file": (_sim(out="OUT/file.txt/x.nc"), "--out"),
    "plot-in-missing-directory": (_sim("--plot", "/nonexistent/p.png"), "--plot"),
    "plot-unknown-suffix": (_sim("--plot", "OUT/p.txt"), "--plot"),
    "plot-is-out": (_sim("--plot", "OUT/x.nc"), "--plot"),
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


def _fill(argv, tmp_path):
    (tmp_path / "file.txt").write_text("not a directory")
    return [a.replace("OUT", str(tmp_path)) for a in argv]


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
    _assert_refused(capsys, _fill(argv, tmp_path), name, time.perf_counter())
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize("argv,name", list(OUTPUT_CASES.values()), ids=list(OUTPUT_CASES))
def test_output_paths_are_checked_before_any_work(argv, name, tmp_path, capsys):
    before = sorted(p.name for p in tmp_path.iterdir()) + ["file.txt"]
    _assert_refused(capsys, _fill(argv, tmp_path), name, time.perf_counter())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(before)), "a refused command left files"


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


def test_the_cli_step_limit_is_the_default_vehicles():
    """The command line's jax-free step refusal uses the limit `max_stable_step(Vehicle())` computes."""
    import railgear_jax as rg
    from railgear_jax._defaults import DEFAULT_VEHICLE_MAX_STABLE_STEP

    assert DEFAULT_VEHICLE_MAX_STABLE_STEP == pytest.approx(rg.max_stable_step(rg.Vehicle()), rel=1e-3)
    assert DEFAULT_VEHICLE_MAX_STABLE_STEP <= rg.max_stable_step(rg.Vehicle())


def test_an_unstable_cli_step_is_refused_without_jax(tmp_path):
    import subprocess
    import sys
    import time

    probe = "import sys; from railgear_jax.cli import main; rc = main(sys.argv[1:]); print(rc, 'jax' in sys.modules)"
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", probe, "simulate", "--speed-kmh", "60", "--duration", "0.1", "--dt", "1.5e-4",
         "--sample-rate", "3333.3333333333", "--out", str(tmp_path / "x.nc")],
        capture_output=True, text=True, timeout=60,
    )
    assert out.stdout.split() == ["2", "False"]
    err = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and "--dt-s" in err[0] and "stability limit" in err[0]
    assert time.perf_counter() - t0 < 5.0 and not (tmp_path / "x.nc").exists()


JAX_FREE_REFUSALS = {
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
}


@pytest.mark.parametrize("argv,words", list(JAX_FREE_REFUSALS.values()), ids=list(JAX_FREE_REFUSALS))
def test_argument_errors_are_refused_without_jax(argv, words, tmp_path):
    """Each argument error the model would refuse is refused before JAX is imported (a fresh
    process): one line naming it, exit 2, no output file."""
    import subprocess
    import sys

    out = {"simulate": ["--out", "x.nc"], "tvms": ["--json", "x.json"], "identify": [], "sweep": ["--out", "store"]}[argv[0]]
    probe = "import sys; from railgear_jax.cli import main; rc = main(sys.argv[1:]); print(rc, 'jax' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", probe, *argv, *out], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert p.stdout.split() == ["2", "False"], p.stderr
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and words in err[0], p.stderr
    assert list(tmp_path.iterdir()) == []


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


@pytest.mark.parametrize("argv,words", list(SWEEP_REFUSALS.values()), ids=list(SWEEP_REFUSALS))
def test_sweep_spec_errors_are_refused_before_anything_is_compiled(argv, words, tmp_path):
    """A bad sweep spec is refused by the library's own validators (so JAX may be imported)
    before any program of the library is compiled (a fresh process): one line naming it,
    exit 2, no store. Only op-by-op primitives may have been compiled, no function of the
    library's source."""
    import json
    import pathlib
    import re
    import subprocess
    import sys

    import railgear_jax

    probe = (
        "import sys, jax, jax.numpy as jnp\n"
        "names = []\n"
        "jax.monitoring.register_event_duration_secs_listener(lambda e, d, **kw: names.append(str(kw.get('fun_name')))"
        " if e == '/jax/core/compile/backend_compile_duration' else None)\n"
        "from railgear_jax.cli import main\n"
        "rc = main(sys.argv[1:])\n"
        "print(rc, json.dumps([n.removeprefix('jit(').removesuffix(')') for n in names]))\n"
    )
    probe = probe.replace("import sys,", "import sys, json,")
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", probe, *argv, "--out", "store"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    rc, compiled = p.stdout.split(" ", 1)
    library = set()
    for f in pathlib.Path(railgear_jax.__file__).parent.rglob("*.py"):
        library.update(re.findall(r"^\s*def (\w+)", f.read_text(), flags=re.MULTILINE))
    programs = [n for n in json.loads(compiled) if n in library or n == "<lambda>"]
    assert rc == "2" and programs == [], (p.stdout, p.stderr)
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and words in err[0] and "spec error" in err[0], p.stderr
    assert list(tmp_path.iterdir()) == []
    assert time.perf_counter() - t0 < 60.0  # an interpreter and JAX's start; no simulation


def test_the_cli_geometry_is_the_default_vehicles():
    """The numbers the jax-free checks use are what the library computes for `GearPair()` and
    `Vehicle()`, and the built-in track names are the registry's."""
    import railgear_jax as rg
    from railgear_jax._catalog import TRACK_SPECTRUM_NAMES
    from railgear_jax._defaults import DEFAULT_GEAR_GEOMETRY, DEFAULT_VEHICLE_MESH_HZ_PER_SPEED
    from railgear_jax.vehicle import mesh_frequency

    pair = rg.GearPair()
    assert DEFAULT_GEAR_GEOMETRY["face_width"] == pytest.approx(float(pair.face_width), rel=1e-12)
    for on in ("pinion", "gear"):
        g, stored = getattr(pair, on), DEFAULT_GEAR_GEOMETRY[on]
        assert stored["teeth"] == g.teeth
        for name in ("pitch_radius", "tip_radius", "base_radius", "half_base_angle"):
            assert stored[name] == pytest.approx(float(getattr(g, name)), rel=1e-12), (on, name)
        assert stored["start_of_active_profile"] == pytest.approx(float(pair.start_of_active_profile(on)), rel=1e-12)
    assert DEFAULT_VEHICLE_MESH_HZ_PER_SPEED == pytest.approx(float(mesh_frequency(rg.Vehicle(), 1.0)), rel=1e-12)
    assert set(TRACK_SPECTRUM_NAMES) <= set(rg.TRACK_SPECTRA)


def test_the_catalog_is_the_registries():
    """The plain-data names a spec is checked against before JAX starts are the registries':
    the leaves of `Vehicle()` (every one a scalar), the built-in indicators and channels, and
    each built-in scenario's settings and simulated time (the sum of `ScenarioFacts.duration`)."""
    import jax
    import numpy as np

    import railgear_jax as rg
    from railgear_jax import _catalog
    from railgear_jax.signal._registry import PAPER_INDICATORS
    from railgear_jax.simulation import SIGNALS

    v = rg.Vehicle()
    assert _catalog.vehicle_leaf_paths() == v.leaf_paths()
    leaves = jax.tree_util.tree_leaves(v)
    assert len(leaves) == len(v.leaf_paths()) and all(np.ndim(x) == 0 for x in leaves)
    assert set(_catalog.INDICATOR_NAMES) <= set(rg.INDICATORS) and PAPER_INDICATORS == _catalog.PAPER_INDICATORS
    assert _catalog.CHANNEL_UNITS == {n: s.unit for n, s in SIGNALS.items() if s.per_wheelset}
    settings = {"stable_time": 1.25, "traction_time": 2.5, "ramp_time": 0.5, "duration": 0.75, "motor_torque": 300.0}
    for name, facts in _catalog.SCENARIO_FACTS.items():
        cls = rg.SCENARIOS[name]
        assert facts.settings == tuple(cls.settings_defaults), name
        scenario = cls.from_settings(10.0, {k: settings[k] for k in facts.settings})
        assert scenario.duration == sum(settings[k] for k in facts.duration), name


def test_the_cli_drive_limits_are_the_librarys():
    """The traction run's speed bound and the held-torque refusal the command line computes
    from `Vehicle()`'s stored drive numbers equal the library's on `Vehicle()` itself."""
    import railgear_jax as rg
    from railgear_jax._defaults import DEFAULT_VEHICLE_DRIVE
    from railgear_jax._traction_limits import full_traction_speed_bound, held_torque_problem

    v = rg.Vehicle()
    assert DEFAULT_VEHICLE_DRIVE["ratio_per_radius"] == pytest.approx(v.ratio / float(v.wheel_radius), rel=1e-12)
    assert DEFAULT_VEHICLE_DRIVE["equivalent_mass"] == pytest.approx(float(v.total_mass + v.rotating_equivalent_mass), rel=1e-12)
    assert DEFAULT_VEHICLE_DRIVE["max_torque"] == float(v.motor_max_torque)
    assert DEFAULT_VEHICLE_DRIVE["max_power"] == float(v.motor_max_power)
    for v0, t in ((10 / 3.6, 20.0), (68 / 3.6, 2.5), (5.0, 0.0)):
        lib = rg.TractionRun(start_speed=v0, traction_time=t).max_speed_bound(v)
        assert full_traction_speed_bound(v0, t, **DEFAULT_VEHICLE_DRIVE) == pytest.approx(lib, rel=1e-12)
    drive = {k: x for k, x in DEFAULT_VEHICLE_DRIVE.items() if k != "equivalent_mass"}
    refused = 0
    for speed, torque in ((60 / 3.6, 700.0), (60 / 3.6, 800.0), (150 / 3.6, 300.0), (150 / 3.6, 320.0)):
        try:
            rg.ConstantSpeed(speed=speed, duration=0.1, motor_torque=torque).validate(v)
            lib = None
        except ValueError as e:
            lib = str(e)
        cli = held_torque_problem(torque, speed, **drive)
        assert lib == (None if cli is None else f"ConstantSpeed.motor_torque {cli}"), (speed, torque)
        refused += lib is not None
    assert refused == 2


@pytest.mark.parametrize("on", ["pinion", "gear"])
def test_the_cli_spall_check_is_the_librarys(on):
    """On a grid of sizes and positions that crosses every limit, the command line's check
    (stored geometry, NumPy) refuses exactly the spalls `validate_spalls` (the pair's own
    geometry, JAX) refuses, with the same message."""
    from railgear_jax.cli._common import default_spall_problem
    from railgear_jax.gear import GearPair, Spall
    from railgear_jax.gear._spall import validate_spalls

    pair = GearPair()
    g = getattr(pair, on)
    sap, tip = float(pair.start_of_active_profile(on)), float(g.tip_radius)
    refused = 0
    for length in (5e-3, 0.069, 0.07):
        for width in (1e-3, 4e-3, 2 * (tip - float(g.pitch_radius)) * 1.01):
            for depth in (1e-3, 6.2e-3, 6.6e-3):
                for pos in (None, sap + 0.4e-3, tip - 1.5e-3):
                    try:
                        validate_spalls(pair, (Spall(length, width, depth, pos, 0, on),))
                        lib = None
                    except ValueError as e:
                        lib = str(e)
                    cli = default_spall_problem(length=length, width=width, depth=depth, tooth=0, on=on, position=pos)
                    assert cli == lib, (length, width, depth, pos)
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
