"""CUDA-backend check and benchmark: what benchmarks/gpu_check.sh prints on a GPU machine.

    python benchmarks/gpu_bench.py [--parts agree,agg1,grid100,batch,mpt] [--budget 420] [--smoke]

Parts (each prints its figures; a part that fails prints one line and the next one runs; a
part that would not fit in what is left of ``--budget`` seconds is skipped and says so):

* ``agree``: the LF granule between plates (agg1, dt 5e-8 s, punch 10 mm/s) for 10 000 steps on
  the CPU and on the GPU: largest position difference / granule diameter, largest force
  difference / largest force, punch force of each, broken bonds of each;
* ``agg1``, ``grid100``: µs per step and bond-steps per second on the GPU, and the CPU's
  (one thread) on the same machine;
* ``batch``: 100 LF SPTs (granules of seeds 1…100) advanced together in one set of launches
  (:class:`dembpm.engine.batch.Batch`): µs per batch step, against 100 × one CPU SPT step;
* ``mpt``: the full-scale HF MPT (2306 HF-A granules in 50 × 14 mm, ~4.9 M spheres): steps per
  second and device memory (bytes per particle and per bond).

``--smoke``: tiny sizes (a 41-sphere granule, a few steps) to check the script itself, e.g.
under Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``) on a machine without a GPU.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from scenes import scene, small_granule_between_plates  # noqa: E402

T0 = time.perf_counter()


def left(budget):
    return budget - (time.perf_counter() - T0)


def timed_run(sim, steps):
    t = time.perf_counter()
    sim.run(steps)
    return (time.perf_counter() - t) / steps


def make(name, backend, smoke, seed=1):
    if smoke:
        return small_granule_between_plates(backend=backend, seed=seed)
    return scene(name, backend=backend, seed=seed)


def part_agree(a):
    steps = 60 if a.smoke else 10000
    cpu = make("agg1", "cpu", a.smoke)
    gpu = make("agg1", "cuda", a.smoke)
    t = time.perf_counter()
    cpu.run(steps, steps // 10)
    tc = time.perf_counter() - t
    t = time.perf_counter()
    gpu.run(steps, steps // 10)
    tg = time.perf_counter() - t
    D = float(np.ptp(cpu.position, axis=0).max())
    fmax = float(np.abs(cpu.force).max())
    print(f"agree: {steps} steps of agg1 ({cpu.n_particles} spheres, {cpu.n_bonds} bonds): "
          f"max |dx| / D = {np.abs(cpu.position - gpu.position).max() / D:.3e}, "
          f"max |dF| / max |F| = {np.abs(cpu.force - gpu.force).max() / fmax:.3e}, "
          f"max |dv| = {np.abs(cpu.velocity - gpu.velocity).max():.3e} m/s")
    print(f"agree: punch force CPU {cpu.wall_force()[1, 2]:.9e} N, GPU {gpu.wall_force()[1, 2]:.9e} N; "
          f"broken bonds CPU {cpu.n_broken_bonds}, GPU {gpu.n_broken_bonds}; rebuilds {cpu.rebuilds} / {gpu.rebuilds}; "
          f"bitwise equal positions: {np.array_equal(cpu.position, gpu.position)}; wall time CPU {tc:.1f} s, "
          f"GPU {tg:.1f} s (first call compiles)")


def part_speed(a, name):
    steps = {"agg1": 2000, "grid100": 500}[name] if not a.smoke else 20
    gpu = make(name, "cuda", a.smoke)
    gpu.run(20)                                        # compile, first neighbour build
    us = 1e6 * timed_run(gpu, steps)
    cpu = make(name, "cpu", a.smoke)
    cpu.run(5)
    usc = 1e6 * timed_run(cpu, {"agg1": 500, "grid100": 20}[name] if not a.smoke else 20)
    nb = gpu.n_bonds
    mem = gpu.device_memory_bytes()
    print(f"{name}: {gpu.n_particles} spheres, {nb} bonds: GPU {us:.1f} µs/step = {nb / us * 1e6:.3e} bond-steps/s "
          f"(target on grid100 ≥ 2e9); CPU 1 thread {usc:.1f} µs/step = {nb / usc * 1e6:.3e} bond-steps/s; "
          f"GPU / CPU speed-up {usc / us:.1f}x")
    print(f"{name}: device memory {mem['total'] / 1e6:.1f} MB: {mem['particles'] / gpu.n_particles:.0f} B per particle, "
          f"{mem['bonds'] / max(nb, 1):.0f} B per bond, contacts {mem['contacts'] / 1e6:.1f} MB")


def part_batch(a):
    from dembpm.engine.batch import Batch
    n = 3 if a.smoke else 100
    steps = 20 if a.smoke else 1000
    members = [make("agg1", "cpu", a.smoke, seed=1 + k) for k in range(n)]
    batch = Batch(members, backend="cuda")
    batch.run(20)
    t = time.perf_counter()
    batch.run(steps)
    us = 1e6 * (time.perf_counter() - t) / steps
    one = make("agg1", "cpu", a.smoke, seed=1)
    one.run(5)
    usc = 1e6 * timed_run(one, 20 if a.smoke else 500)
    nb = sum(m.n_bonds for m in members)
    print(f"batch: {n} LF granules between plates ({sum(m.n_particles for m in members)} spheres, {nb} bonds) in one "
          f"set of launches: {us:.1f} µs per batch step = {nb / us * 1e6:.3e} bond-steps/s; {n} sequential CPU SPTs "
          f"(1 thread) {n * usc:.1f} µs per step: batch speed-up {n * usc / us:.1f}x (target ≥ 20x)")


def part_mpt(a):
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    from dembpm.granules.specimen import build_specimen
    from dembpm.scenarios.setup import simulation
    p = preset("HF-A" if not a.smoke else "LF")
    t = time.perf_counter()
    tpl = generate(p, seed=1)
    n, d, h = (2306, 50e-3, 14e-3) if not a.smoke else (2, 6e-3, 6e-3)
    spec = build_specimen(tpl, p, n_agglomerates=n, cylinder_diameter=d, height=h, seed=1)
    sim = simulation(spec, p, walls=spec.walls("steel"), dt=5e-8, backend="cuda")
    tb = time.perf_counter() - t
    del spec
    t = time.perf_counter()
    sim.run(1)
    t1 = time.perf_counter() - t
    steps = 5 if a.smoke else 50
    sps = 1.0 / timed_run(sim, steps)
    mem = sim.device_memory_bytes()
    print(f"mpt: {n} {p.name} granules, {sim.n_particles} spheres, {sim.n_bonds} bonds (built in {tb:.0f} s, first step "
          f"{t1:.1f} s): {sps:.1f} steps/s (target ≥ 50); device memory {mem['total'] / 2 ** 30:.2f} GiB "
          f"({mem['particles'] / sim.n_particles:.0f} B per particle, {mem['bonds'] / sim.n_bonds:.0f} B per bond, "
          f"contacts {mem['contacts'] / 2 ** 30:.2f} GiB; limit 40 GB)")


PARTS = {"agree": (part_agree, 60), "agg1": (lambda a: part_speed(a, "agg1"), 30),
         "grid100": (lambda a: part_speed(a, "grid100"), 60), "batch": (part_batch, 90), "mpt": (part_mpt, 150)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default=",".join(PARTS), help="comma-separated: " + ", ".join(PARTS))
    ap.add_argument("--budget", type=float, default=420.0, help="seconds for all parts (default 420)")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: check the script (e.g. under the simulator)")
    a = ap.parse_args(argv)
    from dembpm.engine.cuda_backend import unavailable_reason
    reason = unavailable_reason()
    if reason:
        print(f"gpu_bench: {reason}")
        return 2
    for name in a.parts.split(","):
        fn, need = PARTS[name]
        if left(a.budget) < (1 if a.smoke else need):
            print(f"{name}: skipped, {left(a.budget):.0f} s of the budget left (needs ~{need} s)")
            continue
        t = time.perf_counter()
        try:
            fn(a)
        except Exception as exc:                      # report and go on with the next part
            print(f"{name}: FAILED {type(exc).__name__}: {str(exc).splitlines()[0][:400] if str(exc) else ''}")
        print(f"{name}: {time.perf_counter() - t:.1f} s", flush=True)
    print(f"total {time.perf_counter() - T0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
