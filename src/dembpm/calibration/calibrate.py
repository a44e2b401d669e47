"""Calibration: minimise a problem's objective with the particle swarm (the study's method,
MATLAB semantics) or the surrogate-assisted "bayes" method, every round evaluated as one batch
through an :class:`~dembpm.calibration.evaluator.Evaluator`; then say how far the fit is to be
trusted (:mod:`~dembpm.calibration.trust`: warnings, an interval for every parameter, checked
by a few evaluations inside and outside it).

The optimisers work in the space's search coordinates (log10 for log-scale parameters); the
problem sees parameter values in SI units.  Both draw their random numbers from one seed in a
fixed order, so resume = run again with the same problem, seed and options on the same store:
the optimiser replays its sequence of points, which the store serves, and computes only what
is missing — the result is the uninterrupted run's.  A PSO study and a "bayes" study of the
same problem share the store's records (the key is the problem and the point, not the method).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .bayes import BayesianOptimizer, BayesOptions
from .evaluator import Evaluator
from .pso import ParticleSwarm, PSOOptions

METHODS = ("pso", "bayes")
#: share of interval checks that may disagree (each is one noisy evaluation near the threshold)
#: before the intervals are flagged
CHECK_TOLERANCE = 0.25


@dataclass
class CalibrationResult:
    best: dict                      # {name: value} [SI]
    objective: float
    exitflag: int
    message: str
    iterations: int
    evaluations: int                # function evaluations the optimiser asked for
    computed: int                   # runs computed in this session (an ensemble point is K runs)
    served: int                     # runs served from the store
    failed: int
    wall_time_s: float
    history: list = field(default_factory=list)
    best_record: object = None      # the store record of the best point (curve, summary)
    method: str = "pso"
    diagnostics: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    intervals: object = None        # trust.Intervals, or None when not computed
    spts: int = 0                   # runs (SPTs) the optimisation asked for, before the interval checks
    space: object = None
    check_runs: dict = field(default_factory=dict)    # the interval checks' runs: computed, served

    def to_dict(self) -> dict:
        return {"method": self.method, "best": self.best, "objective": self.objective, "exitflag": self.exitflag,
                "message": self.message, "iterations": self.iterations, "evaluations": self.evaluations,
                "runs": self.spts, "computed": self.computed, "served": self.served, "failed": self.failed,
                "check_runs": self.check_runs,
                "wall_time_s": self.wall_time_s, "warnings": list(self.warnings), "diagnostics": self.diagnostics,
                "intervals": None if self.intervals is None else self.intervals.to_dict(self.space),
                "history": [{k: v for k, v in h.items()} for h in self.history],
                "best_summary": getattr(self.best_record, "summary", {})}


def _standard_error(rec) -> float:
    """SE of an ensemble point's J (members' sd / √K); NaN for one granule."""
    s, k = rec.summary.get("objective_sd"), rec.summary.get("granules", 1)
    return float(s) / math.sqrt(k) if s is not None and k and k > 1 and rec.status == "ok" else math.nan


def calibrate(evaluator: Evaluator, options=None, seed: int = 0, initial=None, callback=None, *,
              uncertainty: bool = True, check: bool = True) -> CalibrationResult:
    """Minimise the problem's objective: ``options`` a :class:`PSOOptions` (default) or a
    :class:`BayesOptions` picks the method.

    ``initial``: optional list of {name: value} points for the first swarm rows or design
    points (e.g. the preset's values).  ``callback(state)``: after the initial round and every
    round, with ``state['evaluator']`` added; return True to stop.  ``uncertainty``: fit the
    surrogate to every evaluation and give each parameter an interval; ``check``: evaluate the
    interval's check points (a few more runs, stored like the rest)."""
    space = evaluator.problem.space
    lb, ub = space.search_bounds
    init = None if not initial else np.array([space.search(p) for p in initial])
    method = "bayes" if isinstance(options, BayesOptions) else "pso"
    if method == "bayes":
        opt = BayesianOptimizer(lb, ub, options, seed=seed, initial=init)
    else:
        opt = ParticleSwarm(lb, ub, options, seed=seed, initial_swarm=init)
    t0 = time.perf_counter()
    log = {"X": [], "f": [], "se": [], "last": None}

    def batch(X):
        recs = evaluator.evaluate([space.values(x) for x in X])
        f = np.array([r.objective for r in recs], float)
        se = np.array([_standard_error(r) for r in recs])
        log["X"].append(np.array(X, float))
        log["f"].append(f)
        log["se"].append(se)
        log["last"] = np.array(X, float)
        return (f, se) if method == "bayes" else f

    def cb(state):
        state["evaluator"] = evaluator
        state["best_values"] = space.values(state["best_x"])
        return callback(state) if callback is not None else False

    r = opt.minimize(batch, cb)
    spts = evaluator.evaluations
    counts = (evaluator.computed, evaluator.served, evaluator.failed)
    best = space.values(r.x)
    rec = evaluator.evaluate([best])[0] if math.isfinite(r.fval) else None      # from the store
    hist = []
    for h in r.history:
        h = dict(h)
        h["best_values"] = space.values(h.pop("best_x"))
        hist.append(h)
    X, f, se = np.vstack(log["X"]), np.concatenate(log["f"]), np.concatenate(log["se"])
    problem = evaluator.problem
    noise = problem.noise_level(rec) if rec is not None and hasattr(problem, "noise_level") else None
    plateau = problem.target_sum_of_squares() if hasattr(problem, "target_sum_of_squares") else None
    diag, warn = _trust(space, X, f, r.x, r.fval, log["last"], noise, plateau)
    res = CalibrationResult(best, r.fval, r.exitflag, r.message, r.iterations, r.evaluations, *counts, 0.0,
                            hist, rec, method, diag, warn, None, spts, space)
    counts = (evaluator.computed, evaluator.served)
    if uncertainty and np.sum(np.isfinite(f)) >= 3:
        from .surrogate import one_blas_thread
        from .trust import check_points, intervals, judge_checks
        with one_blas_thread():
            iv = intervals(space, X, f, se, best_se=_standard_error(rec) if rec is not None else None, seed=seed)
        if check:
            pts = check_points(space, iv)
            recs = evaluator.evaluate([c["values"] for c in pts]) if pts else []
            with one_blas_thread():
                iv.checks = judge_checks(space, iv, pts, recs)
            bad = [c for c in iv.checks if not c["agrees"]]
            if len(bad) > CHECK_TOLERANCE * len(iv.checks):     # single noisy checks near T disagree at times
                res.warnings.append(f"{len(bad)} of {len(iv.checks)} interval checks disagree with the surrogate's "
                                    "region (" + "; ".join(f"{c['parameter']} {c['where']} the {c['side']} end: J "
                                                           f"{c['objective']:.4g} vs threshold {iv.threshold:.4g}"
                                                           for c in bad) + "): read the intervals with care")
        res.intervals = iv
    res.check_runs = {"computed": evaluator.computed - counts[0], "served": evaluator.served - counts[1]}
    res.wall_time_s = time.perf_counter() - t0
    return res


def _trust(space, X, f, best_x, best_f, last, noise, plateau):
    from .trust import fit_warnings
    return fit_warnings(space, X, f, best_x, best_f, last if last is not None else X[-1:], noise, plateau)
