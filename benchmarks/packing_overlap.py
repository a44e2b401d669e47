"""How the force-biased packing's iteration limit — the residual overlaps the bonds are made on,
their pre-stress — changes an LF SPT at the study's parameters (issue 27, item 4).

    python benchmarks/packing_overlap.py [--iterations 25000 100000 400000] [--seeds 1 2]
        [--velocity 0.025] [--dt 1e-7] [--workers 2] [--bonded-contacts on|off]

For each iteration limit (``structure.packing_iterations``; 100 000 is MUSEN's and the default)
and granule seed: the granule's overlap statistics (relative to the sphere diameter), its bond
count, and the SPT's crushing force, displacement and initial stiffness (the study's LF set,
the calibration cell of docs/results/convergence by default).  Prints one row per run and the
mean per limit.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def one(job):
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    from dembpm.scenarios import SPT
    iterations, seed, velocity, dt, contacts = job
    p = preset("LF", **{"structure.packing_iterations": iterations, "contacts_between_bonded": contacts})
    t0 = time.perf_counter()
    g = generate(p, seed=seed)
    t_build = time.perf_counter() - t0
    s = g.summary()
    r = SPT(p, seed=seed, granule=g, velocity=velocity, dt=dt, outputs=200).run().summary
    return {"iterations": iterations, "seed": seed, "bonds": s["n_bonds"], "contacts": s["contacts"],
            "overlap_mean": s["overlap_mean_rel"], "overlap_max": s["overlap_max_rel"], "build_s": t_build,
            "F": r["crushing_force_N"], "u": r["crushing_displacement_m"], "k": r["stiffness_N_per_m"],
            "broken": r["broken_bonds"], "spt_s": r["wall_time_s"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, nargs="+", default=[25_000, 100_000, 400_000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--velocity", type=float, default=0.025, help="punch velocity [m/s]")
    ap.add_argument("--dt", type=float, default=1e-7, help="time step [s]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--bonded-contacts", choices=("on", "off"), default="on")
    a = ap.parse_args(argv)
    jobs = [(n, s, a.velocity, a.dt, a.bonded_contacts == "on") for n in a.iterations for s in a.seeds]
    print(f"LF at the study's set, {a.velocity * 1e3:g} mm/s, dt {a.dt:g} s, contacts between bonded spheres "
          f"{a.bonded_contacts}; {os.cpu_count()} CPUs, {a.workers} workers", flush=True)
    print(f"{'iterations':>10} {'seed':>4} {'bonds':>5} {'contacts':>8} {'overlap mean/max [% d]':>22} "
          f"{'F_c [N]':>8} {'u_c [mm]':>8} {'k [kN/m]':>8} {'broken':>6} {'build+SPT [s]':>13}", flush=True)
    rows = []
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        for r in ex.map(one, jobs):
            rows.append(r)
            print(f"{r['iterations']:>10} {r['seed']:>4} {r['bonds']:>5} {r['contacts']:>8} "
                  f"{100 * r['overlap_mean']:>10.2f} / {100 * r['overlap_max']:<9.2f} {r['F']:>8.2f} "
                  f"{r['u'] * 1e3:>8.3f} {r['k'] * 1e-3:>8.1f} {r['broken']:>6} "
                  f"{r['build_s']:>6.0f}+{r['spt_s']:<6.0f}", flush=True)
    print("\nmean per iteration limit (± standard error over the seeds):")
    for n in a.iterations:
        sel = [r for r in rows if r["iterations"] == n]

        def ms(key, scale=1.0):
            v = np.array([r[key] for r in sel]) * scale
            se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else float("nan")
            return f"{np.mean(v):.3g} ± {se:.2g}"
        print(f"  {n:>8} iterations: overlap mean {ms('overlap_mean', 100)} % d, crushing {ms('F')} N at "
              f"{ms('u', 1e3)} mm, stiffness {ms('k', 1e-3)} kN/m, bonds {ms('bonds')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
