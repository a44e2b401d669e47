"""How far a calibration is to be trusted: warnings about the fit (theory.md (57)) and an
interval for every calibrated parameter (theory.md (58)), for either optimiser.

Warnings, each with the numbers behind it:

* **on a bound** — the best point lies within 0.5 % of its search range from a bound of a
  parameter: the optimum may lie outside the domain, or the search was held there;
* **piled up on a bound** — ≥ 25 % of all evaluations sit exactly on one bound of a parameter
  (a swarm clips its particles to the bounds: the tell-tale of a search that found nothing
  better inside);
* **far above the noise** — the best J exceeds ``NOISE_FACTOR`` × the noise level of J: with an
  ensemble objective the scatter of the granules' scored forces, Σᵢ s²(xᵢ) (the J that even
  the true parameters would leave, theory.md (57)); with one granule, where no scatter is
  known, ``PLATEAU_SHARE`` × the target's own Σᵢ F²(xᵢ) (the J of a granule that carries no
  load);
* **collapsed** — the last round (swarm iteration or batch) spans < 1 % of every parameter's
  range *and* one of the warnings above holds: the search stopped exploring at a point that
  is not a fit.  (A collapse onto a point that fits within the noise is convergence: it is
  recorded, not warned about.)

The interval (theory.md (58)): the surrogate of J (:mod:`~dembpm.calibration.surrogate`) is
fitted to every evaluation; T = J*_model + SE, with J*_model the model's lowest J and SE the
standard error of J at the best point (the granules' scatter / √K; with one granule, where
no scatter is known, the RMS difference between J and the model at the 10 best points — how
rugged J is about the optimum); the region R = {p : J_model(p) ≤ T}, read on a dense cloud of points;
each parameter's interval is R's extent along it, and the region's point where that extent is
reached is the interval's *end point* (all parameters: in a diagonal valley — a softer granule
with stronger bonds — it lies off the parameter's axis through the best point).
``check_points`` lists, per parameter and end, the point half-way from the best point to the end
point (inside) and half as far again beyond it on the same line (outside): evaluated, the inside
ones should score ≤ T + SE (their own noise allowed), the outside ones > T.  Checked along the line
to the end point, not along the axis, the checks probe the region where it reaches furthest: along
a valley, where a model fitted to points near its own best closes the region too early.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

BOUND_TOL = 0.005             # fraction of a parameter's search range: "on the bound"
PILE_SHARE = 0.25             # share of the evaluations on one bound that is "piled up"
COLLAPSE_SPAN = 0.01          # span of the last round, fraction of each range: "collapsed"
NOISE_FACTOR = 3.0            # best J > this × the noise level: "far above the noise"
PLATEAU_SHARE = 0.10          # one granule: best J > this share of Σ F_exp²
CLOUD = 2 ** 14               # Sobol' points of the region cloud
LOCAL = 4096                  # points of each local cloud around the model's best
NEAR_POINTS = 10              # one granule: the best evaluated points whose scatter about the model is the SE


def fit_warnings(space, X, f, best_x, best_f, last_round, noise_level=None, plateau=None) -> tuple:
    """(diagnostics dict, warnings list) of a finished optimisation.  ``X``, ``f``: every
    evaluation (search coordinates, objective); ``last_round``: the points of the last swarm
    iteration or batch; ``noise_level``: Σᵢ s²(xᵢ) of the best point's granules (None: one
    granule); ``plateau``: the target's Σ F² (None: unknown)."""
    lb, ub = space.search_bounds
    rng = ub - lb
    X = np.atleast_2d(np.asarray(X, float))
    best_x = np.asarray(best_x, float)
    warnings, diag = [], {"evaluations": int(len(X)), "best_objective": float(best_f)}
    on_bound = []
    for k, p in enumerate(space):
        for side, b in (("lower", lb[k]), ("upper", ub[k])):
            if abs(best_x[k] - b) <= BOUND_TOL * rng[k]:
                on_bound.append({"parameter": p.name, "bound": side, "value": p.from_search(b), "unit": p.unit})
                warnings.append(f"the best point lies on the {side} bound of {p.name} ({p.from_search(b):.4g} "
                                f"{p.unit}): the optimum may lie outside the domain, or the search was held there")
    diag["best_on_bound"] = on_bound
    piles = []
    for k, p in enumerate(space):
        for side, b in (("lower", lb[k]), ("upper", ub[k])):
            n = int(np.sum(np.abs(X[:, k] - b) <= 1e-12 * rng[k]))
            if n:
                piles.append({"parameter": p.name, "bound": side, "evaluations": n, "share": n / len(X)})
            if len(X) and n / len(X) >= PILE_SHARE:
                warnings.append(f"{n} of {len(X)} evaluations ({100 * n / len(X):.0f} %) sit on the {side} bound of "
                                f"{p.name}: the search piled up there")
    diag["on_bounds"] = piles
    last = np.atleast_2d(np.asarray(last_round, float))
    span = (np.max(last, axis=0) - np.min(last, axis=0)) / rng if len(last) else np.full(len(rng), np.nan)
    diag["last_round_span"] = {p.name: float(s) for p, s in zip(space, span)}
    collapsed = bool(len(last) > 1 and np.all(span < COLLAPSE_SPAN))
    diag["collapsed"] = collapsed
    far = None
    if noise_level is not None and math.isfinite(noise_level) and noise_level > 0:
        diag["noise_level"] = float(noise_level)
        diag["best_over_noise"] = float(best_f / noise_level)
        if best_f > NOISE_FACTOR * noise_level:
            far = (f"the best J ({best_f:.4g}) is {best_f / noise_level:.1f} × the noise level of J "
                   f"({noise_level:.4g}: the granules' scatter, Σ s²): the fit misses the target by more than "
                   "the granules' variability explains")
    elif plateau is not None and plateau > 0:
        diag["noise_level"] = None
        diag["best_over_target_sum_of_squares"] = float(best_f / plateau)
        if best_f > PLATEAU_SHARE * plateau:
            far = (f"the best J ({best_f:.4g}) is {100 * best_f / plateau:.0f} % of the target's own Σ F² "
                   f"({plateau:.4g}, the J of a granule that carries no load); no noise level is known with one "
                   "granule ([spt] granules ≥ 2 gives one)")
    if far:
        warnings.append(far)
    diag["far_above_noise"] = far is not None
    if collapsed and (on_bound or far):
        warnings.append(f"the last round collapsed onto one point (it spans < {100 * COLLAPSE_SPAN:g} % of every "
                        "parameter's range) that is not a fit: the search stopped exploring; try the other method, "
                        "another seed or a larger swarm")
    diag["trusted"] = not warnings
    return diag, warnings


