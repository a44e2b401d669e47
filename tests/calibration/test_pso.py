"""PSO with MATLAB particleswarm semantics: test-function minima at the measured success rates
(benchmarks/bench_pso.py prints the rates over more seeds), defaults, bounds, adaptive inertia
and neighbourhood, stopping rules, determinism."""
import math

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.calibration import testfunctions as tf
from dembpm.calibration.pso import ParticleSwarm, PSOOptions


sphere, rosenbrock, rastrigin = tf.sphere_batch, tf.rosenbrock_batch, tf.rastrigin_batch
FUN = {name: (tf.BATCH[name], tf.BOUNDS[name]) for name in tf.BATCH}

# (function, dim, tolerance on f − f*, min successes of 10 seeds, bound on the worst f)
# success rates measured over seeds 0–19 (bench_pso.py), thresholds set a margin below them
RATES = [
    ("sphere", 2, 1e-6, 10, 1e-6), ("sphere", 3, 1e-6, 10, 1e-6),
    ("sphere", 5, 1e-6, 10, 1e-6), ("sphere", 7, 1e-6, 10, 1e-6),
    ("rastrigin", 2, 1e-4, 8, 3.0), ("rastrigin", 3, 1e-4, 6, 3.0),
    ("rastrigin", 5, 1.01, 4, 8.0), ("rastrigin", 7, 3.01, 4, 14.0),
    ("rosenbrock", 2, 1e-3, 5, 5.0), ("rosenbrock", 3, 1e-2, 4, 10.0),
    ("rosenbrock", 5, 0.5, 5, 10.0), ("rosenbrock", 7, 1.0, 5, 10.0),
]


@pytest.mark.parametrize("name,dim,tol,min_ok,worst", RATES)
def test_minima_of_standard_functions(name, dim, tol, min_ok, worst):
    fn, b = FUN[name]
    f = np.array([ParticleSwarm(-b * np.ones(dim), b * np.ones(dim), seed=s).minimize(fn).fval for s in range(10)])
    assert np.sum(f <= tol) >= min_ok, f
    assert f.max() <= worst, f


def test_same_seed_same_sequence_of_evaluations():
    def run(seed):
        seen = []

        def fn(X):
            seen.append(X.copy())
            return rastrigin(X)
        r = ParticleSwarm([-5.12] * 3, [5.12] * 3, PSOOptions(max_iterations=15), seed=seed).minimize(fn)
        return np.concatenate(seen), r
    a, ra = run(4)
    b, rb = run(4)
    c, _ = run(5)
    assert np.array_equal(a, b) and ra.fval == rb.fval and ra.evaluations == rb.evaluations
    assert not np.array_equal(a, c)


def test_matlab_defaults_and_bounds():
    seen = []

    def fn(X):
        seen.append(X.copy())
        return sphere(X - 50.0)            # minimum at the upper corner: particles hit the bounds
    for nv, n in ((2, 20), (7, 70), (12, 100)):
        assert ParticleSwarm(np.zeros(nv), np.ones(nv)).n == n                  # min(100, 10·nvars)
        assert ParticleSwarm(np.zeros(nv), np.ones(nv)).max_iterations == 200 * nv
    r = ParticleSwarm([-10, 0], [10, 40], PSOOptions(max_iterations=30), seed=1).minimize(fn)
    X = np.concatenate(seen)
    assert np.all(X >= [-10, 0]) and np.all(X <= [10, 40])
    assert np.any(X[:, 0] == 10) and np.any(X[:, 1] == 40)                       # clamped exactly to the bound
    assert np.allclose(r.x, [10, 40])


def test_adaptive_inertia_and_neighbourhood_on_a_flat_function():
    """f constant: no iteration improves, so the stall counter c = iteration; W doubles (clipped
    to 1.1) while c < 2 and halves once c > 5; N grows by minN = max(2, ⌊20·0.25⌋) = 5 up to 20."""
    r = ParticleSwarm([0, 0], [1, 1], PSOOptions(max_stall_iterations=12), seed=0).minimize(
        lambda X: np.ones(len(X)))
    W = [h["inertia"] for h in r.history]
    N = [h["neighborhood"] for h in r.history]
    c = [h["stall"] for h in r.history]
    assert c[:10] == list(range(10))
    assert W[:11] == pytest.approx([1.1, 1.1, 1.1, 1.1, 1.1, 1.1, 0.55, 0.275, 0.1375, 0.1, 0.1])
    assert N[:6] == [5, 10, 15, 20, 20, 20]
    # stall stop: the window of 12 best values is flat after iteration 12 → exit flag 1 at 13
    assert r.exitflag == 1 and r.iterations == 13


def test_improvement_resets_neighbourhood_and_counts_down():
    calls = {"k": 0}

    def fn(X):                # improves every 3rd iteration
        calls["k"] += 1
        return np.full(len(X), -float(calls["k"] // 3))
    r = ParticleSwarm([0, 0], [1, 1], PSOOptions(max_iterations=9), seed=0).minimize(fn)
    h = r.history
    for a, b in zip(h, h[1:]):
        if b["best"] < a["best"]:
            assert b["neighborhood"] == 5 and b["stall"] == max(0, a["stall"] - 1)
        else:
            assert b["stall"] == a["stall"] + 1 and b["neighborhood"] == min(a["neighborhood"] + 5, 20)


@pytest.mark.parametrize("opts,flag", [
    (PSOOptions(max_iterations=3), 0),
    (PSOOptions(objective_limit=1e3), -3),
    (PSOOptions(max_evaluations=50), 0),
])
def test_stopping_rules(opts, flag):
    r = ParticleSwarm([-5] * 2, [5] * 2, opts, seed=2).minimize(sphere)
    assert r.exitflag == flag
    if opts.max_evaluations:
        assert r.evaluations <= opts.max_evaluations
    if opts.max_iterations:
        assert r.iterations == 3


def test_callback_stops_and_failed_points_are_infinite():
    r = ParticleSwarm([-1, -1], [1, 1], seed=0).minimize(
        lambda X: np.where(X[:, 0] > 0, np.nan, sphere(X)), callback=lambda st: st["iteration"] == 4)
    assert r.exitflag == -1 and r.iterations == 4
    assert r.x[0] <= 0 and math.isfinite(r.fval)


def test_initial_swarm_rows_are_used():
    seen = []
    ParticleSwarm([0, 0], [1, 1], PSOOptions(max_iterations=0), initial_swarm=[[0.25, 0.75]]).minimize(
        lambda X: seen.append(X.copy()) or sphere(X))
    assert np.array_equal(seen[0][0], [0.25, 0.75])


@pytest.mark.parametrize("kw", [dict(lb=[0, 1], ub=[1, 1]), dict(lb=[0], ub=[1, 2]), dict(lb=[0, -np.inf], ub=[1, 1])])
def test_bad_bounds(kw):
    with pytest.raises(ParameterError, match="bounds|lb"):
        ParticleSwarm(kw["lb"], kw["ub"])


def test_bad_options_name_the_option():
    with pytest.raises(ParameterError, match="pso.swarm_size"):
        PSOOptions(swarm_size=1)
    with pytest.raises(ParameterError, match="pso.inertia_range"):
        PSOOptions(inertia_range=(-0.5, 1.0))
