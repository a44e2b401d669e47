"""Benchmark scenes: LF agglomerates (paper-data.md, Table 2/3/4 LF set) between two plates."""
from __future__ import annotations

import numpy as np

from dembpm.build.bonds import gap_window_pairs
from dembpm.build.packing import pack_sphere
from dembpm.engine import (BondModel, Bonds, Material, MaterialTable, PairProperties, Particles, PlaneWall,
                           Simulation)

D_AGG = 2.28e-3          # outer diameter [m] (paper-data.md: LF count implies 2.28 mm)
D_P = 0.25e-3            # Poraver particle diameter [m]
MASS_SCALING = 100.0     # Table 3 densities are already x100: we pass the unscaled ones and s = 100


def lf_materials(breakage_strain=0.0033):
    poraver = Material("poraver", 792.395, 502e6, 0.30)
    steel = Material("steel", 7850.0, 210e9, 0.30)
    pairs = {("poraver", "poraver"): PairProperties(0.1, 0.87, 0.1),
             ("poraver", "steel"): PairProperties(0.1, 0.48, 0.1)}
    bond = BondModel("micro-cracking", 502e6, 0.30, D_P, yield_stress=2.5e6, breakage_strain=breakage_strain,
                     name="poraver-poraver")
    return MaterialTable((poraver, steel), pairs), bond


def scene(name: str, seed: int = 1, threads: int = 1, dt: float = 5e-8, bonds: bool = True,
          breakage_strain: float = 0.0033):
    """'agg1': one agglomerate; 'grid100': 10 x 10 agglomerates side by side (random rotations)."""
    pk = pack_sphere(D_AGG, D_P, 0.36, seed=seed)
    i, j = gap_window_pairs(pk.position, pk.radius, -0.125e-3, 0.125e-3)
    rng = np.random.default_rng(seed)
    if name == "agg1":
        offsets = np.zeros((1, 3))
    elif name == "grid100":
        g = np.arange(10) * (D_AGG + 0.1e-3)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        offsets = np.stack([gx.ravel(), gy.ravel(), np.zeros(100)], axis=1)
    else:
        raise ValueError(f"unknown scene {name!r}: agg1 | grid100")
    xs, I, J = [], [], []
    n = len(pk.radius)
    for k, off in enumerate(offsets):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        xs.append(pk.position @ q.T + off)
        I.append(i + k * n)
        J.append(j + k * n)
    x = np.concatenate(xs)
    r = np.full(len(x), 0.5 * D_P)
    mats, bond = lf_materials(breakage_strain)
    zlo, zhi = x[:, 2].min() - 0.5 * D_P, x[:, 2].max() + 0.5 * D_P
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -0.01), name="punch")]
    b = Bonds(np.concatenate(I), np.concatenate(J), 0) if bonds else None
    p = Particles(x, r, np.zeros(len(x), dtype=int))
    return Simulation(p, mats, bond_models=[bond], bonds=b, walls=walls, dt=dt, mass_scaling=MASS_SCALING,
                      seed=seed, threads=threads)
