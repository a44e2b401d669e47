"""dembpm against LAMMPS on the same scene, side by side, one core each.

    python benchmarks/compare_lammps.py [--scene agg1|grid100] [--steps K] [--json]

Needs the optional LAMMPS wheel (``pip install "dembpm[lammps]"``: the PyPI ``lammps`` package
with its GRANULAR and BPM packages, and ``mpich`` for the MPI library it links).  The scene of
``benchmarks/scenes.py`` (LF granules between a steel base and a punch at 10 mm/s, dt 5e-8 s)
is written as a LAMMPS ``bpm/sphere`` data file (the engine's mass-scaled masses as densities)
and run by LAMMPS in a child process (serial, one OpenMP thread) with

* ``pair_style gran/hertz/history`` — Hertz normal force with K_n = 4/3 E* of the pair,
  tangential history spring K_t = 2/7 K_n, Coulomb friction μ_s, normal and tangential
  dashpots (LAMMPS's γ_n form, not our restitution-based coefficient: same work per contact);
  bonded pairs keep their contacts (``special_bonds lj 1 1 1``), as dembpm's default;
* ``bond_style bpm/rotational`` — one bond type with the granule's mean L0: k_r = E A/L0,
  k_s = G A/L0, bending k_b = E I/L0 and twisting k_t = G J/L0 [N·m/rad], breaking at the
  normal force of the preset's breakage strain (LAMMPS's bond law is a linear spring with a
  combined breaking criterion, not the micro-cracking beam: same kind of work per bond,
  different physics);
* the base as ``fix wall/gran … zplane`` and the punch as ``fix wall/gran/region`` on a plane
  region moving at −10 mm/s; ``fix nve/bpm/sphere``.

Both codes run a warm-up, then ``--steps`` timed steps; printed: µs per step and ns per
bond-step for each, and LAMMPS / dembpm.  No rolling friction in LAMMPS here, and no
micro-cracking law: dembpm does somewhat more work per step than this LAMMPS model.
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402


#: LAMMPS's Hertz damping γ_n [1/(m·s)] (and γ_t = γ_n/2): a dashpot of the same kind as ours, its
#: value immaterial to the cost.  Without damping LAMMPS's wall contact turns NaN (0/0) when a
#: sphere touches a plate at rest.
GAMMA_N = 1e5


def lammps_input(data_path: str, m: dict) -> str:
    """The LAMMPS input for the scene described by ``m`` (see :func:`describe`)."""
    kn, kt, mu = m["pair_kn"], m["pair_kt"], m["mu"]
    knw, ktw, muw = m["wall_kn"], m["wall_kt"], m["mu_wall"]
    b = m["bond"]
    return f"""
