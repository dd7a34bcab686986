"""The robustness study: the calibration's gradient against central differences, the calibrated
vehicle against the defaults and the ranges, the calibrated sizes against the paper's, and the
study's files, resume and refusals on a small configuration."""

from __future__ import annotations

import csv
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import railgear_jax as rg
from railgear_jax import ASSUMPTIONS, Vehicle, cli
from railgear_jax.study.findings import (
    CALIBRATED,
    CALIBRATED_NAMES,
    CONSTANT_FORM,
    FINDINGS,
    GLOBAL_FINDINGS,
    PAPER_FORM_FINDINGS,
    SPAN_FINDINGS,
    calibration_loss,
    carried_targets,
    loss_function,
    paper_form,
    to_free,
)
from railgear_jax.study.reproduce import StudyConfig
from railgear_jax.study.robustness import (
    CALIBRATION_COLUMNS,
    COMPARISON_COLUMNS,
    GLOBAL_COLUMNS,
    SENSITIVITY_COLUMNS,
    RobustnessConfig,
)

#: A window of the paper form short enough for the default suite (the gradient's code path
#: is the calibration's; the window's length only changes the cost).
TINY_FORM = {"stable": 0.02, "traction": 0.04, "record": 0.03}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _free_defaults():
    return to_free(jnp.array([ASSUMPTIONS[n].value for n in CALIBRATED_NAMES]), CALIBRATED_NAMES)


@pytest.mark.slow
def test_the_calibration_gradient_equals_central_differences():
    """jax.value_and_grad of the calibration loss (reverse mode through the default integrator,
    the sigmoid map and the hinge) against central differences in one free coordinate."""
    targets = carried_targets(np.full(5, 1.1) * np.asarray(jax.jit(lambda v: paper_form(v, **TINY_FORM))(Vehicle())))
    f = loss_function(CALIBRATED_NAMES, targets, **TINY_FORM)
    u0 = _free_defaults()
    (_, _), g = jax.jit(jax.value_and_grad(f, has_aux=True))(u0)
    i, h = CALIBRATED_NAMES.index("coupling_torsional_stiffness"), 1e-4
    loss = jax.jit(lambda u: f(u)[0])
    e = jnp.zeros_like(u0).at[i].set(h)
    fd = (loss(u0 + e) - loss(u0 - e)) / (2 * h)
    assert float(g[i]) != 0.0
    assert abs(float(g[i]) - float(fd)) <= 1e-4 * abs(float(fd)), (float(g[i]), float(fd))


def test_calibrated_vehicle_differs_from_the_default_only_in_the_calibrated_fields_within_their_ranges():
    cal, ref = Vehicle.calibrated_to_paper(), Vehicle()
    assert set(CALIBRATED) == set(CALIBRATED_NAMES)
    changed = {p for p in ref.leaf_paths() if not np.array_equal(np.asarray(_get(cal, p)), np.asarray(_get(ref, p)))}
    fields = {f.split(".", 1)[1] for n in CALIBRATED for f in ASSUMPTIONS[n].paths if f.startswith("Vehicle.")}
    assert changed == fields
    for n, x in CALIBRATED.items():
        a = ASSUMPTIONS[n]
        assert a.low <= x <= a.high, (n, x, a.low, a.high)
        assert x != a.value, n


def _get(obj, path):
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.slow
def test_the_calibrated_vehicle_is_closer_to_the_papers_sizes_than_the_defaults():
    """On the paper-sized short form, evaluated afresh: a lower loss, and each of the two
    crest-factor changes nearer its carried target."""
    form = jax.jit(paper_form)
    y0, y1 = np.asarray(form(Vehicle())), np.asarray(form(Vehicle.calibrated_to_paper()))
    t = carried_targets(y0)
    assert float(calibration_loss(y1, t)) < float(calibration_loss(y0, t))
    for k in (0, 4):
        assert abs(y1[k] - t[k]) < abs(y0[k] - t[k]), (k, y0[k], y1[k], t[k])


# ---- the study's files on a small configuration ----------------------------------------------
# (slow: compiling the forward-mode pass and two reproduce runs took 2.6-8 minutes on 2 shared cores)

#: The constant-speed global form on the sweep tests' smallest window (0.05 s at 70 km/h).
TINY_GLOBAL = dataclasses.replace(CONSTANT_FORM, settings=(("duration_s", 0.05), ("window_s", 0.04)))
TINY = RobustnessConfig(
    names=("coupling_torsional_stiffness", "face_width"),
    form=tuple(TINY_FORM.items()),
    global_points=2,
    global_forms=(TINY_GLOBAL,),
    study=StudyConfig(lengths_mm=(0.0, 20.0), start_speed_kmh=68.0, stable_time=0.1, traction_time=0.3,
                      last_s=0.2, window_s=0.1, skip_s=0.1, fig13_length_mm=20.0),
)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness")
    jax.config.update("jax_enable_x64", True)
    rg.robustness(out, TINY, progress=False)
    return out


def _rows(path):
    with open(path, newline="") as fh:
        r = csv.DictReader(fh)
        return r.fieldnames, list(r)


