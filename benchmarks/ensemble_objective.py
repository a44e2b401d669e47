"""How much smoother the calibration objective becomes when it averages K granules.

J (the SPT objective against the study's averaged coated curve, post_crush "zero") along a
line in one parameter of the LF study space, the others at the preset's values, for K = 1
(the granule of --seed alone) and K = --granules (seeds seed … seed+K−1, the ensemble
objective of ``[spt] granules``).  All runs go through one local process pool and one store
(the K = 1 runs are the ensemble's first member: computed once).

Printed per point: J(K=1), J(K), the members' sd of J; then, for each K, three measures of
ruggedness along the line:

* interior local minima (a smooth unimodal J has at most one);
* total variation / range: Σ|ΔJ| / (max J − min J) — 1 for a monotone line, 2 for one valley;
  every extra wiggle adds to it;
* the RMS residual of a cubic fit in the search coordinate, relative to the range of J.

    python benchmarks/ensemble_objective.py [--points 15] [--granules 5] [--workers 2]
        [--parameter eb_poraver_poraver] [--lo 1e-3] [--hi 1e-2] [--velocity 0.05] [--json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import numpy as np


def ruggedness(x, J) -> dict:
    J = np.asarray(J, float)
    rng = float(np.max(J) - np.min(J))
    minima = int(np.sum((J[1:-1] < J[:-2]) & (J[1:-1] < J[2:])))
    tv = float(np.sum(np.abs(np.diff(J))))
    fit = np.polyval(np.polyfit(x, J, 3), x)
    return {"local_minima": minima, "tv_over_range": tv / rng if rng > 0 else 0.0,
            "cubic_fit_rms_over_range": float(np.sqrt(np.mean((J - fit) ** 2)) / rng) if rng > 0 else 0.0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=15)
    ap.add_argument("--granules", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--parameter", default="eb_poraver_poraver")
    ap.add_argument("--lo", type=float, default=1e-3, help="start of the line [the parameter's unit]")
    ap.add_argument("--hi", type=float, default=1e-2, help="end of the line [the parameter's unit]")
    ap.add_argument("--velocity", type=float, default=0.05, help="punch velocity [m/s] (calibration runs)")
    ap.add_argument("--store", default=None, help="evaluation store (default: a temporary file)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)

    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.executors import executor
    from dembpm.calibration.problem import SPTProblem
    from dembpm.calibration.space import study_space
    from dembpm.data.curves import curve
    from dembpm.granules.presets import preset

    p = preset("LF")
    space = study_space("LF")
    par = space[a.parameter]
    base = space.from_preset(p)
    t = np.linspace(0.0, 1.0, a.points)
    s_lo, s_hi = (np.log10([a.lo, a.hi]) if par.log else np.array([a.lo, a.hi]))
    coord = s_lo + t * (s_hi - s_lo)
    points = [{**base, a.parameter: float(10 ** c if par.log else c)} for c in coord]
    target = curve("coated")
    store = a.store or os.path.join(tempfile.mkdtemp(prefix="dembpm-ensobj-"), "e.sqlite")
    kw = dict(seed=a.seed, velocity=a.velocity, outputs=300, max_dt=None)      # the advised step, as measured
    one = SPTProblem(p, space, target, **kw)
    ens = SPTProblem(p, space, target, granules=a.granules, **kw)
    t0 = time.perf_counter()
    with executor(workers=a.workers) as ex:
        rk = Evaluator(ens, ex, store).evaluate(points)          # every member run, K = 1's included
        ev1 = Evaluator(one, ex, store)
        r1 = ev1.evaluate(points)                                 # served from the store
    wall = time.perf_counter() - t0
    J1 = [r.objective for r in r1]
    JK = [r.objective for r in rk]
    sdK = [r.summary.get("objective_sd") for r in rk]
    res = {"parameter": a.parameter, "unit": par.unit, "values": [pt[a.parameter] for pt in points],
           "granules": a.granules, "seed": a.seed, "velocity_m_per_s": a.velocity, "J_K1": J1, f"J_K{a.granules}": JK,
           "member_sd": sdK, "ruggedness_K1": ruggedness(coord, J1),
           f"ruggedness_K{a.granules}": ruggedness(coord, JK), "wall_s": wall,
           "runs": a.points * a.granules, "K1_served_from_ensemble_runs": ev1.served}
    if a.json:
        print(json.dumps(res, default=float))
        return 0
    print(f"J [N²] along {a.parameter} = {a.lo:g} … {a.hi:g} {par.unit} (LF, seeds {a.seed}…{a.seed + a.granules - 1}, "
          f"{a.velocity:g} m/s): {res['runs']} runs in {wall:.0f} s on {a.workers} processes")
    print(f"{'value':>12s} {'J (K=1)':>12s} {f'J (K={a.granules})':>12s} {'members sd':>12s}")
    for v, x1, xk, sd in zip(res["values"], J1, JK, sdK):
        print(f"{v:12.4g} {x1:12.4g} {xk:12.4g} {sd if sd is not None else float('nan'):12.4g}")
    for K in (1, a.granules):
        r = res[f"ruggedness_K{K}"]
        print(f"K = {K}: {r['local_minima']} interior local minima, total variation / range "
              f"{r['tv_over_range']:.2f}, cubic-fit RMS / range {r['cubic_fit_rms_over_range']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
