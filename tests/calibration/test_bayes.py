"""The "bayes" method and the trust of a fit: recovery of a known optimum within its noise,
store records shared with the PSO, the warnings (a best point on a bound), the intervals and
their checks, and bad [optimizer] tables.  (Resume without recomputing, for both methods:
tests/calibration/test_store_evaluator.py.)"""
import json
import math
import os

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.calibration import testfunctions as tf
from dembpm.calibration.bayes import BayesianOptimizer, BayesOptions
from dembpm.calibration.calibrate import calibrate
from dembpm.calibration.evaluator import Evaluator
from dembpm.calibration.problem import FunctionProblem
from dembpm.calibration.pso import PSOOptions
from dembpm.calibration.space import Parameter, ParameterSpace
from dembpm.calibration.store import Store
from dembpm.calibration.trust import fit_warnings
from dembpm.cli import main
from dembpm.errors import Interrupted
from factories import SMALL_CALIBRATION_TOML

SPACE = tf.synthetic_lf_space()
OPTS = BayesOptions(batch_size=4, max_evaluations=80)


def _run(store, opts=OPTS, stop_after=None, seed=0, **kw):
    ev = Evaluator(FunctionProblem(tf.synthetic_lf, SPACE), None, store, stop_after=stop_after)
    return calibrate(ev, opts, seed=seed, **kw), ev


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("bayes") / "s.sqlite")


def test_bayes_recovers_the_synthetic_optimum_within_its_noise(fitted):
    """The synthetic LF landscape: a plateau over 80 % of the box, a curved valley of ~2 % of
    it, J = 50 N² at the truth, granule noise (SE ≈ 6 N² there).  80 points find it: the found
    point's noise-free J is within one SE of the minimum, and the truth lies in the intervals."""
    res, ev = fitted
    se_at_truth = tf.SYNTHETIC_NOISE * tf.SYNTHETIC_FLOOR / math.sqrt(tf.SYNTHETIC_GRANULES)
    assert tf.synthetic_lf_true(**res.best) - tf.SYNTHETIC_FLOOR <= se_at_truth
    iv = res.intervals
    for name, truth in tf.SYNTHETIC_TRUTH.items():
        assert iv.lo[name] <= truth <= iv.hi[name]
        assert iv.hi[name] / iv.lo[name] < 1.3                  # an interval, not the domain
    assert res.method == "bayes" and res.evaluations <= 80 and ev.computed <= 80 + len(iv.checks)
    assert not [w for w in res.warnings if "bound" in w]


def test_random_search_of_the_same_budget_does_not():
    """The landscape is hard enough that the test above means something: 80 random points miss."""
    rng = np.random.default_rng(0)
    lb, ub = SPACE.search_bounds
    hits = 0
    for _ in range(5):
        X = lb + rng.random((80, 2)) * (ub - lb)
        J = [tf.synthetic_lf({"E": 10 ** a, "eb": 10 ** b})["objective"] for a, b in X]
        a, b = X[int(np.argmin(J))]
        hits += tf.synthetic_lf_true(10 ** a, 10 ** b) - tf.SYNTHETIC_FLOOR <= 6.25
    assert hits == 0


def test_bayes_and_pso_studies_share_store_records(tmp_path):
    store = tmp_path / "shared.sqlite"
    start = [{"E": 5e8, "eb": 5e-3}]
    pr = FunctionProblem(tf.synthetic_lf, SPACE)
    ev = Evaluator(pr, None, store)
    calibrate(ev, PSOOptions(swarm_size=6, max_iterations=2), seed=1, initial=start, uncertainty=False)
    n_pso = Store(store).count()
    ev2 = Evaluator(pr, None, store)
    calibrate(ev2, BayesOptions(batch_size=2, initial_points=4, max_evaluations=6), seed=1, initial=start,
              uncertainty=False)
    assert ev2.served >= 1                                   # the PSO's run of the start point
    assert Store(store).count() == n_pso + ev2.computed
    ev3 = Evaluator(pr, None, store)                         # and back: the PSO again computes nothing
    calibrate(ev3, PSOOptions(swarm_size=6, max_iterations=2), seed=1, initial=start, uncertainty=False)
    assert ev3.computed == 0


