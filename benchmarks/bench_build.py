"""Generation benchmark: granules and full-scale MPT specimens, time and peak memory.

    python benchmarks/bench_build.py [--case lf1|hf1|mpt-lf4612|mpt-hf2306|all] [--steps K] [--json]

lf1 / hf1: one LF / HF-A granule (generation + bonds).  mpt-lf4612: 4612 LF granules in a
50 mm x 41 mm cylinder (~2.2 M spheres); mpt-hf2306: 2306 HF-A granules in 50 mm x 14 mm
(~4.9 M spheres) — each built from one template with random rotations, handed to the engine
(walls: base, cylinder, punch) and run for K steps (default 3) at dt = 5e-8 s.  "all" runs every
case in its own process so that each peak memory is its own.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time


def rss():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def run_case(case: str, steps: int) -> dict:
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    res = {"case": case}
    name = "LF" if "lf" in case else "HF-A"
    p = preset(name)
    t0 = time.perf_counter()
    tpl = generate(p, seed=1)
    res["granule_s"] = time.perf_counter() - t0
    s = tpl.summary()
    res.update(granule_particles=s["n_particles"], granule_bonds=s["n_bonds"])
    if case in ("lf1", "hf1"):
        res["peak_rss_bytes"] = rss()
        return res
    from dembpm.scenarios.setup import simulation
    from dembpm.granules.specimen import build_specimen
    n, h = (4612, 41e-3) if case == "mpt-lf4612" else (2306, 14e-3)
    t0 = time.perf_counter()
    spec = build_specimen(tpl, p, n_agglomerates=n, cylinder_diameter=50e-3, height=h, seed=1)
    res["specimen_s"] = time.perf_counter() - t0
    res["specimen"] = spec.report
    res["rss_after_specimen_bytes"] = rss()
    t0 = time.perf_counter()
    sim = simulation(spec, p, walls=spec.walls("steel"), dt=5e-8)
    res["engine_setup_s"] = time.perf_counter() - t0
    del spec
    t0 = time.perf_counter()
    sim.run(1)
    res["first_step_s"] = time.perf_counter() - t0      # compile/cache load + first neighbour build
    t0 = time.perf_counter()
    sim.run(steps)
    res["s_per_step"] = (time.perf_counter() - t0) / max(steps, 1)
    mem = sim.memory_bytes()
    res["engine_bytes"] = mem["total"]
    res["n_particles"], res["n_bonds"] = sim.n_particles, sim.n_bonds
    res["bytes_per_particle"] = (mem["particles"] + mem["contacts"]) / sim.n_particles
    res["bytes_per_bond"] = mem["bonds"] / max(sim.n_bonds, 1)
    res["active_bonds"] = sim.outputs[-1].active_bonds
    res["peak_rss_bytes"] = rss()
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="all", choices=["lf1", "hf1", "mpt-lf4612", "mpt-hf2306", "all"])
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.case == "all":
        for c in ("lf1", "hf1", "mpt-lf4612", "mpt-hf2306"):
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "--case", c, "--steps", str(a.steps),
                                  "--json"], capture_output=True, text=True)
            print(out.stdout.strip() if out.returncode == 0 else json.dumps({"case": c, "error": out.stderr[-2000:]}),
                  flush=True)
        return
    res = run_case(a.case, a.steps)
    if a.json:
        print(json.dumps(res, default=float))
    else:
        for k, v in res.items():
            print(f"{k:>28}: {v}")


if __name__ == "__main__":
    main()
