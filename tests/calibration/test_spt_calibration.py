"""SPT calibration end to end on a small, fast LF-structure granule (1.0 mm, 41 particles):
synthetic recovery of (Young's modulus, breakage strain), resume, the study's OAT physics,
and the CLI."""
import json
import os
import signal

import numpy as np
import pytest

from dembpm.granules.presets import preset
from dembpm.calibration.calibrate import calibrate
from dembpm.calibration.objective import objective
from dembpm.data.curves import Curve
from dembpm.calibration.evaluator import Evaluator
from dembpm.errors import Interrupted
from dembpm.calibration.executors import local_executor
from dembpm.calibration.problem import SPTProblem
from dembpm.calibration.pso import PSOOptions
from dembpm.calibration.sensitivity import one_at_a_time
from dembpm.calibration.space import Parameter, ParameterSpace
from dembpm.calibration.store import Store
from dembpm.cli import main
from factories import SMALL_CALIBRATION_TOML

# the free packing: this small granule's tolerances were measured on it; a 1 mm force-biased
# granule of 41 spheres is too loosely held for a curve that discriminates E (J 8e-5 N² at +10 %)
SMALL = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
# one decade around the truth for each (CI time); the study's LF domain is 2 and 3 decades
SPACE = ParameterSpace([Parameter("E_poraver", "core_youngs_modulus", 2e8, 2e9, "Pa", log=True),
                        Parameter("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-3, 1e-2, log=True)])
TRUTH = {"E_poraver": 5e8, "eb_poraver_poraver": 0.0033}
SETTINGS = dict(seed=1, velocity=0.1, outputs=100, max_strain=0.35, post_crush="raw", max_dt=None)


@pytest.fixture(scope="module")
def target():
    out = SPTProblem(SMALL, SPACE, None, **SETTINGS).evaluate(TRUTH)
    u, F = np.array(out["curve"]["displacement_m"]), np.array(out["curve"]["force_N"])
    x = np.arange(0.0, 0.3e-3 + 1e-12, 0.01e-3)
    assert out["summary"]["broken_bonds"] > 20                    # the granule is crushed inside the curve
    assert u[0] > 0                                               # outputs after step 0: F = 0 at u = 0
    return Curve(x, np.interp(x, np.r_[0.0, u], np.r_[0.0, F]), "synthetic")


def test_target_is_reproduced_exactly(target):
    pr = SPTProblem(SMALL, SPACE, target, **SETTINGS)
    assert pr.evaluate(TRUTH)["objective"] == 0.0                 # deterministic: same run, same curve
    assert pr.evaluate({"E_poraver": 5.5e8, "eb_poraver_poraver": 0.0033})["objective"] > 0.05


def test_post_crush_zero_scores_the_broken_granule_as_zero(target):
    pr = SPTProblem(SMALL, SPACE, target, **{**SETTINGS, "post_crush": "zero", "stop_at_crush": False})
    out = pr.evaluate(TRUTH)
    u, F = np.array(out["curve"]["displacement_m"]), np.array(out["curve"]["force_N"])
    uc = out["summary"]["crushing_displacement_m"]
    assert out["summary"]["crushing_rule"] in ("force-drop", "bond-collapse")
    Fz = pr.scored_force(u, F, out["curve"]["active_bonds"], out["curve"]["initial_bonds"])
    assert np.all(Fz[u > uc] == 0) and np.array_equal(Fz[u <= uc], F[u <= uc]) and np.any(F[u > uc] > 0)
    assert out["objective"] == pytest.approx(objective(target, np.r_[0.0, u], np.r_[0.0, Fz]), rel=1e-14)
    assert out["objective"] > 0                                     # the target is the raw curve
    assert pr.fingerprint() == SPTProblem(SMALL, SPACE, target, **SETTINGS).fingerprint()   # same simulation
    early = SPTProblem(SMALL, SPACE, target, **{**SETTINGS, "post_crush": "zero"})       # stops at the crush:
    assert early.stop_at_crush and early.fingerprint() != pr.fingerprint()             # its curves end there


def test_stored_runs_are_rescored_for_a_new_target(target, tmp_path):
    """The store keys runs by the simulation; a new target curve, objective, post-crush rule or
    narrower domain reuses them and scores them afresh (a post_crush "zero" problem without the
    early stop: with it, its runs end at the crushing point and are its own)."""
    a = SPTProblem(SMALL, SPACE, target, **SETTINGS)
    ra = Evaluator(a, None, tmp_path / "s.sqlite").evaluate([TRUTH])[0]
    assert ra.objective == 0.0
    narrow = ParameterSpace([Parameter("E_poraver", "core_youngs_modulus", 4e8, 6e8, "Pa"),
                             Parameter("eb_poraver_poraver", "bond.core-core.breakage_strain", 3e-3, 4e-3)])
    shifted = Curve(target.displacement_m, target.force_N + 1.0, "shifted")
    b = SPTProblem(SMALL, narrow, shifted, **{**SETTINGS, "objective_kind": "nrmse", "post_crush": "zero",
                                              "stop_at_crush": False})
    ev = Evaluator(b, None, tmp_path / "s.sqlite")
    rb = ev.evaluate([TRUTH])[0]
    assert ev.computed == 0 and rb.source == "store"
    assert rb.objective == pytest.approx(b.evaluate(TRUTH)["objective"], rel=1e-14) and rb.objective > 0


def test_synthetic_recovery(target, tmp_path):
    """The PSO recovers the parameters of a synthetic target: E within 5 %; the breakage strain
    within 15 % and better than a 10 % error of it at the true E.  (This 41-sphere granule's
    crushing point is chaotic at the level of rounding: at 0.05 m/s a punch velocity one ulp
    higher or lower moved its crushing force from 4.52 N to 4.16 N or 4.42 N — so the objective
    along ε_b is rugged at the 0.1–0.5 N² level within ±15 % of the truth and ε_b is identifiable
    to ~15 %, not better.  At the 0.1 m/s of these tests (half the steps of 0.05 m/s; crushing
    force 3.90 N at 0.166 mm), at the true E: J = 0.079 and 0.23 N² at ε_b ∓1 %, 0.34 at −10 %,
    0.42 at +10 %; at the true ε_b: 0.40 at E −5 %, 1.15 at +5 %; the swarm (20 × 30 iterations)
    ends at 500.9 MPa, 0.003221 (−2.4 %), J = 0.041 N² in 76 s on 2 workers; measured
    2026-12-22.)"""
    pr = SPTProblem(SMALL, SPACE, target, **SETTINGS)
    with local_executor(2) as ex:
        res = calibrate(Evaluator(pr, ex, tmp_path / "e.sqlite"), PSOOptions(max_iterations=30), seed=3)
    assert abs(res.best["E_poraver"] / TRUTH["E_poraver"] - 1.0) < 0.05, (res.best, res.objective)
    assert abs(res.best["eb_poraver_poraver"] / TRUTH["eb_poraver_poraver"] - 1.0) < 0.15, (res.best, res.objective)
    for f in (0.9, 1.1):
        off = pr.evaluate({**TRUTH, "eb_poraver_poraver": f * TRUTH["eb_poraver_poraver"]})["objective"]
        assert res.objective < off, (f, off, res.objective)
    assert res.best_record.summary["crushing_force_N"] > 0


def test_resume_spt_calibration(target, tmp_path):
    pr = SPTProblem(SMALL, SPACE, target, **SETTINGS)
    opts = PSOOptions(swarm_size=6, max_iterations=3)
    full = calibrate(Evaluator(pr, None, tmp_path / "full.sqlite"), opts, seed=1)
    with pytest.raises(Interrupted):
        calibrate(Evaluator(pr, None, tmp_path / "part.sqlite", stop_after=10), opts, seed=1)
    ev = Evaluator(pr, None, tmp_path / "part.sqlite")
    res = calibrate(ev, opts, seed=1)
    assert ev.computed == Store(tmp_path / "full.sqlite").count() - 10
    assert res.best == full.best and res.objective == full.objective
    assert [h["best"] for h in res.history] == [h["best"] for h in full.history]


def test_oat_physics_on_the_granule(tmp_path):
    """The study's ×/÷10 rule on the two LF parameters: a stiffer granule crushes at a higher
    force, a softer one at a lower; a smaller breakage strain crushes it earlier, a larger one
    later — both parameters sensitive, as the study found for LF."""
    pr = SPTProblem(SMALL, SPACE, None, **SETTINGS)
    r = one_at_a_time(Evaluator(pr, None, tmp_path / "s.sqlite"), TRUTH)
    rows = {(x["parameter"], x["direction"]): x for x in r.rows}
    assert rows[("E_poraver", "x10")]["crushing_force_N_change"] > 0.5
    assert rows[("E_poraver", "/10")]["crushing_force_N_change"] < -0.5
    assert rows[("eb_poraver_poraver", "/10")]["crushing_displacement_m_change"] < -0.5
    assert rows[("eb_poraver_poraver", "x10")]["crushing_displacement_m_change"] > 0.5
    assert r.sensitive == {"E_poraver": True, "eb_poraver_poraver": True}


CONFIG = SMALL_CALIBRATION_TOML + """
[pso]
seed = 2
swarm_size = 4
max_iterations = 1
[sensitivity]
method = "oat"
"""


def test_cli_calibrate_resume_and_sensitivity(tmp_path, capsys):
    out = tmp_path / "cal"
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.format(out=out))
    before = signal.getsignal(signal.SIGTERM)
    assert main(["calibrate", str(cfg), "--stop-after", "3"]) == 130
    assert signal.getsignal(signal.SIGTERM) is before                  # handler restored
    assert "Run the same command again" in capsys.readouterr().err
    assert Store(out / "evaluations.sqlite").count() == 3
    assert main(["calibrate", str(cfg)]) == 0
    text = capsys.readouterr().out
    assert "3 from the store" in text and "best J" in text and "N²" in text
    d = json.loads((out / "calibration.json").read_text())
    assert d["evaluations"] == 8 and d["computed"] == 5
    for f in ("objective_history.png", "best_curve.png", "history.csv", "best_curve.csv", "study.json"):
        assert os.path.getsize(out / f) > 0
    assert main(["sensitivity", str(cfg), "--out", str(tmp_path / "sens")]) == 0
    text = capsys.readouterr().out
    assert "sensitive parameters" in text and "E_poraver" in text
    assert os.path.getsize(tmp_path / "sens" / "oat.png") > 0


@pytest.mark.parametrize("edit,replacement,expected", [
    ('swarm_size = 4', 'swarm_size = 1', "[pso] swarm_size = 1 particles is outside the accepted range [2,"),
    ('[space]', '[space]\nbogus = 1', "unknown key [space] bogus"),
    ('velocity_m_per_s = 0.05', 'velocity_m_per_s = -0.05', "[spt] velocity_m_per_s = -0.05 m/s is outside"),
    ('study = "LF"', 'study = "XX"', "no study space 'XX'"),
    ('study = "LF"', 'study = "LF"\nall = true', "[space] give study (a Table 4/5 domain) or all = true"),
    ('study = "LF"', 'all = true\nparameters = ["E_poraver", "nu_nothing"]', "no parameter 'nu_nothing'"),
    ('max_iterations = 1', 'max_iterations = 1\nfunction_tolerance = -0.5',
     "[pso] function_tolerance = -0.5 - is outside the accepted range [0, inf]"),
    ('[study]', '[study]\nbackend = "gpu"', "[study] backend = 'gpu' must be one of cpu, cpu-batch, cuda"),
])
def test_cli_bad_config_names_the_key(tmp_path, capsys, edit, replacement, expected):
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.format(out=tmp_path / "x").replace(edit, replacement))
    assert main(["calibrate", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert expected in err, err
    assert not (tmp_path / "x").exists()                                # nothing written


def test_fingerprint_changes_with_the_simulation_code(monkeypatch):
    """A stored run made by other simulation code must not be served as current: the problem's
    fingerprint holds the digest of the sources the result depends on."""
    import dembpm.calibration.problem as P
    pr = SPTProblem(SMALL, SPACE, None, **SETTINGS)
    before = pr.fingerprint()
    monkeypatch.setattr(P, "code_digest", lambda: "0" * 16)
    assert pr.fingerprint() != before


def test_ensemble_objective_is_the_mean_over_its_granules_and_shares_their_runs(target, tmp_path):
    """granules = 3: J = the mean of the three single-granule problems' J (seeds 1, 2, 3), all
    runs of a batch in one submission, each stored under its single-granule key — so K = 1
    problems of those seeds are served, not recomputed, and a rerun computes nothing."""
    points = [TRUTH, {"E_poraver": 8e8, "eb_poraver_poraver": 0.0033}]
    ens = SPTProblem(SMALL, SPACE, target, **{**SETTINGS, "granules": 3})
    assert [m.seed for m in ens.members] == [1, 2, 3]
    assert ens.fingerprint() != SPTProblem(SMALL, SPACE, target, **SETTINGS).fingerprint()
    store = Store(tmp_path / "e.sqlite")

    class Recording:                                   # a serial executor that records the submissions
        def __init__(self):
            self.submitted = []

        def submit(self, fn, *args):
            import concurrent.futures as cf
            self.submitted.append(args[0].seed)
            f = cf.Future()
            f.set_result(fn(*args))
            return f

    ex = Recording()
    ev = Evaluator(ens, ex, store)
    recs = ev.evaluate(points)
    assert sorted(ex.submitted) == [1, 1, 2, 2, 3, 3] and ev.computed == 6
    singles = {s: SPTProblem(SMALL, SPACE, target, **{**SETTINGS, "seed": s}) for s in (1, 2, 3)}
    for p, r in zip(points, recs):
        J = [singles[s].evaluate(p)["objective"] for s in (1, 2, 3)]
        assert r.status == "ok" and r.objective == pytest.approx(np.mean(J), rel=1e-14)
        assert r.summary["objective_members"] == pytest.approx(J, rel=1e-14)
        assert len(r.curve["members"]) == 3
        assert ens.score(r) == pytest.approx(r.objective, rel=1e-14)
    assert len(set(J)) == 3                           # the granules differ: the mean is not one granule's J
    ev1 = Evaluator(singles[2], Recording(), store)   # a K = 1 problem of a member's seed: served
    r2 = ev1.evaluate(points)
    assert ev1.computed == 0 and ev1.served == 2
    assert r2[1].objective == pytest.approx(recs[1].summary["objective_members"][1], rel=1e-14)
    ev2 = Evaluator(ens, Recording(), store)
    again = ev2.evaluate(points)
    assert ev2.computed == 0 and [r.objective for r in again] == [r.objective for r in recs]


def test_a_config_can_take_every_material_parameter_of_its_preset(tmp_path):
    """``[space] all = true``: the preset's every material parameter (Fig. 6), ÷/×10 around its
    own values (here the configured preset's, overrides included), or a subset of them."""
    import tomllib
    from dembpm.calibration.config import build, resolve
    text = SMALL_CALIBRATION_TOML.format(out=tmp_path / "x")
    objs = build(resolve(tomllib.loads(text.replace('study = "LF"', "all = true"))))
    assert len(objs["space"]) == 14 and objs["space"]["E_poraver"].hi == pytest.approx(10 * 502e6)
    raw = tomllib.loads(text.replace('study = "LF"', 'all = true\nparameters = ["rho_poraver", "mur_poraver_steel"]')
                        .replace('"structure.outer_diameter" = 1.0e-3', '"structure.outer_diameter" = 1.0e-3\n'
                                 '"pair.poraver-steel.rolling_friction" = 0.2'))
    sp = build(resolve(raw))["space"]
    assert sp.names == ["rho_poraver", "mur_poraver_steel"] and sp["mur_poraver_steel"].lo == pytest.approx(0.02)
