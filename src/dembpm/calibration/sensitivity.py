"""Sensitivity analysis, theory.md (52).

* :func:`one_at_a_time` — the study's method: from a base point, each parameter in turn is
  multiplied and divided by ``factor`` (10); the relative change of the crushing force and of
  the crushing displacement against the base run is reported and a parameter is flagged
  *sensitive* when either changes by ≥ ``threshold`` (5 %) in either direction.
* :func:`morris` — Morris elementary-effects screening through SALib: ``trajectories``
  trajectories on a ``levels``-level grid over the search domain (search coordinates: log10
  for log-scale parameters), μ*, σ and the μ* confidence per parameter and output.

Both send their whole design as one batch through an evaluator, so they run in parallel,
store every run, and resume or reuse points like a calibration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import ParameterError
from .evaluator import Evaluator

OUTPUTS = ("crushing_force_N", "crushing_displacement_m")


def _out(rec, name):
    if rec.status != "ok":
        return math.nan
    if name == "objective":
        return rec.objective
    return float(rec.summary.get(name, math.nan))


@dataclass
class OATResult:
    base: dict
    base_outputs: dict
    rows: list = field(default_factory=list)   # one per parameter and direction
    sensitive: dict = field(default_factory=dict)
    factor: float = 10.0
    threshold: float = 0.05

    def to_dict(self) -> dict:
        return {"method": "one-at-a-time", "factor": self.factor, "threshold": self.threshold, "base": self.base,
                "base_outputs": self.base_outputs, "rows": self.rows, "sensitive": self.sensitive}


def one_at_a_time(evaluator: Evaluator, base: dict, factor: float = 10.0, threshold: float = 0.05,
                  outputs=OUTPUTS, clip: bool = False) -> OATResult:
    """Perturb each parameter of ``base`` by ×``factor`` and ÷``factor`` (``clip``: keep the
    perturbed values inside the parameter's domain)."""
    if not (isinstance(factor, (int, float)) and factor > 1.0):
        raise ParameterError(f"factor = {factor!r} must be a number > 1 (perturbation multiplier)")
    if not (isinstance(threshold, (int, float)) and 0.0 < threshold < 1.0):
        raise ParameterError(f"threshold = {threshold!r} must be a fraction in (0, 1)")
    space = evaluator.problem.space
    missing = [n for n in space.names if n not in base]
    if missing:
        raise ParameterError(f"base point must give every parameter: {space.names}; missing {missing}")
    base = {n: space[n].check(base[n], "base point: ") for n in space.names}
    for n, v in base.items():
        if not v > 0.0:
            raise ParameterError(f"base point: {n} = {v!r} {space[n].unit} must be > 0: the one-at-a-time rule "
                                 f"multiplies and divides each value by the factor ({factor:g})")
    points, labels = [dict(base)], [("base", "", 1.0)]
    for p in space:
        for direction, m in (("x", factor), ("/", 1.0 / factor)):
            v = base[p.name] * m
            if clip:
                v = min(max(v, p.lo), p.hi)
            q = dict(base)
            q[p.name] = v
            points.append(q)
            labels.append((p.name, direction, m))
    recs = evaluator.evaluate(points)
    b = recs[0]
    if b.status != "ok":
        raise ParameterError(f"the base run failed: {b.error}")
    base_out = {o: _out(b, o) for o in outputs}
    rows, sens = [], {n: False for n in space.names}
    for (name, direction, m), pt, rec in zip(labels[1:], points[1:], recs[1:]):
        row = {"parameter": name, "direction": f"{direction}{factor:g}", "value": pt[name],
               "unit": space[name].unit, "status": rec.status}
        flag = False
        for o in outputs:
            val = _out(rec, o)
            rel = (val - base_out[o]) / base_out[o] if base_out[o] not in (0.0,) and math.isfinite(val) else math.nan
            row[o] = val
            row[f"{o}_change"] = rel
            flag |= bool(math.isfinite(rel) and abs(rel) >= threshold)
        row["sensitive"] = flag
        sens[name] |= flag
        rows.append(row)
    return OATResult(dict(base), base_out, rows, sens, float(factor), float(threshold))


@dataclass
class MorrisResult:
    names: list
    outputs: dict              # output -> {"mu_star": [...], "sigma": [...], "mu_star_conf": [...], "mu": [...]}
    trajectories: int
    levels: int
    evaluations: int
    failed: int

    def to_dict(self) -> dict:
        return {"method": "morris", "parameters": self.names, "trajectories": self.trajectories,
                "levels": self.levels, "evaluations": self.evaluations, "failed": self.failed,
                "outputs": self.outputs}


def morris(evaluator: Evaluator, trajectories: int = 10, levels: int = 4, seed: int = 0,
           outputs=OUTPUTS) -> MorrisResult:
    """Morris screening over the whole search domain (SALib ``sample.morris`` /
    ``analyze.morris``).  As in SALib, an elementary effect is the output change per step divided
    by the step as a fraction of the parameter's search range — μ* is the effect of moving
    across the whole domain (its search coordinates: decades for a log parameter).  Failed runs
    are left out of the effects they touch (then μ*'s confidence is not computed: NaN)."""
    from SALib.analyze import morris as ma
    from SALib.sample import morris as ms
    if isinstance(trajectories, bool) or not isinstance(trajectories, int) or trajectories < 2:
        raise ParameterError(f"trajectories = {trajectories!r} must be an integer ≥ 2")
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2 or levels % 2:
        raise ParameterError(f"levels = {levels!r} must be an even integer ≥ 2")
    space = evaluator.problem.space
    lo, hi = space.search_bounds
    prob = {"num_vars": len(space), "names": space.names, "bounds": [[a, b] for a, b in zip(lo, hi)]}
    X = ms.sample(prob, trajectories, num_levels=levels, seed=seed)
    recs = evaluator.evaluate([space.values(x) for x in X])
    res = {}
    failed = sum(r.status != "ok" for r in recs)
    unit_X = (X - lo) / (hi - lo)
    for o in outputs:
        Y = np.array([_out(r, o) for r in recs])
        if np.all(np.isfinite(Y)):
            Si = ma.analyze(prob, X, Y, num_levels=levels, seed=seed, print_to_console=False)
            res[o] = {k: [float(v) for v in Si[k]] for k in ("mu", "mu_star", "sigma", "mu_star_conf")}
        else:
            res[o] = _morris_partial(unit_X, Y, len(space))
    return MorrisResult(space.names, res, trajectories, levels, len(recs), failed)


def _morris_partial(X, Y, k):
    """Elementary effects by hand when some runs failed (``X`` scaled to the unit cube):
    trajectories of k+1 points, each step changes one coordinate; effects whose two ends both
    succeeded are kept."""
    delta_ee = {j: [] for j in range(k)}
    for t in range(len(X) // (k + 1)):
        xs, ys = X[t * (k + 1):(t + 1) * (k + 1)], Y[t * (k + 1):(t + 1) * (k + 1)]
        for s in range(k):
            d = xs[s + 1] - xs[s]
            j = int(np.argmax(np.abs(d)))
            if d[j] != 0 and np.isfinite(ys[s]) and np.isfinite(ys[s + 1]):
                delta_ee[j].append((ys[s + 1] - ys[s]) / d[j])
    out = {"mu": [], "mu_star": [], "sigma": [], "mu_star_conf": []}
    for j in range(k):
        e = np.array(delta_ee[j])
        out["mu"].append(float(e.mean()) if len(e) else math.nan)
        out["mu_star"].append(float(np.abs(e).mean()) if len(e) else math.nan)
        out["sigma"].append(float(e.std(ddof=1)) if len(e) > 1 else math.nan)
        out["mu_star_conf"].append(math.nan)
    return out
