"""CPU batch backend benchmark: member-bond-steps per second on one core for M members of one LF
granule with different parameters, as one batch (``backend="cpu-batch"``: lanes of one step loop)
against the same members run one by one.

    python benchmarks/bench_batch.py [--members 1 4 8 16] [--steps K] [--stages] [--swarm] [--json]

Scene: benchmarks/scenes.py's ``agg1`` (one LF granule of ~484 spheres and ~3180 bonds between
plates, punch 10 mm/s, dt = 5e-8 s); member k has the granule's E × (1 + 0.05 k) and its bonds'
breakage strain × (1 − 0.02 k), so that no two lanes compute the same numbers.  After a warm-up
(compilation or cache load, first neighbour build) K steps are timed, best of 3, one by one
(each member's ``Simulation.run``) and as one batch (``Lanes`` of ``LANE_WIDTH`` = 8 lanes; fewer
members leave lanes idle, more run as several groups one after the other, as ``Batch`` does);
printed: ns per member-bond-step both ways and the ratio.  Single-threaded both ways (a batch is
one core's work; run one batch per core).

``--stages``: also the batch's stages one at a time (contacts, bonds, particles: each stage kernel
of ``engine/lane_kernels.py`` called alone on a warmed batch of 8 members, best of 8 × 100
calls), in µs per step of the whole batch and ns per member-bond.

``--swarm``: also the wall time of one swarm iteration of 20 LF SPTs at the calibration
settings of examples/calibrate_lf.toml (50 mm/s, the advised step, stopped once the crushing
point is decided), batched (``run_spts(..., backend="cpu-batch")``) and one by one: minutes.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from scenes import scene  # noqa: E402


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def member(k: int):
    from dembpm.granules.presets import preset
    p = preset("LF")
    return scene("agg1", overrides={"core_youngs_modulus": p.core.youngs_modulus * (1 + 0.05 * k),
                                    "bond.core-core.breakage_strain":
                                        p.bonds["core-core"].breakage_strain * (1 - 0.02 * k)})


def best(fn, repeats=3):
    t = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def one_size(M: int, steps: int) -> dict:
    from dembpm.engine.cpu_batch import Lanes
    from dembpm.engine.lane_kernels import LANE_WIDTH
    alone = [member(k) for k in range(M)]
    for s in alone:
        s.run(20)
    t_alone = best(lambda: [s.run(steps) for s in alone])
    sims = [member(k) for k in range(M)]
    groups = [Lanes(sims[a:a + LANE_WIDTH]) for a in range(0, M, LANE_WIDTH)]   # as Batch groups them
    for lanes in groups:
        lanes.run(20)
    t_batch = best(lambda: [lanes.run(steps) for lanes in groups])
    nb = alone[0].n_bonds
    return dict(members=M, steps=steps, bonds=nb, particles=alone[0].n_particles,
                one_by_one_ns_per_member_bond_step=t_alone * 1e9 / (M * steps * nb),
                batch_ns_per_member_bond_step=t_batch * 1e9 / (M * steps * nb),
                batch_speedup=t_alone / t_batch, union_entries=groups[0].entries, lane_groups=len(groups),
                entries_one_member=alone[0].neighbour_entries)


def stages() -> dict:
    import numpy as np

    from dembpm.engine import lane_kernels as K
    from dembpm.engine.cpu_batch import Lanes
    lanes = Lanes([member(k) for k in range(K.LANE_WIDTH)])
    lanes.run(20)
    P, NB, B, W, T, MB, fp, ip = lanes.P, lanes.NB, lanes.B, lanes.W, lanes.T, lanes.MB, lanes.fp, lanes.ip
    M = K.LANE_WIDTH
    ov, wf_blk, acc = np.zeros(M), np.zeros((W.wkind.shape[0], 3, M)), np.zeros((K.N_ACC, M))
    dt = fp[K.FP_DT]
    calls = {"contacts": lambda: K.lane_contacts(P, NB, W, T, fp, ip, MB.err, ov, wf_blk),
             "bonds": lambda: K.lane_bonds(P, B, T, MB.li, dt),
             "particles": lambda: K.lane_particles(P, NB, B, fp, ip, MB, acc, dt)}
    out = {}
    for name, fn in calls.items():
        fn()
        t = best(lambda: [fn() for _ in range(100)], repeats=8) / 100
        out[name] = t
    nb = B.bL.shape[0]
    return dict(stage_members=M, stage_us_per_step={k: v * 1e6 for k, v in out.items()},
                stage_ns_per_member_bond={k: v * 1e9 / (M * nb) for k, v in out.items()})


def swarm() -> dict:
    import numpy as np

    from dembpm.calibration.config import build, load
    from dembpm.scenarios.batch import run_spts
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    problem = build(load(os.path.join(here, "examples", "calibrate_lf.toml")))["problem"]
    lo, hi = problem.space.search_bounds
    rng = np.random.default_rng(1)
    points = [problem.space.values(lo + rng.random(len(lo)) * (hi - lo)) for _ in range(20)]
    t0 = time.perf_counter()
    run_spts([problem.scenario(v) for v in points], backend="cpu-batch", keep_going=True)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_spts([problem.scenario(v) for v in points], backend="cpu", keep_going=True)
    t_alone = time.perf_counter() - t0
    return dict(swarm_spts=20, swarm_batch_s=t_batch, swarm_one_by_one_s=t_alone)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--members", type=int, nargs="+", default=[1, 4, 8, 16])
    ap.add_argument("--steps", type=int, default=400, help="timed steps per repeat")
    ap.add_argument("--stages", action="store_true", help="also the batch's stages one at a time (8 members)")
    ap.add_argument("--swarm", action="store_true", help="also time one swarm iteration of 20 LF SPTs")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    import llvmlite.binding as ll
    out = dict(cpu=cpu_name(), llvm_cpu=ll.get_host_cpu_name(), sizes=[one_size(M, a.steps) for M in a.members])
    if a.stages:
        out.update(stages())
    if a.swarm:
        out.update(swarm())
    if a.json:
        print(json.dumps(out))
        return 0
    print(f"CPU: {out['cpu']} (LLVM: {out['llvm_cpu']}); one thread; LF granule agg1: "
          f"{out['sizes'][0]['particles']} spheres, {out['sizes'][0]['bonds']} bonds; {a.steps} steps, best of 3")
    print("   M   one by one [ns/member-bond-step]   batch [ns/member-bond-step]   batch speed-up   union entries")
    for r in out["sizes"]:
        print(f"{r['members']:4d}   {r['one_by_one_ns_per_member_bond_step']:14.1f}"
              f"{r['batch_ns_per_member_bond_step']:32.1f}{r['batch_speedup']:17.2f}x"
              f"{r['union_entries']:10d} ({r['entries_one_member']} one member)")
    if a.stages:
        print(f"the batch's stages alone ({out['stage_members']} members): " + ", ".join(
            f"{k} {out['stage_us_per_step'][k]:.0f} us per step ({out['stage_ns_per_member_bond'][k]:.1f} ns per "
            f"member-bond)" for k in out["stage_us_per_step"]))
    if a.swarm:
        print(f"one swarm iteration of 20 LF SPTs (calibration settings): batch {out['swarm_batch_s']:.0f} s, "
              f"one by one {out['swarm_one_by_one_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
