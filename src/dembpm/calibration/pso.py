"""Particle swarm optimisation with the semantics of MATLAB's ``particleswarm`` (Global
Optimization Toolbox; Kennedy & Eberhart with the adaptive-neighbourhood modifications of
Mezura-Montes & Coello Coello and Pedersen), evaluated one swarm iteration at a time as a batch.

Initialisation: n = SwarmSize particles uniform in [lb, ub] (rows of ``initial_swarm`` first),
velocities uniform in [−r, r], r = ub − lb; p(i) = x(i); b = min f(p), d = argmin; neighbourhood
size N = minN = max(2, ⌊n·MinNeighborsFraction⌋); inertia W = max(InertiaRange) (min when the
range is negative); stall counter c = 0.

One iteration, for every particle i:

1. a random neighbourhood: i itself and N − 1 other particles; g = the best p among them;
2. v = W·v + y1·u1∘(p − x) + y2·u2∘(g − x), u1, u2 ~ U(0, 1)ⁿᵛᵃʳˢ (y1 = SelfAdjustmentWeight,
   y2 = SocialAdjustmentWeight); a non-finite new velocity keeps the old one;
3. x = x + v; components outside a bound are set to the bound and their velocity to 0;
4. the whole swarm is evaluated as one batch; p(i) = x(i) where f(x(i)) < f(p(i)).

Then, if the best value b improved: c = max(0, c − 1), N = minN; otherwise c = c + 1,
N = min(N + minN, n).  After either branch W = 2W when c < 2, W = W/2 when c > 5, clipped to
InertiaRange.  (MATLAB's documentation lists the inertia rule under the "improved" branch; its
implementation applies it every iteration, so a stalled swarm slows down — we follow the
implementation: with the documented nesting a swarm that stalls at W = 1.1 never recovers.)

Stops (exit flags as MATLAB's): 1 — the relative change of b over the last MaxStallIterations
iterations, |b_old − b| / max(1, |b|), is ≤ FunctionTolerance; 0 — MaxIterations (or our
``max_evaluations`` budget) reached; −3 — b ≤ ObjectiveLimit.

Random draws come from one seeded ``numpy.random.Generator`` (PCG64) in a fixed order, so one
seed gives one sequence of points — whatever executor evaluates them, in whatever order they
finish.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as V


@dataclass(frozen=True)
class PSOOptions:
    """MATLAB names in brackets; defaults are MATLAB's (None = derived from the dimension)."""
    swarm_size: int | None = None                 # [SwarmSize] min(100, 10·nvars)
    inertia_range: tuple = (0.1, 1.1)             # [InertiaRange]
    self_weight: float = 1.49                     # [SelfAdjustmentWeight]
    social_weight: float = 1.49                   # [SocialAdjustmentWeight]
    min_neighbors_fraction: float = 0.25          # [MinNeighborsFraction]
    max_iterations: int | None = None             # [MaxIterations] 200·nvars
    max_stall_iterations: int = 20                # [MaxStallIterations]
    function_tolerance: float = 1e-6              # [FunctionTolerance]
    objective_limit: float = -math.inf            # [ObjectiveLimit]
    max_evaluations: int | None = None            # not in MATLAB: a budget of function evaluations

    def __post_init__(self):
        if self.swarm_size is not None:
            V.integer("pso.swarm_size", self.swarm_size, 2)
        lo, hi = (V.number("pso.inertia_range", w, "-") for w in self.inertia_range)
        if lo * hi < 0 or lo > hi:
            raise V.ParameterError(f"pso.inertia_range = {self.inertia_range}: two numbers of one sign, lo ≤ hi")
        V.number("pso.self_weight", self.self_weight, "-", 0.0, math.inf, hi_open=True)
        V.number("pso.social_weight", self.social_weight, "-", 0.0, math.inf, hi_open=True)
        V.number("pso.min_neighbors_fraction", self.min_neighbors_fraction, "-", 0.0, 1.0)
        if self.max_iterations is not None:
            V.integer("pso.max_iterations", self.max_iterations, 0)
        V.integer("pso.max_stall_iterations", self.max_stall_iterations, 1)
        V.number("pso.function_tolerance", self.function_tolerance, "-", 0.0, math.inf, hi_open=True)
        if self.max_evaluations is not None:
            V.integer("pso.max_evaluations", self.max_evaluations, 1)


@dataclass
class PSOResult:
    x: np.ndarray                  # best point (search coordinates)
    fval: float
    exitflag: int
    message: str
    iterations: int
    evaluations: int
    history: list = field(default_factory=list)     # per iteration: dict(iteration, best, mean, ...)