@pytest.mark.slow
def test_the_study_writes_its_tables_with_their_columns(study):
    cols, sens = _rows(study / "sensitivities.csv")
    assert tuple(cols) == SENSITIVITY_COLUMNS
    assert {r["finding"] for r in sens} == set(PAPER_FORM_FINDINGS) | set(SPAN_FINDINGS)
    for key in {r["finding"] for r in sens}:
        mine = [r for r in sens if r["finding"] == key]
        assert [int(r["rank"]) for r in mine] == [1, 2]
        assert abs(float(mine[0]["scaled_sensitivity"])) >= abs(float(mine[1]["scaled_sensitivity"]))
        assert (study / f"tornado_{key}.png").read_bytes()[:8] == PNG_MAGIC
    cols, cal = _rows(study / "calibration.csv")
    assert tuple(cols) == CALIBRATION_COLUMNS
    for r in cal:
        d = (float(r["calibrated"]) - float(r["default"])) / (float(r["high"]) - float(r["low"]))
        assert float(r["range_distance"]) == pytest.approx(d, rel=1e-12)
        assert float(r["calibrated"]) == CALIBRATED[r["assumption"]]
    assert json.loads((study / "calibration.json").read_text())["names"] == list(CALIBRATED_NAMES)
    cols, glob = _rows(study / "global.csv")
    assert tuple(cols) == GLOBAL_COLUMNS
    assert {r["finding"] for r in glob} == set(GLOBAL_FINDINGS) and {int(r["points"]) for r in glob} == {2}
    assert (study / "global_indices.png").read_bytes()[:8] == PNG_MAGIC
    cols, comp = _rows(study / "comparison.csv")
    assert tuple(cols) == COMPARISON_COLUMNS
    assert [r["finding"] for r in comp] == list(FINDINGS)
    across = {r["finding"]: r["holds across the plausible ranges? (first order)"] for r in comp}
    assert set(across.values()) <= {"yes", "no", "depends", "not measurable here", "not measured (no short form)"}
    assert {k for k, v in across.items() if v != "not measured (no short form)"} <= set(PAPER_FORM_FINDINGS) | set(SPAN_FINDINGS)
    globally = {r["finding"]: r["holds across the plausible ranges? (global)"] for r in comp}
    for key in GLOBAL_FINDINGS:  # the fraction the global study's rows give
        mine = [r for r in glob if r["finding"] == key][0]
        assert globally[key] == f"{round(float(mine['holds_fraction']) * 2)} of 2 points"
    assert {globally[k] for k in FINDINGS if k not in GLOBAL_FINDINGS} == {"not measured (no global form)"}


@pytest.mark.slow
def test_a_finished_stage_is_not_recomputed(study, monkeypatch):
    calls = []

    def counted(name):
        def f(*a, **k):
            calls.append(name)
            raise AssertionError(f"{name} recomputed")
        return f

    for name in ("compute_sensitivities", "compute_calibration", "compute_global", "compute_comparison"):
        monkeypatch.setattr(f"railgear_jax.study.robustness._study.{name}", counted(name))
    before = {p.name: p.stat().st_mtime_ns for p in study.glob("*.csv")}
    rg.robustness(study, TINY, progress=False)
    assert calls == []
    assert {p.name: p.stat().st_mtime_ns for p in study.glob("*.csv")} == before


@pytest.mark.parametrize("out", ["/proc/railgear", "FILE", "FILE/sub"])
def test_a_bad_out_is_refused_before_any_work(out, tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    out = out.replace("FILE", str(tmp_path / "FILE"))
    assert cli.main(["robustness", "--quick", "--out", out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("railgear robustness: error: --out:"), err


def test_help_and_a_refused_out_import_no_jax(tmp_path):
    import subprocess
    import sys

    code = ("import sys\nfrom railgear_jax import cli\n"
            f"rc = [cli.main(['robustness', '--help']), cli.main(['robustness', '--quick', '--out', {str(tmp_path / 'f' / 'sub')!r}])]\n"
            "print(rc, 'jax' in sys.modules)")
    (tmp_path / "f").write_text("a file")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.stdout.strip().splitlines()[-1] == "[0, 2] False", (out.stdout, out.stderr)
    assert "--out" in out.stderr


def test_the_global_settings_are_checked_and_fingerprinted_by_value():
    import subprocess
    import sys

    with pytest.raises(ValueError, match=r"global_points must be an int >= 2 \(a Latin hypercube\), got 1"):
        RobustnessConfig(global_points=1)
    with pytest.raises(TypeError, match=r"global_forms must be a non-empty tuple of GlobalForm"):
        RobustnessConfig(global_forms=("span",))
    fp = RobustnessConfig().fingerprint("global_points", "global_seed", "global_forms")
    # a form's measure is a function: the fingerprint must not carry its address
    code = ("from railgear_jax.study.robustness import RobustnessConfig\n"
            "print(RobustnessConfig().fingerprint('global_points', 'global_seed', 'global_forms'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == fp
    assert TINY.fingerprint("global_points", "global_seed", "global_forms") != fp
    assert dataclasses.replace(TINY, global_forms=(CONSTANT_FORM,)).fingerprint("global_forms") != TINY.fingerprint("global_forms")
