"""Size, memory and wall-time estimates of the study's MPT variants (``dembpm mpt --study``).

    python benchmarks/mpt_study.py [--scale 0.01] [--steps 400] [--names lf2306,hf1300] [--threads 1]

For each variant: builds its scaled specimen (theory.md (48b)), times ``--steps`` steps after a
warm-up at the variant's own time step, and extrapolates per sphere-step to the full variant
(its file's dt and punch travel) and to a scaled run at the advised step.  Memory is the
engine's arrays (``Simulation.memory_bytes``) per particle and per bond times the full size.
These are lower bounds: a bed gains contacts as it is compressed (a whole scaled run measures
the average; docs/results/mpt_study).  Prints one line per variant (``--json``: JSON lines).
"""
from __future__ import annotations

import argparse
import json
import math
import time


def measure(name, scale, steps, threads):
    from dembpm.scenarios import study
    from dembpm.scenarios.config import resolve, scenario_from
    raw = study.raw(name)
    full = dict(raw["mpt"])
    dt_study = raw["simulation"]["dt_s"]
    raw["study"]["scale"] = scale
    raw["simulation"]["threads"] = threads
    cfg = resolve(raw)
    scen = scenario_from(cfg)
    t0 = time.perf_counter()
    sim, spec = scen.build()
    build_s = time.perf_counter() - t0
    sim.run(50)                                            # warm-up: compile / cache load, first rebuild
    t0 = time.perf_counter()
    sim.run(steps)
    per_step = (time.perf_counter() - t0) / steps
    mem = sim.memory_bytes()
    n, nb = sim.n_particles, sim.n_bonds
    k_full = full["n_agglomerates"]
    k = spec.report["n_agglomerates"]
    n_full, nb_full = n * k_full // k, nb * k_full // k
    mem_full = (mem["particles"] + mem["contacts"] + mem["log"]) / n * n_full + mem["bonds"] / nb * nb_full
    us = per_step / n * 1e6                                # per sphere-step
    steps_full = full["displacement_m"] / full["velocity_m_per_s"] / dt_study
    adv = sim.advice.advised_s
    return {"name": name, "granules": k_full, "spheres": n_full, "bonds": nb_full, "memory_GiB": mem_full / 2 ** 30,
            "dt_study_s": dt_study, "steps_study": steps_full, "us_per_sphere_step": us,
            "cpu_days_study": us * 1e-6 * n_full * steps_full / 86400,
            "scale": scale, "scaled_granules": k, "scaled_spheres": n, "scaled_cylinder_m": cfg["mpt"]["cylinder_diameter_m"],
            "dt_advised_s": adv, "scaled_ms_per_step": per_step * 1e3,
            "scaled_s_per_mm_advised": per_step * 1e-3 / full["velocity_m_per_s"] / adv,
            "build_s": build_s, "threads": threads}


def main(argv=None):
    from dembpm.scenarios import study
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=0.01)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--names", default=",".join(study.names()))
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    for name in a.names.split(","):
        r = measure(name, a.scale, a.steps, a.threads)
        if a.json:
            print(json.dumps(r), flush=True)
            continue
        print(f"{name:13s} full: {r['granules']} granules, {r['spheres']} spheres, {r['bonds']} bonds, "
              f"{r['memory_GiB']:.2f} GiB; {r['steps_study']:.3g} steps at {r['dt_study_s']:g} s: "
              f"{r['cpu_days_study']:.3g} days on {a.threads} thread(s) ({r['us_per_sphere_step']:.3f} us/sphere-step) | "
              f"scale {a.scale:g}: {r['scaled_granules']} granules, {r['scaled_spheres']} spheres, "
              f"{r['scaled_ms_per_step']:.2f} ms/step, {r['scaled_s_per_mm_advised'] / 60:.1f} min per mm of punch "
              f"travel at the advised {r['dt_advised_s']:.3g} s", flush=True)


if __name__ == "__main__":
    main()