class ParticleSwarm:
    """``ParticleSwarm(lb, ub, options, seed).minimize(batch_fun)``: ``batch_fun(X)`` takes an
    (m, nvars) array and returns m objective values (+inf for failed points)."""

    def __init__(self, lb, ub, options: PSOOptions | None = None, seed: int = 0, initial_swarm=None):
        self.lb = np.asarray(lb, float).reshape(-1)
        self.ub = np.asarray(ub, float).reshape(-1)
        if self.lb.shape != self.ub.shape or len(self.lb) == 0:
            raise V.ParameterError("pso: lb and ub must be vectors of one length ≥ 1")
        if not (np.all(np.isfinite(self.lb)) and np.all(np.isfinite(self.ub))) or np.any(self.lb >= self.ub):
            raise V.ParameterError(f"pso: bounds must be finite with lb < ub, got lb={self.lb}, ub={self.ub}")
        self.options = options or PSOOptions()
        self.seed = V.integer("seed", seed, 0)
        self.initial_swarm = None if initial_swarm is None else np.atleast_2d(np.asarray(initial_swarm, float))
        nv = len(self.lb)
        o = self.options
        self.n = o.swarm_size if o.swarm_size is not None else min(100, 10 * nv)
        self.max_iterations = o.max_iterations if o.max_iterations is not None else 200 * nv
        if self.initial_swarm is not None and (self.initial_swarm.shape[1] != nv
                                               or len(self.initial_swarm) > self.n):
            raise V.ParameterError(f"pso: initial_swarm must have ≤ {self.n} rows of {nv} coordinates")

    def minimize(self, batch_fun, callback=None) -> PSOResult:
        """Run to a stop.  ``callback(state)`` after the initial swarm and every iteration gets a
        dict (iteration, best, best_x, mean, evaluations, inertia, neighborhood, stall); it may
        return True to stop (exit flag −1, as a MATLAB output function)."""
        o = self.options
        rng = np.random.default_rng(self.seed)
        n, nv = self.n, len(self.lb)
        lb, ub = self.lb, self.ub
        r = ub - lb
        x = lb + rng.random((n, nv)) * r
        if self.initial_swarm is not None:
            k = len(self.initial_swarm)
            x[:k] = np.clip(self.initial_swarm, lb, ub)
        v = -r + 2.0 * r * rng.random((n, nv))
        f = self._eval(batch_fun, x)
        evals = n
        p, fp = x.copy(), f.copy()
        ib = int(np.argmin(fp))
        b, d = float(fp[ib]), p[ib].copy()
        min_n = max(2, int(math.floor(n * o.min_neighbors_fraction)))
        min_n = min(min_n, n)
        N = min_n
        lo_w, hi_w = sorted(o.inertia_range)
        W = hi_w if hi_w > 0 else lo_w
        c = 0
        best_hist = [b]
        history = []
        it = 0

        def report():
            st = {"iteration": it, "best": b, "best_x": d.copy(), "mean": float(np.mean(f[np.isfinite(f)]))
                  if np.any(np.isfinite(f)) else math.inf, "evaluations": evals, "inertia": W,
                  "neighborhood": N, "stall": c}
            history.append({k: (v_.tolist() if isinstance(v_, np.ndarray) else v_) for k, v_ in st.items()})
            return bool(callback(st)) if callback is not None else False

        if report():
            return PSOResult(d, b, -1, "stopped by the callback", it, evals, history)
        flag, msg = self._stop(it, b, best_hist, evals)
        while flag is None:
            it += 1
            # 1. neighbourhoods: self + N − 1 others, drawn without replacement
            best_nb = np.empty(n, dtype=np.int64)
            for i in range(n):
                others = rng.permutation(n - 1)[:N - 1]
                others = others + (others >= i)
                nb = np.concatenate(([i], others))
                best_nb[i] = nb[int(np.argmin(fp[nb]))]
            g = p[best_nb]
            # 2. velocities
            u1 = rng.random((n, nv))
            u2 = rng.random((n, nv))
            vn = W * v + o.self_weight * u1 * (p - x) + o.social_weight * u2 * (g - x)
            bad = ~np.all(np.isfinite(vn), axis=1)
            vn[bad] = v[bad]
            v = vn
            # 3. positions and bounds (a non-finite coordinate keeps the old one)
            xn = x + v
            x = np.where(np.isfinite(xn), xn, x)
            low, high = x < lb, x > ub
            x = np.where(low, lb, np.where(high, ub, x))
            v = np.where(low | high, 0.0, v)
            # 4. evaluate the swarm as one batch
            f = self._eval(batch_fun, x)
            evals += n
            imp = f < fp
            p[imp] = x[imp]
            fp[imp] = f[imp]
            ib = int(np.argmin(fp))
            if math.isfinite(fp[ib]) and fp[ib] < b:
                b, d = float(fp[ib]), p[ib].copy()
                c = max(0, c - 1)
                N = min_n
            else:
                c += 1
                N = min(N + min_n, n)
            if c < 2:
                W = 2.0 * W
            elif c > 5:
                W = 0.5 * W
            W = min(max(W, lo_w), hi_w)
            best_hist.append(b)
            if report():
                return PSOResult(d, b, -1, "stopped by the callback", it, evals, history)
            flag, msg = self._stop(it, b, best_hist, evals)
        return PSOResult(d, b, flag, msg, it, evals, history)

    def _eval(self, batch_fun, x):
        f = np.asarray(batch_fun(x.copy()), float).reshape(-1)
        if len(f) != len(x):
            raise V.ParameterError(f"pso: the batch function returned {len(f)} values for {len(x)} points")
        return np.where(np.isnan(f), math.inf, f)

    def _stop(self, it, b, best_hist, evals):
        o = self.options
        if b <= o.objective_limit:
            return -3, f"best objective {b:g} ≤ objective limit {o.objective_limit:g}"
        w = o.max_stall_iterations
        if it > w:
            old = best_hist[it - w + 1] if w > 1 else best_hist[it - 1]
            change = abs(old - b) / max(1.0, abs(b)) if math.isfinite(old) else math.inf
            if change <= o.function_tolerance:
                return 1, (f"relative change of the best objective over the last {w} iterations "
                           f"≤ function tolerance {o.function_tolerance:g}")
        if it >= self.max_iterations:
            return 0, f"maximum number of iterations {self.max_iterations} reached"
        if o.max_evaluations is not None and evals + self.n > o.max_evaluations:
            return 0, f"evaluation budget {o.max_evaluations}: another iteration would exceed it"
        return None, ""
