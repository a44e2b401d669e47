"""Engine benchmark: µs per step, ns per particle-step and per bond-step, memory.

    python benchmarks/bench_engine.py --scene agg1|grid100 --threads N [--steps K] [--json]

Scenes (benchmarks/scenes.py): one LF agglomerate of ~484 spheres / ~3180 bonds between two
steel plates, punch at 10 mm/s, dt = 5e-8 s; or 100 of them side by side.  After a warm-up
(compilation, first neighbour build) the steps are timed; the run is repeated on the same
state is copied and, from each copy, the steps are timed with one stage of the step switched
on at a time (contacts, bonds, integration) for a per-stage breakdown; while integration is
off the positions are frozen, so these runs are kept short (at most 50 steps).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from scenes import scene  # noqa: E402

from dembpm.engine import kernels as K  # noqa: E402


def snapshot(sim):
    """Copies of every array the run mutates (restored in place, keeping views and types)."""
    return {k: v.copy() for k, v in vars(sim).items() if isinstance(v, np.ndarray)} | {
        "_log": tuple(a.copy() for a in sim._log), "step": sim.step}


def restore(sim, snap):
    for k, v in snap.items():
        if k == "_log":
            sim._log = tuple(b.copy() for b in v)
        elif k == "step":
            sim.step = v
        elif getattr(sim, k).shape == v.shape:
            np.copyto(getattr(sim, k), v)
        else:                                   # a buffer grew meanwhile
            setattr(sim, k, v.copy())
    sim.outputs.clear()


def timed(sim, steps, repeats=3):
    sim.run(20)          # warm-up: compile / cache load, first rebuild
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        best = min(best, time.perf_counter() - t0)
    return best / steps


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", choices=["agg1", "grid100"], default="agg1")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=None, help="timed steps per repeat")
    ap.add_argument("--no-split", action="store_true", help="skip the per-stage breakdown")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    steps = a.steps or (2000 if a.scene == "agg1" else 100)
    t_build = time.perf_counter()
    sim = scene(a.scene, threads=a.threads)
    t_build = time.perf_counter() - t_build
    n, nb = len(sim._x), len(sim._bL)
    per_step = timed(sim, steps)
    mem = sim.memory_bytes()
    res = dict(scene=a.scene, threads=a.threads, steps=steps, n_particles=n, n_bonds=nb,
               n_contact_entries=int(sim._nbr_off[-1]), n_colors=sim.n_colors,
               us_per_step=per_step * 1e6, steps_per_s=1.0 / per_step,
               ns_per_particle_step=per_step * 1e9 / n, ns_per_bond_step=per_step * 1e9 / max(nb, 1),
               engine_bytes=mem["total"],
               bytes_per_particle=(mem["particles"] + mem["contacts"]) / n,
               bytes_per_bond=mem["bonds"] / max(nb, 1),
               budget_bytes=300 * n + 150 * nb,
               rebuilds=int(sim._ip[K.IP_NREBUILD]), build_s=t_build)
    if not a.no_split:
        short = min(steps, 50)
        snap = snapshot(sim)
        for name, mask in (("contacts", K.STAGE_CONTACTS), ("bonds", K.STAGE_BONDS),
                           ("integrate", K.STAGE_INTEGRATE), ("all", K.ALL_STAGES)):
            best = float("inf")
            for _ in range(3):
                restore(sim, snap)
                sim._ip[K.IP_STAGES] = mask
                t0 = time.perf_counter()
                sim.run(short)
                best = min(best, time.perf_counter() - t0)
            res[f"us_per_step_{name}_only" if name != "all" else "us_per_step_same_copies"] = best / short * 1e6
        res["ns_per_bond_step_bond_stage"] = res["us_per_step_bonds_only"] * 1e3 / max(nb, 1)
        o = sim._record()
        res["n_contacts_directed"] = 2 * o.contacts + o.wall_contacts
        res["ns_per_directed_contact_contact_stage"] = (res["us_per_step_contacts_only"] * 1e3
                                                        / max(res["n_contacts_directed"], 1))
    res["active_bonds_at_end"] = int((sim._bstate == 0).sum())
    res["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if a.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")


if __name__ == "__main__":
    main()
