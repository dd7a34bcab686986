"""The drive test (`identify(wheelset="auto")`): its detection threshold holds the false alarms of
a healthy record at 5 % over all the drives tested (by the chi-bar-squared law and by Monte
Carlo), the drive reported is the detected one of largest D(0), and the result's JSON carries
the drive and every drive's test. No model is compiled here (the fit is in test_identify.py)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from _many_stand_in import stand_in_fit
from _shared import record

import railgear_jax as rg
from railgear_jax.identification import (
    FAMILY_LEVEL,
    build_problem,
    check_wheelset,
    detection_threshold,
)


def _false_alarm(c: float, m: int) -> float:
    """P(any of m independent 0.5 chi2_0 + 0.5 chi2_1 draws > c): the chi2_1 tail is erfc(sqrt(c/2))."""
    return 1.0 - (1.0 - 0.5 * math.erfc(math.sqrt(c / 2.0))) ** m


def test_one_drive_keeps_the_boundary_tests_threshold():
    """m = 1: the 5 % level of 0.5 chi2_0 + 0.5 chi2_1 is the chi2_1 90 % quantile, 2.7055."""
    assert round(detection_threshold(1), 2) == 2.71
    assert math.isclose(detection_threshold(1), 2.705543454095404, rel_tol=1e-9)  # chi2_1 0.90 quantile (tables)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_family_wise_false_alarms_are_five_percent_by_the_formula(m):
    assert math.isclose(_false_alarm(detection_threshold(m), m), FAMILY_LEVEL, rel_tol=1e-9)
    if m > 1:  # the one-drive threshold over m drives would alarm more often
        assert _false_alarm(detection_threshold(1), m) > 1.5 * FAMILY_LEVEL


def test_four_drives_threshold_by_monte_carlo():
    """10^6 healthy records of four independent chi-bar-squared statistics: the share with any
    drive above detection_threshold(4) (4.99) is 5 % within 4 standard errors."""
    assert round(detection_threshold(4), 2) == 4.99
    rng = np.random.default_rng(20)
    n, m = 1_000_000, 4
    d = np.where(rng.random((n, m)) < 0.5, 0.0, rng.standard_normal((n, m)) ** 2)
    rate = float(np.mean((d > detection_threshold(m)).any(axis=1)))
    se = math.sqrt(FAMILY_LEVEL * (1 - FAMILY_LEVEL) / n)
    assert abs(rate - FAMILY_LEVEL) < 4 * se, rate
    assert float(np.mean((d > detection_threshold(1)).any(axis=1))) > 0.15  # 1 - 0.95^4 = 0.185


@pytest.mark.parametrize("bad", [5, 0, "x", "5", True, 2.5, float("nan"), None])
def test_bad_wheelsets_are_refused_with_what_is_allowed(bad):
    with pytest.raises(ValueError, match=r"wheelset must be 'auto' or a drive number 1\.\.4, got"):
        check_wheelset(bad)


def test_wheelsets_accepted():
    assert [check_wheelset(w) for w in ("auto", "AUTO", 3, 3.0, "2", np.int64(4))] == ["auto", "auto", 3, 3, 2, 4]


def _fake(d0: dict, given: bool = False):
    """identify's combination of per-drive results whose D(0) are `d0` ({drive: D(0)})."""
    from railgear_jax.identification import _drives

    p = build_problem(record(duration=0.4), rg.Vehicle())
    windows = {"n_window": 1}
    res = {}
    for k, d in d0.items():
        r = stand_in_fit([p], None, starts=(), profile_points=5, windows=windows)[0]
        res[k] = dataclasses.replace(r, detection_statistic=d, estimate={"length": 1e-3 * k},
                                     interval_95={"length": (0.5e-3 * k, 2e-3 * k)}, wall_s=0.5)
    return _drives.combine(res, given)


def test_the_detected_drive_of_largest_statistic_is_reported():
    r = _fake({1: 3.5, 2: 40.0, 3: 6.0, 4: float("nan")})
    assert r.wheelset == 2 and r.detected and r.estimate["length"] == 2e-3
    assert [r.drives[k].detected for k in (1, 2, 3, 4)] == [False, True, True, False]  # 3.5 < 4.99 < 6.0
    assert r.wall_s == 2.0  # the record's share: all its drives


