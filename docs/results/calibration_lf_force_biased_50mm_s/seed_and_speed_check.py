"""Run from the project root: python docs/results/calibration_lf_force_biased_50mm_s/seed_and_speed_check.py 1 2 3 4

J over granule seeds at two points and two punch speeds (advised dt), on the calibration's target."""
import json, sys, time
import numpy as np
from dembpm.calibration.config import build, load
from dembpm.calibration.problem import SPTProblem
b = build(load("examples/calibrate_lf.toml"))
prob = b["problem"]
pts = {"best": {"E_poraver": 207723411.15798238, "eb_poraver_poraver": 0.004452242138827799},
       "study": {"E_poraver": 502e6, "eb_poraver_poraver": 0.0033}}
for seed in map(int, sys.argv[1:]):
    for vel in (0.05, 0.01):
        pr = SPTProblem(prob.preset, prob.space, prob.curve, seed=seed, velocity=vel, outputs=prob.outputs,
                        post_crush=prob.post_crush)
        for name, v in pts.items():
            t = time.perf_counter()
            r = pr.evaluate(v)
            print(json.dumps({"seed": seed, "velocity": vel, "point": name, "J": r["objective"],
                              "F_c": r["summary"]["crushing_force_N"], "u_c_mm": 1e3 * r["summary"]["crushing_displacement_m"],
                              "wall_s": time.perf_counter() - t}), flush=True)
