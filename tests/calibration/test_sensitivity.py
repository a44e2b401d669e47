"""Sensitivity: the study's one-at-a-time ×/÷10 rule and Morris screening on responses with
known effects; reports written."""
import math
import os

import pytest

from dembpm import ParameterError
from dembpm.calibration import testfunctions as tf
from dembpm.calibration.evaluator import Evaluator
from dembpm.calibration.problem import FunctionProblem
from dembpm.calibration.report import sensitivity_report
from dembpm.calibration.sensitivity import morris, one_at_a_time
from dembpm.calibration.space import Parameter, ParameterSpace

SPACE = ParameterSpace([Parameter("E", "E", 1e8, 1e10, "Pa", log=True), Parameter("eb", "eb", 1e-4, 1e-2, log=True),
                        Parameter("w", "w", 0.1, 10.0, log=True), Parameter("dummy", "dummy", 0.0, 1.0)])
BASE = {"E": 5e8, "eb": 3.3e-3, "w": 1.0, "dummy": 0.5}


def evaluator(fun, tmp_path):
    return Evaluator(FunctionProblem(fun, SPACE), None, tmp_path / "s.sqlite")


def test_one_at_a_time_changes_and_flags(tmp_path):
    r = one_at_a_time(evaluator(tf.separable_response, tmp_path), BASE)
    rows = {(x["parameter"], x["direction"]): x for x in r.rows}
    assert len(r.rows) == 8
    assert rows[("E", "x10")]["crushing_force_N_change"] == pytest.approx(9.0)
    assert rows[("E", "/10")]["crushing_force_N_change"] == pytest.approx(-0.9)
    assert rows[("E", "x10")]["crushing_displacement_m_change"] == pytest.approx(0.0)
    assert rows[("eb", "/10")]["crushing_displacement_m_change"] == pytest.approx(-0.9)
    assert rows[("w", "x10")]["crushing_force_N_change"] == pytest.approx(0.02)
    assert r.sensitive == {"E": True, "eb": True, "w": False, "dummy": False}       # 5 % rule
    r2 = one_at_a_time(evaluator(tf.separable_response, tmp_path), BASE, threshold=0.01)
    assert r2.sensitive["w"] is True and r2.sensitive["dummy"] is False
    assert rows[("E", "x10")]["value"] == 5e9                                       # not clipped by default
    r3 = one_at_a_time(evaluator(tf.separable_response, tmp_path), BASE, clip=True)
    assert {(x["parameter"], x["direction"]): x for x in r3.rows}[("eb", "x10")]["value"] == 1e-2
    paths = sensitivity_report(r, None, str(tmp_path / "rep"))
    assert all(os.path.getsize(p) > 0 for p in paths.values())


def test_one_at_a_time_bad_input(tmp_path):
    ev = evaluator(tf.separable_response, tmp_path)
    with pytest.raises(ParameterError, match="factor"):
        one_at_a_time(ev, BASE, factor=1.0)
    with pytest.raises(ParameterError, match="every parameter"):
        one_at_a_time(ev, {"E": 1e9})
    for bad in (-5e8, 0.0):                      # ×/÷ a factor needs a positive value (was: math domain error)
        with pytest.raises(ParameterError, match=r"base point: E = .* Pa must be > 0"):
            one_at_a_time(ev, {**BASE, "E": bad})


def test_morris_recovers_known_elementary_effects(tmp_path):
    r = morris(evaluator(tf.linear_response, tmp_path), trajectories=8, levels=4, seed=3)
    f, u = r.outputs["crushing_force_N"], r.outputs["crushing_displacement_m"]
    assert f["mu_star"][0] == pytest.approx(6.0)            # 3 per decade of E × 2 decades of range
    assert f["mu_star"][1:] == pytest.approx([0, 0, 0], abs=1e-12)
    # eb is searched in log10: d(−2·eb)/d(log10 eb) varies, but only eb acts on the displacement
    assert u["mu_star"][1] > 0 and u["mu"][1] < 0
    assert u["mu_star"][0] == u["mu_star"][2] == u["mu_star"][3] == 0
    assert r.evaluations == 8 * 5 and r.failed == 0
    paths = sensitivity_report(None, r, str(tmp_path / "rep"))
    assert os.path.getsize(paths["morris_plot"]) > 0


def _half_fails(values):
    from dembpm.engine.simulation import SimulationError
    if values["dummy"] > 0.5:
        raise SimulationError("unstable (test)", 1, [0], "overlap", [])
    return tf.linear_response(values)


def test_morris_with_failed_runs_keeps_valid_effects(tmp_path):
    r = morris(evaluator(_half_fails, tmp_path), trajectories=8, levels=4, seed=3)
    assert r.failed > 0
    assert r.outputs["crushing_force_N"]["mu_star"][0] == pytest.approx(6.0)
    assert math.isnan(r.outputs["crushing_force_N"]["mu_star_conf"][0])