def _shifted_sphere(values):
    """Minimum at x0 = 3, outside the box [−1, 1]: the best point lies on the upper bound."""
    return (values["x0"] - 3.0) ** 2 + values["x1"] ** 2


def _inner_sphere(values):
    return (values["x0"] - 0.3) ** 2 + values["x1"] ** 2


@pytest.mark.parametrize("method", ["pso", "bayes"])
def test_the_bound_warning_fires_on_a_fit_whose_best_point_sits_on_a_bound(tmp_path, method):
    sp = ParameterSpace([Parameter("x0", "x0", -1.0, 1.0), Parameter("x1", "x1", -1.0, 1.0)])
    opts = PSOOptions(swarm_size=10, max_iterations=15) if method == "pso" else BayesOptions(batch_size=3,
                                                                                           max_evaluations=24)
    res = calibrate(Evaluator(FunctionProblem(_shifted_sphere, sp), None, None), opts, seed=0, check=False)
    assert res.best["x0"] == pytest.approx(1.0, abs=0.01)
    assert any("upper bound of x0" in w for w in res.warnings), res.warnings
    assert res.diagnostics["best_on_bound"][0]["parameter"] == "x0" and not res.diagnostics["trusted"]
    inner = calibrate(Evaluator(FunctionProblem(_inner_sphere, sp), None, None), opts, seed=0, check=False)
    assert not any("bound" in w for w in inner.warnings), inner.warnings


def test_the_issue_s_failed_fit_is_not_reported_as_converged():
    """The fit of the issue: the swarm on the lower E bound (390 of 446 evaluations there), best
    J 4847 N² against a target whose Σ F² is 18 530 N², one granule."""
    lb, ub = SPACE.search_bounds
    rng = np.random.default_rng(0)
    X = lb + rng.random((446, 2)) * (ub - lb)
    X[:370, 0] = lb[0]                                     # with the last 20: 390 on the bound
    X[-20:] = [lb[0], math.log10(0.006)]                   # the last iteration: collapsed
    f = np.full(446, 18530.0)
    diag, warn = fit_warnings(SPACE, X, f, np.array([lb[0], math.log10(0.006)]), 4847.0, X[-20:], None, 18530.0)
    text = " ".join(warn)
    assert "lower bound of E" in text and "390 of 446" in text and "26 %" in text and "collapsed" in text
    assert diag["collapsed"] and not diag["trusted"]


def test_interval_checks_are_evaluated_and_judged(fitted):
    res, _ = fitted
    iv = res.intervals
    assert iv.checks and {c["where"] for c in iv.checks} == {"inside", "outside"}
    for c in iv.checks:
        assert c["agrees"] == ((c["objective"] <= iv.threshold + (c["se"] or 0)) if c["where"] == "inside"
                               else c["objective"] > iv.threshold)
        truth = tf.synthetic_lf_true(**c["values"])
        if c["where"] == "outside":
            assert truth > iv.model_best                       # beyond the interval: worse than the best
    assert sum(c["agrees"] for c in iv.checks) >= 0.75 * len(iv.checks)


def _diagonal_valley(x0, x1):
    """A long, thin valley along the diagonal of the unit square (J = 1 at its bottom, 2 at its
    rim where x0 + x1 − 1 = ±0.5 on the diagonal, but already where x0 − x1 = ±0.05 across it)."""
    return 1.0 + 400.0 * (x0 - x1) ** 2 + 4.0 * (x0 + x1 - 1.0) ** 2