def test_no_drive_detected_reports_none_and_the_largest_statistic():
    assert 3.0 < detection_threshold(2) < 4.5  # 3.82 with two drives tested
    assert _fake({1: 1.0, 3: 4.5}).wheelset == 3
    r = _fake({1: 1.0, 3: 3.0})  # 3.0 would be detected with one drive tested (2.71), not with two
    assert r.wheelset is None and not r.detected and r.estimate["length"] == 3e-3
    r = _fake({2: 0.5}, given=True)  # wheelset=2 given: named, not detected
    assert r.wheelset == 2 and not r.detected and list(r.drives) == [2]


def test_the_json_names_the_drive_and_every_drives_test():
    out = json.loads(json.dumps(_fake({1: 3.5, 2: 40.0, 4: 0.0}).to_json()))
    assert out["wheelset"] == 2 and set(out["drives"]) == {"1", "2", "4"}
    for k, t in out["drives"].items():
        assert set(t) == {"detected", "detection_statistic", "estimate_mm", "interval_95_mm"}
        assert isinstance(t["detected"], bool) and isinstance(t["detection_statistic"], float)
        assert math.isclose(t["estimate_mm"]["length"], float(k)) and t["interval_95_mm"]["length"] == [0.5 * int(k), 2.0 * int(k)]
    assert out["drives"]["2"]["detected"] and not out["drives"]["1"]["detected"]
    assert out["estimate_mm"] == out["drives"]["2"]["estimate_mm"] and out["detected"] is True
    none = _fake({1: 1.0, 2: 0.0}).to_json()
    assert none["wheelset"] is None and json.loads(json.dumps(none))["wheelset"] is None


def test_auto_tests_the_drives_whose_housings_the_record_holds():
    """A record of housings 1 and 3 gives two problems, each with its own drive and housing (data),
    which one batch may hold (the same batch key)."""
    from railgear_jax.identification import _identify, _problem

    rec = record(duration=0.4, n_h=2).assign_coords(wheelset=[1, 3])
    build = {"wheelset": "auto", "unknowns": ("length",), "nuisance": (), "housings": None, "channels": None,
             "orders": None, "fixed": None, "iterations": 1, "dt": 2e-5, "points_per_mesh": 64}
    sets = _identify.build_problems(rec, rg.Vehicle(), build)
    assert list(sets) == [1, 3]
    assert [int(p.drive) for p in sets.values()] == [0, 2]
    assert [list(p.housings) for p in sets.values()] == [[0, 0], [2, 2]]  # z and x of the drive's housing
    assert len({_problem.batch_key(p.settings) for p in sets.values()}) == 1
    both = _identify.build_problems(rec, rg.Vehicle(), {**build, "housings": "all"})
    assert [list(p.housings) for p in both.values()] == [[0, 2, 0, 2]] * 2
    with pytest.raises(rg.RecordError, match="not housing 2"):
        _identify.build_problems(rec, rg.Vehicle(), {**build, "wheelset": 2})


def test_the_command_tests_every_drive_by_default_and_writes_the_drive_found(tmp_path, capsys, monkeypatch):
    """`railgear identify` without --wheelset asks for "auto" and writes RESULT.json's `wheelset` and
    `drives` (the fit replaced by the combination of fixed per-drive results)."""
    from railgear_jax import cli
    from railgear_jax.identification import _identify

    path = tmp_path / "r.nc"
    record(duration=0.4, n_h=2).assign_coords(wheelset=[1, 3]).to_netcdf(path)
    asked = []

    def fake(rec, vehicle, *, wheelset, **kw):
        asked.append(wheelset)
        return _fake({1: 1.0, 3: 40.0} if wheelset == "auto" else {wheelset: 40.0}, given=wheelset != "auto")

    monkeypatch.setattr(_identify, "identify", fake)
    assert cli.main(["identify", str(path), "--out", str(tmp_path / "a.json")]) == 0
    out = json.loads((tmp_path / "a.json").read_text())
    assert asked == ["auto"] and out["wheelset"] == 3 and set(out["drives"]) == {"1", "3"}
    text = capsys.readouterr().out
    assert "spalled drive: 3" in text and "threshold 3.82" in text
    assert cli.main(["identify", str(path), "--wheelset", "3", "--out", str(tmp_path / "b.json")]) == 0
    out = json.loads((tmp_path / "b.json").read_text())
    assert asked[-1] == 3 and out["wheelset"] == 3 and list(out["drives"]) == ["3"]
    assert cli.main(["identify", str(path), "--wheelset", "2", "--out", str(tmp_path / "c.json")]) == 2
    assert "not housing 2" in capsys.readouterr().err and not (tmp_path / "c.json").exists()
