"""Success rates of the MATLAB-semantics PSO (default options) on standard test functions.

    python benchmarks/bench_pso.py [--seeds 20] [--json]

Prints, per function and dimension: the fraction of seeds reaching f − f* ≤ tol, the median and
worst final value, and the median number of evaluations.  tests/calibration/test_pso.py asserts
success counts set a margin below these rates."""
import argparse
import json
import time

import numpy as np

from dembpm.calibration import testfunctions as tf
from dembpm.calibration.pso import ParticleSwarm


CASES = [(name, tf.BATCH[name], tf.BOUNDS[name], tol) for name, tol in
         (("sphere", 1e-6), ("rastrigin", 1e-4), ("rosenbrock", 1e-3))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rows = []
    for name, fn, b, tol in CASES:
        for d in (2, 3, 5, 7):
            t0 = time.perf_counter()
            rs = [ParticleSwarm(-b * np.ones(d), b * np.ones(d), seed=s).minimize(fn) for s in range(a.seeds)]
            f = np.array([r.fval for r in rs])
            rows.append({"function": name, "dim": d, "tol": tol, "success_rate": float(np.mean(f <= tol)),
                         "within_1": float(np.mean(f <= 1.01)), "median_f": float(np.median(f)),
                         "worst_f": float(f.max()), "median_evaluations": float(np.median([r.evaluations for r in rs])),
                         "seconds": time.perf_counter() - t0})
    if a.json:
        print(json.dumps(rows))
        return
    print(f"{'function':11s} {'dim':>3s} {'P(f<=tol)':>9s} {'P(f<=1)':>8s} {'median f':>10s} {'worst f':>10s} "
          f"{'median evals':>12s}   ({a.seeds} seeds, default options)")
    for r in rows:
        print(f"{r['function']:11s} {r['dim']:3d} {r['success_rate']:9.2f} {r['within_1']:8.2f} {r['median_f']:10.3g} "
              f"{r['worst_f']:10.3g} {r['median_evaluations']:12.0f}")


if __name__ == "__main__":
    main()