@dataclass
class Intervals:
    """Per parameter: the interval [lo, hi] (its unit), the model's best value, whether the
    interval reaches a bound of the domain; the threshold and how it was set."""
    best: dict                      # the model's best point {name: value}
    lo: dict
    hi: dict
    open_at: dict                   # {name: [] | ["lower"] | ["upper"] | both}
    threshold: float                # T [objective unit]
    model_best: float               # J*_model
    se: float                       # the SE that sets T
    se_source: str                  # "granules" or "model residuals"
    region_points: int
    checks: list = field(default_factory=list)
    model: object = None
    ends: dict = field(default_factory=dict)   # {name: {"lower": point, "upper": point}}: where R reaches lo, hi

    def to_dict(self, space) -> dict:
        return {"threshold": self.threshold, "model_best_objective": self.model_best, "se": self.se,
                "se_source": self.se_source, "region_points": self.region_points,
                "parameters": {p.name: {"unit": p.unit, "best": self.best[p.name], "lo": self.lo[p.name],
                                        "hi": self.hi[p.name], "open_at": self.open_at[p.name],
                                        "end_points": self.ends.get(p.name, {})} for p in space},
                "checks": self.checks}


def intervals(space, X, f, se=None, best_se=None, seed: int = 0) -> Intervals:
    """The intervals of theory.md (58) from every evaluation (``X`` search coordinates, ``f``,
    ``se`` the standard error of each J, NaN unknown); ``best_se``: the SE of J at the best
    evaluated point (None: the model's noise)."""
    from scipy.stats import qmc
    from .surrogate import Surrogate
    lb, ub = space.search_bounds
    model = Surrogate(lb, ub, X, f, se, seed=seed)
    d = len(lb)
    rng = np.random.default_rng([int(seed), 0x1E7])
    Z = qmc.Sobol(d=d, scramble=True, rng=rng).random_base2(int(math.log2(CLOUD)))
    fin = np.isfinite(model.f)
    zb = model.unit(model.X[fin][np.argmin(model.predict_J(model.X[fin]))])[0]
    clouds = [Z] + [np.clip(zb + s * rng.standard_normal((LOCAL, d)), 0.0, 1.0) for s in (0.01, 0.03, 0.1)]
    axes = []
    for k in range(d):                       # lines through the best point along each parameter
        line = np.repeat(zb[None, :], 401, axis=0)
        line[:, k] = np.linspace(0.0, 1.0, 401)
        axes.append(line)
    cloud = model.search(np.vstack(clouds + axes))
    J = model.predict_J(cloud)
    ib = int(np.argmin(J))
    jstar = float(J[ib])
    if best_se is not None and math.isfinite(best_se) and best_se > 0:
        se_T, src = float(best_se), "granules"
    else:                                    # one granule: how far J scatters about the model near the best
        Xf, ff = model.X[fin], model.f[fin]
        near = np.argsort(ff, kind="stable")[:NEAR_POINTS]
        r = ff[near] - model.predict_J(Xf[near])
        se_T, src = float(math.sqrt(np.mean(r * r))), "model residuals"
    T = jstar + se_T
    inside = J <= T
    R = cloud[inside]
    best = space.values(cloud[ib])
    lo, hi, open_at, ends = {}, {}, {}, {}
    for k, p in enumerate(space):
        i_lo, i_hi = int(np.argmin(R[:, k])), int(np.argmax(R[:, k]))
        a, b = float(R[i_lo, k]), float(R[i_hi, k])
        lo[p.name], hi[p.name] = p.from_search(a), p.from_search(b)
        ends[p.name] = {"lower": space.values(R[i_lo]), "upper": space.values(R[i_hi])}
        tol = 1e-3 * (ub[k] - lb[k])
        open_at[p.name] = [s for s, hit in (("lower", a <= lb[k] + tol), ("upper", b >= ub[k] - tol)) if hit]
    return Intervals(best, lo, hi, open_at, T, jstar, se_T, src, int(np.sum(inside)), [], model, ends)


