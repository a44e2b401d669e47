"""Engine benchmark: µs per step, ns per particle-step and per bond-step, memory.

    python benchmarks/bench_engine.py --scene agg1|grid100 --threads N [--steps K] [--packing free] [--json]

Scenes (benchmarks/scenes.py): one LF agglomerate of ~484 spheres / ~3180 bonds between two
steel plates, punch at 10 mm/s, dt = 5e-8 s; or 100 of them side by side.  After a warm-up
(compilation, first neighbour build) the steps are timed; then the state is copied and,
from each copy, the steps are timed with one stage of the step switched on at a time (contacts, bonds, integration) for a per-stage breakdown; while integration is
off the positions are frozen, so these runs are kept short (at most 50 steps).
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import resource
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from scenes import scene  # noqa: E402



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
    ap.add_argument("--packing", choices=["force-biased", "free", "confined"], default=None,
                    help="granule packing (default the preset's; free: the scenes measured before force-biased)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    steps = a.steps or (2000 if a.scene == "agg1" else 100)
    t_build = time.perf_counter()
    sim = scene(a.scene, threads=a.threads, packing=a.packing)
    t_build = time.perf_counter() - t_build
    n, nb = sim.n_particles, sim.n_bonds
    per_step = timed(sim, steps)
    mem = sim.memory_bytes()
    res = dict(scene=a.scene, threads=a.threads, steps=steps, n_particles=n, n_bonds=nb,
               n_contact_entries=sim.neighbour_entries, n_blocks=sim.block_count,
               us_per_step=per_step * 1e6, steps_per_s=1.0 / per_step,
               ns_per_particle_step=per_step * 1e9 / n, ns_per_bond_step=per_step * 1e9 / max(nb, 1),
               engine_bytes=mem["total"],
               bytes_per_particle=(mem["particles"] + mem["contacts"]) / n,
               bytes_per_bond=mem["bonds"] / max(nb, 1),
               budget_bytes=300 * n + 150 * nb,
               rebuilds=sim.rebuilds, build_s=t_build)
    if not a.no_split:
        short = min(steps, 50)
        snap = copy.deepcopy(sim)            # the state every stage run starts from
        for name, stages in (("contacts", dict(bonds=False, integrate=False)),
                             ("bonds", dict(contacts=False, integrate=False)),
                             ("integrate", dict(contacts=False, bonds=False)), ("all", {})):
            best = float("inf")
            for _ in range(3):
                run = copy.deepcopy(snap)
                run.set_stages(**stages)
                t0 = time.perf_counter()
                run.run(short)
                best = min(best, time.perf_counter() - t0)
            res[f"us_per_step_{name}_only" if name != "all" else "us_per_step_same_copies"] = best / short * 1e6
        res["ns_per_bond_step_bond_stage"] = res["us_per_step_bonds_only"] * 1e3 / max(nb, 1)
        o = sim.current_output()
        res["n_contacts_directed"] = 2 * o.contacts + o.wall_contacts
        res["ns_per_directed_contact_contact_stage"] = (res["us_per_step_contacts_only"] * 1e3
                                                        / max(res["n_contacts_directed"], 1))
    res["active_bonds_at_end"] = sim.n_active_bonds
    res["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if a.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")


if __name__ == "__main__":
    main()
