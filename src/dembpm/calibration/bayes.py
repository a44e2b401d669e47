"""Surrogate-assisted (Bayesian) optimisation in batches, theory.md (56): the "bayes" method
beside the particle swarm.

1. A space-filling initial design: ``initial_points`` (default 10 per parameter, as the PSO's
   first swarm) Latin-hypercube points in the search box
   (``scipy.stats.qmc.LatinHypercube``, centred discrepancy optimised; the rows of ``initial``
   first), evaluated as one batch.
2. Each round: the Gaussian-process model of ln J (:class:`~dembpm.calibration.surrogate.Surrogate`)
   is fitted to every evaluation so far, with each ensemble point's own noise (the scatter of
   its granules); ``batch_size`` points are picked one after the other, each maximising the
   expected improvement (EI) of ln J over the model's best mean at an evaluated point, the
   model told after each pick that the point came out at its predicted mean (the "kriging
   believer": the next pick goes elsewhere); the q points are evaluated as one batch (the
   local workers, a Dask cluster or one GPU batch).  EI is maximised over a scrambled Sobol'
   cloud of the box and clouds around the best points, then polished by L-BFGS-B.
3. Stops (exit flags as the PSO's): 1 — once ``min_evaluations`` points are in, the largest
   EI of a round stayed below ``ei_tolerance`` (in ln J: 1e-3 ≈ 0.1 % of J) and the best J did
   not improve, for ``stall_rounds`` rounds; 0 — the budget ``max_evaluations`` (or
   ``max_rounds``) is used up; −1 — stopped by the callback.  (Without the minimum a model
   fitted to a design that fell on a plateau sees nothing to gain and would stop at once.)

Every random draw comes from one seeded ``numpy.random.Generator`` in a fixed order and the
model fit is deterministic, so one seed gives one sequence of points: a study stopped and run
again replays it from the evaluation store and computes only what is missing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as V
from .surrogate import Surrogate, expected_improvement, one_blas_thread


@dataclass(frozen=True)
class BayesOptions:
    """Options of the "bayes" method (None = derived from the number of parameters d)."""
    batch_size: int = 4                     # q points per round (one batch of the executor)
    initial_points: int | None = None       # the initial design: default max(10·d, q) (the PSO's first swarm)
    max_evaluations: int | None = None      # budget of points: default initial + 20·d
    max_rounds: int | None = None           # rounds after the initial design
    min_evaluations: int | None = None      # before the EI stop may end it: default initial + 10·d
    ei_tolerance: float = 1e-3              # stop when the largest EI (ln J) stays below this …
    stall_rounds: int = 3                   # … for this many rounds
    xi: float = 0.0                         # EI exploration offset (ln J)

    def __post_init__(self):
        V.integer("[optimizer] batch_size", self.batch_size, 1)
        if self.initial_points is not None:
            V.integer("[optimizer] initial_points", self.initial_points, 2)
        if self.max_evaluations is not None:
            V.integer("[optimizer] max_evaluations", self.max_evaluations, 2)
        if self.max_rounds is not None:
            V.integer("[optimizer] max_rounds", self.max_rounds, 0)
        if self.min_evaluations is not None:
            V.integer("[optimizer] min_evaluations", self.min_evaluations, 0)
        V.number("[optimizer] ei_tolerance", self.ei_tolerance, "ln J", 0.0, math.inf, hi_open=True)
        V.integer("[optimizer] stall_rounds", self.stall_rounds, 1)
        V.number("[optimizer] xi", self.xi, "ln J", 0.0, math.inf, hi_open=True)

    def resolved(self, nvars: int) -> tuple:
        """(initial points, budget, minimum before the EI stop) for ``nvars`` parameters."""
        n0 = self.initial_points if self.initial_points is not None else max(10 * nvars, self.batch_size)
        budget = self.max_evaluations if self.max_evaluations is not None else n0 + 20 * nvars
        if budget < n0:
            raise V.ParameterError(f"[optimizer] max_evaluations = {budget} points is below the initial design of "
                                   f"{n0} points ([optimizer] initial_points; default max(10 × {nvars} parameters, "
                                   "batch_size)): give a budget ≥ the initial points")
        least = self.min_evaluations if self.min_evaluations is not None else min(n0 + 10 * nvars, budget)
        return n0, budget, least


@dataclass
class BayesResult:
    x: np.ndarray                  # best evaluated point (search coordinates)
    fval: float
    exitflag: int
    message: str
    iterations: int                # rounds after the initial design
    evaluations: int
    history: list = field(default_factory=list)
    model: Surrogate | None = None


CANDIDATES = 4096                  # Sobol' points per pick
MIN_DISTANCE = 1e-3                # a pick this close (fraction of the box) to an evaluated point is refused:
                                   # that point would be served from the store and tell nothing new
LOCAL = 256                        # points per cloud around each of the best points
LOCAL_SCALES = (0.01, 0.05, 0.2)   # cloud widths, fractions of the box


class BayesianOptimizer:
    """``BayesianOptimizer(lb, ub, options, seed, initial).minimize(batch_fun)``: ``batch_fun(X)``
    takes an (m, d) array of search coordinates and returns m objectives (+inf: failed), or a
    pair (objectives, standard errors) — the errors of ensemble means, NaN where unknown."""

    def __init__(self, lb, ub, options: BayesOptions | None = None, seed: int = 0, initial=None):
        self.lb = np.asarray(lb, float).reshape(-1)
        self.ub = np.asarray(ub, float).reshape(-1)
        if self.lb.shape != self.ub.shape or len(self.lb) == 0 or np.any(~(self.lb < self.ub)):
            raise V.ParameterError(f"bayes: bounds must be vectors of one length with lb < ub, got {self.lb}, {self.ub}")
        self.options = options or BayesOptions()
        self.seed = V.integer("seed", seed, 0)
        self.n0, self.budget, self.least = self.options.resolved(len(self.lb))
        self.initial = None if initial is None else np.atleast_2d(np.asarray(initial, float))
        if self.initial is not None and (self.initial.shape[1] != len(self.lb) or len(self.initial) > self.n0):
            raise V.ParameterError(f"bayes: initial points must be ≤ {self.n0} rows of {len(self.lb)} coordinates")

    def design(self, rng) -> np.ndarray:
        from scipy.stats import qmc
        d = len(self.lb)
        Z = qmc.LatinHypercube(d=d, scramble=True, optimization="random-cd", rng=rng).random(self.n0)
        X = self.lb + Z * (self.ub - self.lb)
        if self.initial is not None:
            X[:len(self.initial)] = np.clip(self.initial, self.lb, self.ub)
        return X

    def minimize(self, batch_fun, callback=None) -> BayesResult:
        o = self.options
        rng = np.random.default_rng(self.seed)
        X = self.design(rng)
        f, se = self._eval(batch_fun, X)
        history, stall, rounds = [], 0, 0
        model = None

        def report(ei_max, batch):
            ib = int(np.argmin(f))
            st = {"iteration": rounds, "best": float(f[ib]), "best_x": X[ib].copy(),
                  "mean": float(np.mean(f[np.isfinite(f)])) if np.any(np.isfinite(f)) else math.inf,
                  "evaluations": len(f), "ei_max": ei_max, "batch": batch.tolist(),
                  "model_noise_sd_ln": None if model is None else model.noise_sd_ln}
            history.append({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in st.items()})
            return bool(callback(st)) if callback is not None else False

        def result(flag, msg):
            ib = int(np.argmin(f))
            return BayesResult(X[ib].copy(), float(f[ib]), flag, msg, rounds, len(f), history, model)

        if report(None, X):
            return result(-1, "stopped by the callback")
        while True:
            if len(f) >= self.budget:
                return result(0, f"evaluation budget {self.budget} reached")
            if o.max_rounds is not None and rounds >= o.max_rounds:
                return result(0, f"maximum number of rounds {o.max_rounds} reached")
            q = min(o.batch_size, self.budget - len(f))
            with one_blas_thread():
                model = Surrogate(self.lb, self.ub, X, f, se, seed=self.seed + rounds)
                batch, ei_max = self.propose(model, q, rng)
            rounds += 1
            fb, seb = self._eval(batch_fun, batch)
            before = float(np.min(f))
            X, f, se = np.vstack([X, batch]), np.concatenate([f, fb]), np.concatenate([se, seb])
            if report(ei_max, batch):
                return result(-1, "stopped by the callback")
            stall = stall + 1 if ei_max < o.ei_tolerance and not float(np.min(f)) < before else 0
            if stall >= o.stall_rounds and len(f) >= self.least:
                return result(1, f"largest expected improvement below {o.ei_tolerance:g} (ln J) and no better point "
                                 f"for {o.stall_rounds} rounds")

    def propose(self, model: Surrogate, q: int, rng) -> tuple:
        """q points by sequential EI with kriging-believer updates; the largest EI of the first pick."""
        from scipy.optimize import minimize
        from scipy.stats import qmc
        d = len(self.lb)
        m_obs, _ = model.predict(model.X[np.isfinite(model.f)])
        best = float(np.min(m_obs))
        order = np.argsort(np.where(np.isfinite(model.f), model.f, np.inf), kind="stable")
        picks, first = [], None
        cur = model
        sobol = qmc.Sobol(d=d, scramble=True, rng=rng).random_base2(int(math.ceil(math.log2(CANDIDATES))))
        centres = model.unit(model.X[order[:5]])
        local = [np.clip(c + s * rng.standard_normal((LOCAL, d)), 0.0, 1.0) for c in centres for s in LOCAL_SCALES]
        cloud = np.vstack([sobol, *local])
        for _ in range(q):
            cand = np.vstack([cloud, *(np.clip(model.unit(p) + s * rng.standard_normal((LOCAL, d)), 0, 1)
                                       for p in picks[-1:] for s in LOCAL_SCALES)]) if picks else cloud

            def neg_ei(z, cur=cur):
                m, s = cur.predict(cur.search(np.atleast_2d(z)))
                return -expected_improvement(m, s, best, self.options.xi)
            known = cur.Z                                   # evaluated points and earlier picks

            def fresh(Z, known=known):
                dist = np.max(np.abs(np.atleast_2d(Z)[:, None, :] - known[None, :, :]), axis=2)
                return np.min(dist, axis=1) > MIN_DISTANCE
            ei = np.where(fresh(cand), -neg_ei(cand), -1.0)
            top = np.argsort(-ei, kind="stable")[:3]
            z_best, ei_best = cand[top[0]], float(ei[top[0]])
            for t in top:                                   # polish the best candidates
                r = minimize(lambda z: float(neg_ei(z)[0]), cand[t], method="L-BFGS-B", bounds=[(0.0, 1.0)] * d,
                             options={"maxiter": 50})
                z = np.clip(r.x, 0.0, 1.0)
                if r.success and -r.fun > ei_best and fresh(z)[0]:
                    z_best, ei_best = z, float(-r.fun)
            ei_best = max(ei_best, 0.0)
            x = model.search(z_best)[0]
            picks.append(x)
            if first is None:
                first = ei_best
            m, _ = cur.predict(np.atleast_2d(x))
            cur = cur.with_point(x, float(m[0]))
        return np.array(picks), float(first)

    def _eval(self, batch_fun, X):
        out = batch_fun(X.copy())
        if isinstance(out, tuple):
            f, se = out
        else:
            f, se = out, np.full(len(X), np.nan)
        f = np.asarray(f, float).reshape(-1)
        se = np.asarray(se, float).reshape(-1)
        if len(f) != len(X) or len(se) != len(X):
            raise V.ParameterError(f"bayes: the batch function returned {len(f)} values for {len(X)} points")
        return np.where(np.isnan(f), math.inf, f), se