def check_points(space, iv: Intervals) -> list:
    """The points that check the intervals: per parameter and end, on the line from the model's
    best point to the region's end point (:attr:`Intervals.ends`), half-way to it (inside) and
    half as far again beyond it (outside; skipped where it leaves the domain or the interval
    reaches the bound)."""
    lb, ub = space.search_bounds
    xb = space.search(iv.best)
    out = []
    for k, p in enumerate(space):
        for side in ("lower", "upper"):
            e = space.search(iv.ends[p.name][side])
            for where, x in (("inside", xb + 0.5 * (e - xb)), ("outside", e + 0.5 * (e - xb))):
                if where == "outside" and (np.any(x < lb) or np.any(x > ub) or side in iv.open_at[p.name]):
                    continue
                out.append({"parameter": p.name, "side": side, "where": where, "values": space.values(x)})
    return out


def judge_checks(space, iv: Intervals, checks: list, records) -> list:
    """Each check point with its evaluated J, its SE (None: one granule), the model's J there and
    whether it agrees with the interval (inside: J ≤ T + its SE; outside: J > T)."""
    out = []
    for c, rec in zip(checks, records):
        J = float(rec.objective)
        s, k = rec.summary.get("objective_sd"), rec.summary.get("granules", 1)
        se = float(s) / math.sqrt(k) if s is not None and k and k > 1 else None
        model = float(iv.model.predict_J(space.search(c["values"])[None, :])[0])
        ok = (J <= iv.threshold + (se or 0.0)) if c["where"] == "inside" else (J > iv.threshold)
        out.append({**c, "objective": J, "se": se, "model_objective": model, "agrees": bool(ok)})
    return out
