"""What a calibration costs with the PSO (the study's method) and with "bayes", side by side.

    python benchmarks/calibration_cost.py synthetic [--seeds 8] [--workers 2] [--bayes-initial N]
    python benchmarks/calibration_cost.py spt-synthetic [--workers 2] [--velocity 0.05] [--dt advised]
    python benchmarks/calibration_cost.py lf [--granules 4] [--workers 2] [--velocity 0.01] [--dt advised]
        [--pso-budget 400] [--bayes-budget 60] [--store FILE] [--json]

* ``synthetic`` — the noisy synthetic LF landscape with a known optimum
  (``dembpm.calibration.testfunctions.synthetic_lf``: plateau over 80 % of the box, a curved
  valley, 4 "granules" of scatter), both methods for each seed: costs in evaluations, judged by
  the *noise-free* J of the point each method would report (its best observed point) — the
  observed best of a noisy objective is partly luck.
* ``spt-synthetic`` — a target made with the project's own LF SPT (granule of seed 1) at a known
  point (E = 300 MPa, ε_b = 0.0045), fitted on the same granule and settings: does each method's
  interval hold the known point?
* ``lf`` — the LF calibration against the coated average curve with the ensemble objective
  (``--granules`` K ≥ 4), at the settings of docs/results/convergence.

Printed per method: points and SPTs (runs) until the best J came within 10 % of the PSO's final
best, and in all; wall time; the final parameters with their intervals; the warnings.  Every
run goes to one evaluation store (``--store``; default a file under /tmp), so a benchmark stopped
with Ctrl-C continues where it stopped, and the two methods share whatever runs they both ask for.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

KNOWN = {"E_poraver": 300e6, "eb_poraver_poraver": 0.0045}


def reach(history_points, values_J, target) -> int | None:
    """The number of points after which the best J so far is ≤ target (None: never)."""
    best = math.inf
    for n, J in enumerate(values_J, 1):
        best = min(best, J)
        if best <= target:
            return n
    return None


def run_method(method, ev, space, pso_budget, bayes_budget, q, seed, initial=None, bayes_initial=None):
    from dembpm.calibration.bayes import BayesOptions
    from dembpm.calibration.calibrate import calibrate
    from dembpm.calibration.pso import PSOOptions
    seq = []                                               # (points, runs, wall, best J so far) per round
    t0 = time.perf_counter()

    def cb(st):
        seq.append((st["evaluations"], ev.evaluations, time.perf_counter() - t0, st["best"]))
        return False
    if method == "pso":
        opts = PSOOptions(swarm_size=20, max_iterations=60, function_tolerance=1e-3, max_evaluations=pso_budget)
    else:
        opts = BayesOptions(batch_size=q, max_evaluations=bayes_budget, initial_points=bayes_initial)
    res = calibrate(ev, opts, seed=seed, initial=initial, callback=cb)
    return res, seq


def batch_size(workers: int, granules: int) -> int:
    """The points per "bayes" round that fill the workers — what ``dembpm calibrate`` uses when
    ``[optimizer] batch_size`` is not given (an ensemble point is K runs)."""
    return max(1, -(-int(workers) // int(granules)))


def first_within(seq, target):
    for pts, runs, wall, best in seq:
        if best <= target:
            return pts, runs, wall
    return None, None, None


def fmt_interval(res, space):
    iv = res.intervals
    if iv is None:
        return "no interval"
    return "; ".join(f"{p.name} {res.best[p.name]:.4g} [{iv.lo[p.name]:.4g}, {iv.hi[p.name]:.4g}] {p.unit}"
                     for p in space)


def cmd_synthetic(a) -> int:
    from dembpm.calibration import testfunctions as tf
    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.problem import FunctionProblem
    space = tf.synthetic_lf_space()
    q = batch_size(a.workers, tf.SYNTHETIC_GRANULES)
    print(f"synthetic LF landscape, {tf.SYNTHETIC_GRANULES} granules per point, {a.workers} workers: bayes batches of "
          f"{q} point(s), initial design {a.bayes_initial or 'the default'}", flush=True)
    rows = []
    for seed in range(a.seeds):
        out = {}
        for method in ("pso", "bayes"):
            ev = Evaluator(FunctionProblem(tf.synthetic_lf, space), None, None)
            out[method] = run_method(method, ev, space, a.pso_budget, a.bayes_budget, q, seed,
                                     bayes_initial=a.bayes_initial)
        # the noise-free J of what each method reports, and the point count at which it got there
        true = {m: tf.synthetic_lf_true(**out[m][0].best) for m in out}
        target = 1.1 * true["pso"]
        row = {"seed": seed, "pso_true_J": true["pso"], "bayes_true_J": true["bayes"]}
        for m in out:
            res, seq = out[m]
            n = None
            best_true = math.inf
            for h in res.history:                    # best point after each round (as reported then)
                tj = tf.synthetic_lf_true(**h["best_values"])
                if tj <= target:
                    n = h["evaluations"]
                    break
            iv = res.intervals
            row[f"{m}_points_to_10pct"] = n
            row[f"{m}_points"] = res.evaluations
            row[f"{m}_truth_in_interval"] = bool(iv is not None and all(iv.lo[k] <= v <= iv.hi[k]
                                                                        for k, v in tf.SYNTHETIC_TRUTH.items()))
            row[f"{m}_warnings"] = len(res.warnings)
        rows.append(row)
        print(f"seed {seed}: PSO true J {true['pso']:.1f} N² after {row['pso_points']} points (within 10 % at "
              f"{row['pso_points_to_10pct']}); bayes true J {true['bayes']:.1f} N² after {row['bayes_points']} "
              f"(within 10 % of the PSO's at {row['bayes_points_to_10pct']}); truth in the intervals: PSO "
              f"{row['pso_truth_in_interval']}, bayes {row['bayes_truth_in_interval']}", flush=True)
    ratio = [r["bayes_points_to_10pct"] / r["pso_points_to_10pct"] for r in rows
             if r["bayes_points_to_10pct"] and r["pso_points_to_10pct"]]
    reached = sum(r["bayes_points_to_10pct"] is not None for r in rows)
    print(f"\nbayes reached 10 % of the PSO's final J in {reached} of {len(rows)} seeds; median points PSO "
          f"{np.median([r['pso_points_to_10pct'] for r in rows if r['pso_points_to_10pct']]):.0f}, bayes "
          f"{np.median([r['bayes_points_to_10pct'] for r in rows if r['bayes_points_to_10pct']] or [np.nan]):.0f}; "
          f"bayes/PSO points to get there: median {np.median(ratio) if ratio else float('nan'):.3f} "
          f"(target ≤ 0.125); in all: PSO {np.median([r['pso_points'] for r in rows]):.0f}, bayes "
          f"{np.median([r['bayes_points'] for r in rows]):.0f} points (median)")
    if a.json:
        print(json.dumps(rows, default=float))
    return 0


def spt_problem(a, granules, curve):
    from dembpm.calibration.problem import SPTProblem
    from dembpm.calibration.space import study_space
    return SPTProblem("LF", study_space("LF"), curve, seed=1, velocity=a.velocity,
                      dt=None if a.dt == "advised" else float(a.dt), max_dt=None, outputs=200, granules=granules)


def compare_spt(a, problem, label, known=None) -> int:
    from dembpm.calibration.evaluator import Evaluator
    from dembpm.calibration.executors import executor
    store = a.store or f"/tmp/dembpm_calibration_cost_{label}.sqlite"
    results = {}
    with executor(workers=a.workers) as ex:
        for method in ("pso", "bayes"):
            ev = Evaluator(problem, ex, store)
            q = batch_size(a.workers, problem.granules)
            t0 = time.perf_counter()
            res, seq = run_method(method, ev, problem.space, a.pso_budget, a.bayes_budget, q, a.seed,
                                  bayes_initial=a.bayes_initial)
            results[method] = (res, seq, time.perf_counter() - t0, ev)
            print(f"{method}: best J {res.objective:.4g} N² after {res.evaluations} points, {res.spts} SPTs "
                  f"({ev.computed} computed here) in {results[method][2]:.0f} s: {fmt_interval(res, problem.space)}",
                  flush=True)
            for w in res.warnings:
                print(f"   warning: {w}")
    target = 1.1 * results["pso"][0].objective
    print(f"\n{label}: reaching J ≤ {target:.4g} N² (within 10 % of the PSO's final best, "
          f"{results['pso'][0].objective:.4g} N²):")
    for m, (res, seq, wall, ev) in results.items():
        pts, runs, w = first_within(seq, target)
        print(f"  {m:5s}: {pts} points, {runs} SPTs, {w if w is None else round(w)} s; in all {res.evaluations} points, "
              f"{res.spts} SPTs (+{sum(res.check_runs.values())} interval checks)")
        if known:
            iv = res.intervals
            inside = iv is not None and all(iv.lo[k] <= v <= iv.hi[k] for k, v in known.items())
            print(f"         known point {known} inside the intervals: {inside}")
    p_runs = first_within(results["pso"][1], target)[1]
    b_runs = first_within(results["bayes"][1], target)[1]
    if p_runs and b_runs:
        print(f"  bayes / PSO SPTs to get there: {b_runs / p_runs:.3f} (target ≤ 0.125)")
    return 0


def cmd_spt_synthetic(a) -> int:
    from dembpm.data.curves import Curve
    pr = spt_problem(a, 1, None)
    out = pr.evaluate(KNOWN)
    u, F = np.array(out["curve"]["displacement_m"]), np.array(out["curve"]["force_N"])
    x = np.arange(0.0, 4e-4 + 1e-12, 0.02e-3)
    target = Curve(x, np.interp(x, *pr.scored_curve(u, F, out["curve"]["active_bonds"], out["curve"]["initial_bonds"])),
                   "synthetic LF")
    return compare_spt(a, spt_problem(a, 1, target), "spt-synthetic", KNOWN)


def cmd_lf(a) -> int:
    from dembpm.data.curves import curve
    return compare_spt(a, spt_problem(a, a.granules, curve("coated").truncated(4e-4)), f"lf-K{a.granules}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", choices=("synthetic", "spt-synthetic", "lf"))
    ap.add_argument("--seeds", type=int, default=8, help="synthetic: optimiser seeds")
    ap.add_argument("--seed", type=int, default=0, help="spt cases: optimiser seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--granules", type=int, default=4)
    ap.add_argument("--velocity", type=float, default=0.025, help="punch velocity [m/s] (default: theory.md (55))")
    ap.add_argument("--dt", default="1e-7", help="time step [s] or 'advised' (default: theory.md (55))")
    ap.add_argument("--pso-budget", type=int, default=1200, help="PSO evaluation budget [points]")
    ap.add_argument("--bayes-budget", type=int, default=60, help="bayes evaluation budget [points]")
    ap.add_argument("--bayes-initial", type=int, default=None,
                    help="bayes initial design [points] (default: the method's, [optimizer] initial_points)")
    ap.add_argument("--store", default=None)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    return {"synthetic": cmd_synthetic, "spt-synthetic": cmd_spt_synthetic, "lf": cmd_lf}[a.case](a)


if __name__ == "__main__":
    sys.exit(main())
