"""Benchmark scenes: LF granules (the LF preset: the study's Tables 2–4, docs/theory.md section 10) between two plates."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from dembpm.granules.agglomerate import generate
from dembpm.granules.presets import preset
from dembpm.engine import Bonds, Particles, PlaneWall, Simulation


def scene(name: str, seed: int = 1, threads: int = 1, dt: float = 5e-8, packing: str | None = None,
          backend: str = "cpu", overrides=None):
    """'agg1': one LF granule; 'grid100': 10 x 10 of them side by side (random orientations);
    a steel base plate and a punch moving down at 10 mm/s.  ``packing``: the granules' packing
    (default the preset's, force-biased; "free" gives the scenes measured before it).
    ``overrides``: preset overrides of the materials and bonds (the granule stays the same)."""
    p = preset("LF", **({} if packing is None else {"structure.packing": packing}))
    g = generate(p, seed=seed)
    if overrides:
        p = p.override(**overrides)
    if name == "agg1":
        offsets = np.zeros((1, 3))
    elif name == "grid100":
        step = g.diameter + 0.1e-3
        gx, gy = np.meshgrid(np.arange(10) * step, np.arange(10) * step, indexing="ij")
        offsets = np.stack([gx.ravel(), gy.ravel(), np.zeros(100)], axis=1)
    else:
        raise ValueError(f"unknown scene {name!r}: agg1 | grid100")
    rot = Rotation.random(len(offsets), random_state=np.random.default_rng(seed)).as_matrix()
    n = len(g)
    x = (np.einsum("kij,nj->kni", rot, g.position) + offsets[:, None, :]).reshape(-1, 3)
    k = np.arange(len(offsets))[:, None] * n
    bonds = Bonds((g.bond_i[None] + k).ravel(), (g.bond_j[None] + k).ravel(), 0,
                  diameter=np.tile(g.bond_diameter, len(offsets)), length=np.tile(g.bond_length, len(offsets)))
    r = np.tile(g.radius, len(offsets))
    zlo, zhi = (x[:, 2] - r).min(), (x[:, 2] + r).max()
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -0.01), name="punch")]
    return Simulation(Particles(x, r, np.zeros(len(x), int)), p.material_table(), bond_models=p.bond_models(),
                      bonds=bonds, walls=walls, dt=dt, mass_scaling=p.mass_scaling, seed=seed, threads=threads,
                      backend=backend)


def small_granule_between_plates(D=1.0e-3, punch_speed=5.0, dt=1e-7, seed=1, backend="cpu", overrides=None, **kw):
    """A 41-sphere granule with the LF preset's materials and bond law (1 mm, 0.25 mm spheres)
    between a base plate and a punch moving down at ``punch_speed`` [m/s]: bonds break within a
    few hundred steps (small enough for Numba's CUDA simulator).  ``overrides``: preset
    overrides (e.g. ``{"bond.core-core.breakage_strain": 0.005}``); ``kw``: further
    :class:`~dembpm.engine.Simulation` settings (gravity, switches, overlap policy)."""
    from dembpm.granules.bonds import gap_window_pairs
    from dembpm.granules.packing import pack_sphere
    p = preset("LF", **(overrides or {}))
    d = 0.25e-3
    pk = pack_sphere(D, d, 0.36, seed=seed)
    i, j = gap_window_pairs(pk.position, pk.radius, -0.5 * d, 0.5 * d)
    x = pk.position
    zlo, zhi = x[:, 2].min() - 0.5 * d, x[:, 2].max() + 0.5 * d
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -punch_speed), name="punch")]
    return Simulation(Particles(x, pk.radius, np.zeros(len(x), int)), p.material_table(),
                      bond_models=p.bond_models(), bonds=Bonds(i, j, 0), walls=walls, dt=dt,
                      mass_scaling=p.mass_scaling, seed=seed, backend=backend, **kw)
