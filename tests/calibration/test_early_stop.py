"""An SPT that stops once its crushing point is decided scores J exactly as the full run
(post_crush "zero"): on a granule that falls apart at once, one whose force drops, one that
crushes mid-way, one that crushes late (decided only at the end of the travel) and one that
never crushes within it, and for an ensemble point."""
import numpy as np
import pytest

from dembpm.calibration.problem import SPTProblem
from dembpm.calibration.space import Parameter, ParameterSpace
from dembpm.data.curves import Curve
from dembpm.granules.presets import preset
from dembpm.scenarios.spt import SPT

SMALL = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
SPACE = ParameterSpace([Parameter("E_poraver", "core_youngs_modulus", 2e8, 1e10, "Pa", log=True),
                        Parameter("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-5, 1e-1, log=True)])
X = np.linspace(0.0, 0.3e-3, 31)
TARGET = Curve(X, np.where(X < 0.15e-3, 4.0 * X / 0.15e-3, 0.0), "synthetic")
SETTINGS = dict(seed=1, velocity=0.05, outputs=100, max_strain=0.35, max_dt=None)


@pytest.mark.parametrize("eb, stops", [(1e-5, True),      # bonds break at once: stops in the first outputs
                                       (1e-4, True),      # a force drop: stops at the drop
                                       (0.0033, True),    # crushes mid-way: stops a margin later
                                       (0.03, False),     # crushes late: decided at the end of the travel
                                       (0.1, False)])     # no crushing point within the travel
def test_early_stop_leaves_J_unchanged(eb, stops):
    point = {"E_poraver": 5e8, "eb_poraver_poraver": eb}
    full = SPTProblem(SMALL, SPACE, TARGET, stop_at_crush=False, **SETTINGS).evaluate(point)
    early = SPTProblem(SMALL, SPACE, TARGET, **SETTINGS).evaluate(point)      # the default with post_crush zero
    assert early["objective"] == full["objective"]
    assert early["summary"]["stopped_at_crush"] is stops and full["summary"]["stopped_at_crush"] is False
    n = len(early["curve"]["force_N"])
    assert (n < len(full["curve"]["force_N"])) is stops
    for k in ("displacement_m", "force_N", "active_bonds"):                 # the same run, cut short
        assert early["curve"][k] == full["curve"][k][:n]
    for k in ("crushing_force_N", "crushing_displacement_m", "crushing_rule", "energy_to_crush_J"):
        assert early["summary"][k] == full["summary"][k]


def test_early_stop_saves_steps_on_a_granule_that_falls_apart():
    a = SPT(SMALL, seed=1, velocity=0.05, max_strain=0.35, outputs=100, snapshots=0, stop_at_crush=True).run()
    weak = SMALL.override(**{"bond.core-core.breakage_strain": 1e-5})
    b = SPT(weak, seed=1, velocity=0.05, max_strain=0.35, outputs=100, snapshots=0, stop_at_crush=True).run()
    assert b.summary["stopped_at_crush"] and b.summary["steps"] < 0.3 * a.summary["steps"]
    assert b.summary["travel_m"] == pytest.approx(b.series["displacement_m"][-1])


def test_a_granule_that_falls_apart_before_its_first_output_carries_nothing():
    """Stiff, brittle bonds: every bond breaks before the first output, so the stopped run
    holds a single point — scored as a granule that carries no load (J = Σ F_exp²), not as a
    failed run (+inf), and as the full run is scored."""
    dense = preset("LF", **{"structure.outer_diameter": 1.0e-3})         # 41 spheres, 221 bonds
    point = {"E_poraver": 6e9, "eb_poraver_poraver": 1.8e-4}
    early = SPTProblem(dense, SPACE, TARGET, **SETTINGS).evaluate(point)
    full = SPTProblem(dense, SPACE, TARGET, stop_at_crush=False, **SETTINGS).evaluate(point)
    assert len(early["curve"]["force_N"]) == 1 and early["curve"]["active_bonds"] == [0]
    assert early["objective"] == pytest.approx(float(np.sum(TARGET.force_N ** 2)), rel=1e-12)
    assert full["objective"] == pytest.approx(early["objective"], rel=1e-12)


def test_ensemble_point_scores_the_same():
    point = {"E_poraver": 5e8, "eb_poraver_poraver": 0.0033}
    kw = dict(SETTINGS, granules=2)
    full = SPTProblem(SMALL, SPACE, TARGET, stop_at_crush=False, **kw)
    early = SPTProblem(SMALL, SPACE, TARGET, **kw)
    Jf = [m.evaluate(point)["objective"] for m in full.members]
    Je = [m.evaluate(point)["objective"] for m in early.members]
    assert Je == Jf


def test_stop_at_crush_needs_post_crush_zero_and_is_in_the_fingerprint():
    from dembpm import ParameterError
    with pytest.raises(ParameterError, match="post_crush"):
        SPTProblem(SMALL, SPACE, TARGET, post_crush="raw", stop_at_crush=True, **SETTINGS)
    assert SPTProblem(SMALL, SPACE, TARGET, post_crush="raw", **SETTINGS).stop_at_crush is False
    a = SPTProblem(SMALL, SPACE, TARGET, **SETTINGS).fingerprint()
    b = SPTProblem(SMALL, SPACE, TARGET, stop_at_crush=False, **SETTINGS).fingerprint()
    assert a != b


def test_calibration_defaults_follow_the_convergence_rule():
    """theory.md (55): 25 mm/s and the advised step capped at 1e-7 s by default (LF's advised step
    is ~4.9e-7 s); a larger cap leaves the advised step."""
    from dembpm.calibration.space import study_space
    from dembpm.scenarios import defaults as D
    pr = SPTProblem("LF", study_space("LF"), TARGET, seed=1)
    assert pr.velocity == D.CALIBRATION_VELOCITY == 0.025 and pr.max_dt == D.CALIBRATION_MAX_DT == 1e-7
    values = {"E_poraver": 5e8, "eb_poraver_poraver": 0.0033}
    sim = pr.scenario(values).start()["sim"]
    assert sim.dt == 1e-7 and sim.advice.advised_s > 4e-7
    uncapped = SPTProblem("LF", study_space("LF"), TARGET, seed=1, max_dt=1e-6).scenario(values).start()["sim"]
    assert uncapped.dt == uncapped.advice.advised_s