units si
atom_style bpm/sphere
boundary f f f
special_bonds lj 1.0 1.0 1.0 coul 1.0 1.0 1.0
newton on off
comm_modify vel yes cutoff {m['comm_cutoff']!r}
read_data {data_path} extra/bond/per/atom 20 extra/special/per/atom 60
neighbor {m['skin']} bin
neigh_modify every 1 delay 0 check yes
pair_style gran/hertz/history {kn!r} {kt!r} {m['gamma_n']!r} {m['gamma_t']!r} {mu!r} 1
pair_coeff * *
bond_style bpm/rotational break yes smooth no overlay/pair yes
bond_coeff * {b['kr']!r} {b['ks']!r} {b['kt']!r} {b['kb']!r} {b['fcr']!r} 1e30 1e30 1e30 0.0 0.0 0.0 0.0
fix base all wall/gran hertz/history {knw!r} {ktw!r} {m['gamma_n']!r} {m['gamma_t']!r} {muw!r} 1 zplane {m['zlo']!r} NULL
variable dz equal -{m['punch_speed']!r}*time
region punch plane 0 0 {m['zhi']!r} 0 0 -1 move NULL NULL v_dz units box
fix top all wall/gran/region hertz/history {knw!r} {ktw!r} {m['gamma_n']!r} {m['gamma_t']!r} {muw!r} 1 region punch
fix nve all nve/bpm/sphere
timestep {m['dt']!r}
thermo 0
"""


def describe(sim, preset) -> dict:
    """The LAMMPS model parameters of a dembpm scene (SI)."""
    core, wall = preset.core, preset.wall
    def estar(a, b):
        return 1.0 / ((1 - a.poisson_ratio ** 2) / a.youngs_modulus + (1 - b.poisson_ratio ** 2) / b.youngs_modulus)
    bm = preset.bonds["core-core"]
    st = sim.bond_state()
    L0 = float(np.mean(st["L0"]))
    d = bm.diameter
    A, I = math.pi * d * d / 4, math.pi * d ** 4 / 64
    G = bm.youngs_modulus / (2 * (1 + bm.poisson_ratio))
    kr = bm.youngs_modulus * A / L0
    pp = preset.pairs[(core.name, core.name)]
    pw = preset.pairs.get((core.name, wall.name)) or preset.pairs[(wall.name, core.name)]
    x, r = sim.position, sim.radius
    return {"pair_kn": 4 / 3 * estar(core, core), "pair_kt": 2 / 7 * 4 / 3 * estar(core, core),
            "mu": pp.sliding_friction, "wall_kn": 4 / 3 * estar(core, wall), "wall_kt": 2 / 7 * 4 / 3 * estar(core, wall),
            "mu_wall": pw.sliding_friction,
            "bond": {"kr": kr, "ks": G * A / L0, "kt": G * 2 * I / L0, "kb": bm.youngs_modulus * I / L0,   # N·m/rad
                     "fcr": kr * (bm.breakage_strain if math.isfinite(bm.breakage_strain) else 1.0) * L0},
            "zlo": float((x[:, 2] - r).min()), "zhi": float((x[:, 2] + r).max()), "punch_speed": 0.01,
            "gamma_n": GAMMA_N, "gamma_t": 0.5 * GAMMA_N, "dt": sim.dt, "skin": 0.5 * float(np.min(r)),
            "comm_cutoff": 4.0 * float(np.max(r)), "n_atoms": sim.n_particles, "n_bonds": sim.n_bonds}


def write_data(path, sim, m):
    from dembpm.io import lammps
    x, r, mass = sim.position, sim.radius, sim.mass
    st = sim.bond_state()
    n = len(x)
    lo, hi = (x - r[:, None]).min(axis=0), (x + r[:, None]).max(axis=0)
    pad = 0.5 * float((hi - lo).max()) + 2e-3
    ids = np.arange(1, n + 1)
    d = lammps.Data(atom_id=ids, molecule=np.ones(n, np.int64), atom_type=np.ones(n, np.int64), diameter=2 * r,
                    density=mass / (4 / 3 * math.pi * r ** 3), position=x.copy(), velocity=np.zeros((n, 3)),
                    angular_velocity=np.zeros((n, 3)), bond_id=np.arange(1, len(st["i"]) + 1),
                    bond_type=np.ones(len(st["i"]), np.int64),
                    bond_atoms=np.stack([st["i"], st["j"]], axis=1).astype(np.int64) + 1,
                    box=np.stack([lo - pad, hi + pad], axis=1), n_atom_types=1, n_bond_types=1,
                    comment="dembpm benchmark scene (masses as run: mass-scaled)")
    return lammps.write(path, d)


def lammps_worker(input_path: str, warmup: int, steps: int) -> dict:
    from lammps import lammps
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.file(input_path)
    lmp.command(f"run {warmup}")
    t0 = time.perf_counter()
    lmp.command(f"run {steps} pre no post no")
    wall = time.perf_counter() - t0
    return {"us_per_step": wall / steps * 1e6}


def _mpi_lib_env() -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    libs = glob.glob(os.path.join(sys.prefix, "lib", "libmpi.so.12"))
    if libs:
        env["LD_LIBRARY_PATH"] = os.path.dirname(libs[0]) + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    return env


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", choices=["agg1", "grid100"], default="agg1")
    ap.add_argument("--steps", type=int, default=None, help="timed steps (default 2000 agg1, 100 grid100)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--lammps-worker", nargs=3, metavar=("INPUT", "WARMUP", "STEPS"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.lammps_worker:
        print(json.dumps(lammps_worker(a.lammps_worker[0], int(a.lammps_worker[1]), int(a.lammps_worker[2]))))
        return 0
    try:
        import lammps  # noqa: F401
    except ImportError:
        print("compare_lammps: the LAMMPS Python package is not installed: pip install \"dembpm[lammps]\"",
              file=sys.stderr)
        return 2
    from dembpm.granules.presets import preset
    from scenes import scene
    steps = a.steps or (2000 if a.scene == "agg1" else 100)
    sim = scene(a.scene, threads=1)
    m = describe(sim, preset("LF"))
    with tempfile.TemporaryDirectory(prefix="dembpm-lammps-") as tmp:
        data = write_data(os.path.join(tmp, "scene.data"), sim, m)
        inp = os.path.join(tmp, "in.scene")
        with open(inp, "w", encoding="utf-8") as fh:
            fh.write(lammps_input(data, m))
        r = subprocess.run([sys.executable, os.path.abspath(__file__), "--lammps-worker", inp, "20", str(steps)],
                           capture_output=True, text=True, env=_mpi_lib_env(), timeout=3600)
        if r.returncode != 0:
            print(f"compare_lammps: LAMMPS failed: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.stdout}",
                  file=sys.stderr)
            return 1
        lmp = json.loads(r.stdout.strip().splitlines()[-1])
    sim.run(20)
    t0 = time.perf_counter()
    sim.run(steps)
    ours = (time.perf_counter() - t0) / steps * 1e6
    nb = m["n_bonds"]
    res = {"scene": a.scene, "steps": steps, "n_particles": m["n_atoms"], "n_bonds": nb,
           "lammps_us_per_step": lmp["us_per_step"], "dembpm_us_per_step": ours,
           "lammps_ns_per_bond_step": lmp["us_per_step"] * 1e3 / nb, "dembpm_ns_per_bond_step": ours * 1e3 / nb,
           "lammps_over_dembpm": lmp["us_per_step"] / ours}
    if a.json:
        print(json.dumps(res))
        return 0
    print(f"scene {a.scene}: {m['n_atoms']} spheres, {nb} bonds, {steps} timed steps, one core each")
    print(f"  LAMMPS (gran/hertz/history + bpm/rotational): {res['lammps_us_per_step']:9.1f} µs/step "
          f"{res['lammps_ns_per_bond_step']:7.1f} ns per bond-step")
    print(f"  dembpm (Hertz–Mindlin + rolling + micro-cracking beams): {ours:9.1f} µs/step "
          f"{res['dembpm_ns_per_bond_step']:7.1f} ns per bond-step")
    print(f"  LAMMPS / dembpm = {res['lammps_over_dembpm']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
