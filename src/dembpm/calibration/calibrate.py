"""Calibration: particle swarm optimisation of a problem's parameters, every swarm iteration
evaluated as one batch through an :class:`~dembpm.calibration.evaluator.Evaluator`.

The swarm works in the space's search coordinates (log10 for log-scale parameters); the
problem sees parameter values in SI units.  Resume = run again with the same problem, seed and
options on the same store: the swarm replays its deterministic sequence of points, which the
store serves, and computes only what is missing — the result is the uninterrupted run's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .evaluator import Evaluator
from .pso import ParticleSwarm, PSOOptions


@dataclass
class CalibrationResult:
    best: dict                      # {name: value} [SI]
    objective: float
    exitflag: int
    message: str
    iterations: int
    evaluations: int                # function evaluations the swarm asked for
    computed: int                   # of those, computed in this session
    served: int                     # served from the store
    failed: int
    wall_time_s: float
    history: list = field(default_factory=list)
    best_record: object = None      # the store record of the best point (curve, summary)

    def to_dict(self) -> dict:
        return {"best": self.best, "objective": self.objective, "exitflag": self.exitflag, "message": self.message,
                "iterations": self.iterations, "evaluations": self.evaluations, "computed": self.computed,
                "served": self.served, "failed": self.failed, "wall_time_s": self.wall_time_s,
                "history": [{k: v for k, v in h.items()} for h in self.history],
                "best_summary": getattr(self.best_record, "summary", {})}


def calibrate(evaluator: Evaluator, options: PSOOptions | None = None, seed: int = 0, initial=None,
              callback=None) -> CalibrationResult:
    """Minimise the problem's objective with MATLAB-particleswarm semantics.

    ``initial``: optional list of {name: value} points for the first swarm rows (e.g. the
    preset's values).  ``callback(state)``: after every iteration (see :class:`ParticleSwarm`),
    with ``state['evaluator']`` added; return True to stop."""
    space = evaluator.problem.space
    lb, ub = space.search_bounds
    init = None if not initial else np.array([space.search(p) for p in initial])
    pso = ParticleSwarm(lb, ub, options, seed=seed, initial_swarm=init)
    t0 = time.perf_counter()

    def batch(X):
        recs = evaluator.evaluate([space.values(x) for x in X])
        return np.array([r.objective for r in recs])

    def cb(state):
        state["evaluator"] = evaluator
        state["best_values"] = space.values(state["best_x"])
        return callback(state) if callback is not None else False

    r = pso.minimize(batch, cb)
    computed, served, failed = evaluator.computed, evaluator.served, evaluator.failed
    best = space.values(r.x)
    rec = evaluator.evaluate([best])[0] if math.isfinite(r.fval) else None      # from the store
    hist = []
    for h in r.history:
        h = dict(h)
        h["best_values"] = space.values(h.pop("best_x"))
        hist.append(h)
    return CalibrationResult(best, r.fval, r.exitflag, r.message, r.iterations, r.evaluations, computed, served,
                             failed, time.perf_counter() - t0, hist, rec)
