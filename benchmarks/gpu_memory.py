"""Device memory of the CUDA backend for the full-scale HF MPT, without a GPU.

    NUMBA_ENABLE_CUDASIM=1 python benchmarks/gpu_memory.py [--case mpt-hf2306|agg1|grid100]

Builds the system on the CPU (mpt-hf2306: 2306 HF-A granules in 50 × 14 mm, ~4.9 M spheres, ~20 M
bonds, as ``bench_build.py``), runs one CPU step for its neighbour list, then lays its arrays
out exactly as the CUDA backend does (``cuda_backend._Device``, under Numba's CUDA simulator,
whose device arrays are host arrays of the same sizes; no kernel runs) with the spare list the
first device rebuild allocates, and prints the device bytes: per particle, per bond, per
neighbour entry and in all.  Needs ~3 × the CPU run's memory (~14 GB for mpt-hf2306).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

assert os.environ.get("NUMBA_ENABLE_CUDASIM") == "1", "run with NUMBA_ENABLE_CUDASIM=1"
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def build(case):
    if case in ("agg1", "grid100"):
        from scenes import scene
        return scene(case)
    from dembpm.granules.agglomerate import generate
    from dembpm.granules.presets import preset
    from dembpm.granules.specimen import build_specimen
    from dembpm.scenarios.setup import simulation
    p = preset("HF-A")
    spec = build_specimen(generate(p, seed=1), p, n_agglomerates=2306, cylinder_diameter=50e-3, height=14e-3, seed=1)
    return simulation(spec, p, walls=spec.walls("steel"), dt=5e-8)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="mpt-hf2306", choices=["mpt-hf2306", "agg1", "grid100"])
    a = ap.parse_args(argv)
    from dembpm.engine import cuda_backend, cuda_kernels
    t0 = time.perf_counter()
    sim = build(a.case)
    sim.run(1)                                   # CPU: the neighbour list the device starts from
    entries = sim.neighbour_entries
    class NoLaunch:                              # lay out only: no kernel runs
        def __getitem__(self, launch_config):
            return lambda *args: None
    cuda_kernels.k_owner = NoLaunch()
    cuda_backend._Device._partners = lambda self: None
    dev = cuda_backend._Device([sim])
    dev._spare(entries)                          # what the first device rebuild allocates
    mem = dev.memory()
    n, nb = sim.n_particles, sim.n_bonds
    out = {"case": a.case, "particles": n, "bonds": nb, "neighbour_entries": entries,
           "entry_capacity": int(dev.nj.shape[0]), "device_bytes": mem,
           "bytes_per_particle": mem["particles"] / n, "bytes_per_bond": mem["bonds"] / max(nb, 1),
           "bytes_per_entry_slot": mem["contacts"] / max(int(dev.nj.shape[0]), 1),
           "total_GiB": mem["total"] / 2 ** 30, "seconds": time.perf_counter() - t0}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
