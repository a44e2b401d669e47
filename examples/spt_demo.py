"""Demo: single-particle compression (SPT) of one LF granule at the study's settings.

    python examples/spt_demo.py [--out DIR] [--threads N] [--dt SECONDS]

One LF agglomerate (484-sphere Poraver core, porosity 0.36, bonds in the ±0.125 mm gap window,
paper-data.md Tables 2–4, LF set: E = 502 MPa, breakage strain 0.0033, yield 2.5 MPa) between
a steel base plate and a punch moving down at 10 mm/s to 35 % strain.  The time step is the
advisor's (0.1 × min(Rayleigh, bond)), not the study's 5e-8 s, so the demo takes well under a
few minutes on 2 cores.  Writes force–displacement as CSV and PNG (with the experimental
average curve) and prints where they are.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from dembpm.build.agglomerate import generate
from dembpm.build.presets import preset
from dembpm.build.settle import simulation
from dembpm.engine import PlaneWall
from dembpm.io import atomic_write


def build(seed=1, dt=None, threads=1, speed=0.01):
    p = preset("LF")                         # paper-data.md Tables 2-4, LF set
    g = generate(p, seed=seed)               # bonds created after free relaxation (at rest)
    zlo = float(np.min(g.position[:, 2] - g.radius))
    zhi = float(np.max(g.position[:, 2] + g.radius))
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -speed), name="punch")]
    # Beyond ~30 % strain the fragments squeezed between the plates reach Hertz overlaps of more
    # than half a radius (E = 502 MPa is soft): far outside Hertz validity, which the output's
    # overlap columns show, but no instability; the guard is raised so the demo reaches 35 %.
    sim = simulation(g, p, walls=walls, dt=dt, threads=threads, overlap_guard=0.95)
    return sim, zhi - zlo


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/spt_demo", help="output folder")
    ap.add_argument("--threads", type=int, default=1, help="worker threads (1 is fastest for one granule)")
    ap.add_argument("--dt", type=float, default=None, help="time step [s] (default: the advisor's)")
    ap.add_argument("--max-strain", type=float, default=0.35, help="punch travel / granule height [-]")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    speed = 0.01
    sim, height = build(dt=a.dt, threads=a.threads, speed=speed)
    print(f"LF granule: {len(sim._x)} particles, {len(sim._bL)} bonds, height {height * 1e3:.3f} mm")
    print(f"time step: {sim.dt:.3e} s ({'advisor: ' + str(sim.advice) if a.dt is None else 'given'})")
    travel = a.max_strain * height
    steps = int(travel / speed / sim.dt)
    every = max(steps // 400, 1)
    t0 = time.perf_counter()
    rows = []

    def record(s, o):
        rows.append((o.time, -o.wall_displacement[1, 2], o.wall_force_mean[1, 2], o.wall_force_mean[0, 2] * -1,
                     o.active_bonds, o.contacts, o.overlap_mean_rel, o.overlap_max_rel, o.kinetic_energy,
                     o.bond_energy))
        if len(rows) % 40 == 0:
            el = time.perf_counter() - t0
            print(f"  {100 * s.step / steps:5.1f} %  u = {rows[-1][1] * 1e3:.3f} mm  F = {rows[-1][2]:8.3f} N  "
                  f"bonds {o.active_bonds}  {s.step / max(el, 1e-9):.0f} steps/s", flush=True)

    sim.run(steps, output_interval=every, callback=record)
    wall = time.perf_counter() - t0
    data = np.array(rows)
    csv = os.path.join(a.out, "force_displacement.csv")
    header = ("time_s,punch_displacement_m,punch_force_N,base_force_N,active_bonds,contacts,"
              "overlap_mean_rel,overlap_max_rel,kinetic_energy_J,bond_energy_J")
    atomic_write(csv, lambda p: np.savetxt(p, data, delimiter=",", header=header, comments=""))
    k = int(np.argmax(data[:, 2]))
    print(f"done in {wall:.1f} s ({steps} steps): peak punch force {data[k, 2]:.2f} N at "
          f"{data[k, 1] * 1e3:.3f} mm; bonds broken {len(sim.broken_bonds['step'])} of {len(sim._bL)}")
    print(f"table: {csv}")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(data[:, 1] * 1e3, data[:, 2], label="dembpm LF SPT")
    ax.plot([0, 0.294, 0.294, data[-1, 1] * 1e3], [0, 11.18, 0, 0], "k--", label="experiment, coated average")
    ax.set_xlabel("punch displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.legend()
    ax.set_title(f"SPT, LF granule, 10 mm/s, dt = {sim.dt:.2e} s")
    fig.tight_layout()
    png = os.path.join(a.out, "force_displacement.png")
    atomic_write(png, lambda p: fig.savefig(p, dpi=120, format="png"))
    print(f"plot: {png}")


if __name__ == "__main__":
    main()