def test_interval_checks_run_along_the_valley_to_the_regions_end_points():
    """In a diagonal valley the region R = {J ≤ T} reaches the end of each interval off the
    parameter's axis through the best point: the checks lie on the line from the best point to
    that end point, so that the inside ones are inside R (half-way along the axis to the interval's
    end, J would be ~7, far above T = 2) and the outside ones beyond the interval."""
    from dembpm.calibration.trust import check_points, intervals
    sp = ParameterSpace([Parameter("x0", "x0", 0.0, 1.0), Parameter("x1", "x1", 0.0, 1.0)], "valley")
    g = np.linspace(0.0, 1.0, 21)
    X = np.array([(a, b) for a in g for b in g] + [(0.5 + t, 0.5 + t) for t in np.linspace(-0.3, 0.3, 25)])
    f = np.array([_diagonal_valley(*x) for x in X])
    iv = intervals(sp, X, f, np.full(len(f), np.nan), best_se=1.0, seed=0)
    assert iv.threshold == pytest.approx(2.0, abs=0.05)
    for name in ("x0", "x1"):                                   # the valley's extent, not its width
        assert iv.lo[name] == pytest.approx(0.25, abs=0.03) and iv.hi[name] == pytest.approx(0.75, abs=0.03)
    pts = check_points(sp, iv)
    assert len(pts) == 8
    for c in pts:
        x = np.array([c["values"]["x0"], c["values"]["x1"]])
        J = _diagonal_valley(*x)
        k = int(c["parameter"][1])
        assert abs(x[1 - k] - 0.5) > 0.05                       # off the axis through the best point
        if c["where"] == "inside":
            assert J <= iv.threshold
        else:
            assert J > iv.threshold and not iv.lo[c["parameter"]] <= x[k] <= iv.hi[c["parameter"]]


def test_bayes_options_and_design():
    assert BayesOptions().resolved(2) == (20, 60, 40)
    assert BayesOptions(batch_size=32).resolved(2)[0] == 32
    with pytest.raises(ParameterError, match=r"\[optimizer\] batch_size"):
        BayesOptions(batch_size=0)
    with pytest.raises(ParameterError, match=r"\[optimizer\] max_evaluations = 5 points is below the initial"):
        BayesOptions(initial_points=8, max_evaluations=5).resolved(2)
    opt = BayesianOptimizer([0, 0], [1, 2], BayesOptions(initial_points=12), seed=3, initial=[[0.5, 0.5]])
    a, b = opt.design(np.random.default_rng(3)), opt.design(np.random.default_rng(3))
    assert np.array_equal(a, b) and a.shape == (12, 2) and np.array_equal(a[0], [0.5, 0.5])
    lhs = BayesianOptimizer([0, 0], [1, 2], BayesOptions(initial_points=12), seed=3).design(np.random.default_rng(4))
    for k, hi in enumerate((1, 2)):                           # a Latin hypercube: one point per stratum
        assert sorted(np.floor(lhs[:, k] / hi * 12).astype(int).tolist()) == list(range(12))


CONFIG = SMALL_CALIBRATION_TOML + """
[optimizer]
method = "bayes"
batch_size = 2
initial_points = 4
max_evaluations = 6
"""


@pytest.mark.parametrize("edit,expected", [
    ('method = "bayes"', "[optimizer] method = 'bayesian' must be one of 'pso', 'bayes'"),
    ("batch_size = 2", "[optimizer] batch_size = 0 points is outside the accepted range [1,"),
    ("max_evaluations = 6", "[optimizer] max_evaluations = 3 points is below the initial design of 4 points"),
])
def test_cli_bad_optimizer_table_exit_code_2_one_line_nothing_written(tmp_path, capsys, edit, expected):
    bad = {'method = "bayes"': 'method = "bayesian"', "batch_size = 2": "batch_size = 0",
           "max_evaluations = 6": "max_evaluations = 3"}[edit]
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.format(out=tmp_path / "x").replace(edit, bad))
    assert main(["calibrate", str(cfg)]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "x").exists()


def test_cli_bayes_calibration_writes_intervals_and_warnings(tmp_path, capsys):
    out = tmp_path / "cal"
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.format(out=out) + "[uncertainty]\ncheck = false\n")
    assert main(["calibrate", str(cfg)]) == 0
    text = capsys.readouterr().out
    assert "by bayes" in text and "intervals" in text and "E_poraver" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["method"] == "bayes" and s["points"] == 6
    assert set(s["best"]) == {"E_poraver", "eb_poraver_poraver"}
    assert all(len(v["interval"]) == 2 and v["unit"] for v in s["best"].values())
    assert isinstance(s["warnings"], list) and s["trusted"] == (not s["warnings"])
    for f in ("uncertainty.png", "calibration.json", "best_curve.png", "history.csv"):
        assert os.path.getsize(out / f) > 0
