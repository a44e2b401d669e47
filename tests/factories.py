"""Small factories for tiny systems: two spheres, one bond, a chain, a bonded cluster."""
from __future__ import annotations

import numpy as np


from dembpm.engine import (BondModel, Bonds, Material, MaterialTable, PairProperties, Particles, PlaneWall,
                           Simulation)

GRAIN = Material("grain", 2500.0, 1e8, 0.3)
STEEL = Material("steel", 7850.0, 210e9, 0.3)


def materials(restitution=0.5, sliding=0.5, rolling=0.0, wall_restitution=None, wall_sliding=None,
              wall_rolling=None):
    pp = PairProperties(restitution, sliding, rolling)
    pw = PairProperties(restitution if wall_restitution is None else wall_restitution,
                        sliding if wall_sliding is None else wall_sliding,
                        rolling if wall_rolling is None else wall_rolling)
    return MaterialTable((GRAIN, STEEL), {("grain", "grain"): pp, ("grain", "steel"): pw})


def hooke_materials(kn=1e4, restitution=0.5, sliding=0.5, rolling=0.0, kt=None):
    """Grain and steel with linear (Hooke) contacts grain–grain and grain–steel, stiffness kn [N/m]."""
    pp = PairProperties(restitution, sliding, rolling, model="hooke", normal_stiffness=kn, tangential_stiffness=kt)
    return MaterialTable((GRAIN, STEEL), {("grain", "grain"): pp, ("grain", "steel"): pp})


def elastic_bond(E=1e8, nu=0.3, d=1e-3, **kw):
    return BondModel("elastic", E, nu, d, **kw)


def two_spheres(R=1e-3, gap=1e-6, speed=0.1, restitution=0.5, dt=None, mats=None, **kw):
    """Two equal spheres on the x axis approaching head-on at ±speed."""
    x = [[0.0, 0.0, 0.0], [2 * R + gap, 0.0, 0.0]]
    v = [[speed, 0.0, 0.0], [-speed, 0.0, 0.0]]
    p = Particles(x, [R, R], [0, 0], velocity=v)
    kw.setdefault("gravity", (0, 0, 0))
    return Simulation(p, mats or materials(restitution), dt=dt, **kw)


def sphere_on_wall(R=1e-3, gap=1e-6, speed=0.1, restitution=0.5, dt=None, mats=None, **kw):
    """A sphere above a steel plane z = 0, falling at ``speed`` (no gravity unless given)."""
    p = Particles([[0.0, 0.0, R + gap]], [R], [0], velocity=[[0.0, 0.0, -speed]])
    kw.setdefault("gravity", (0, 0, 0))
    return Simulation(p, mats or materials(restitution), walls=[PlaneWall((0, 0, 0), (0, 0, 1), material="steel")],
                      dt=dt, **kw)


def sandwich(R=1e-3, speed=1.0, bonded=False, dt=1e-7, mats=None, **kw):
    """Two equal spheres stacked on a steel base (z = 0) under a steel punch that moves down at
    ``speed`` [m/s] from touching the top sphere: the overlaps grow without end (the pair's
    faster than the walls': its R* is half theirs).  ``bonded``: the spheres joined by a soft
    elastic bond."""
    p = Particles([[0.0, 0.0, R], [0.0, 0.0, 3 * R]], [R, R], [0, 0])
    walls = [PlaneWall((0, 0, 0), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, 4 * R), (0, 0, -1), material="steel", velocity=(0, 0, -speed), name="punch")]
    kw.setdefault("gravity", (0, 0, 0))
    kw.setdefault("domain", ((-5 * R, -5 * R, -5 * R), (5 * R, 5 * R, 10 * R)))
    bonds = Bonds([0], [1], 0) if bonded else None
    models = [elastic_bond(E=1e5, d=R)] if bonded else []
    return Simulation(p, mats or materials(), walls=walls, bond_models=models, bonds=bonds, dt=dt, **kw)


def one_bond(model=None, R=0.5e-3, L0=1e-3, fixed_right=True, dt=1e-7, **kw):
    """Particles 0 (L, at x = L0) and 1 (R, at the origin) joined by one bond; R fixed."""
    model = model or elastic_bond(d=2 * R)
    p = Particles([[L0, 0.0, 0.0], [0.0, 0.0, 0.0]], [R, R], [0, 0], fixed=[False, fixed_right])
    kw.setdefault("contacts_between_bonded", False)
    return Simulation(p, materials(), bond_models=[model], bonds=Bonds([0], [1], 0), gravity=(0, 0, 0),
                      dt=dt, **kw)


def chain(n=21, R=1e-3, gap=1e-5, model=None, **kw):
    """A straight chain of n spheres along x, neighbours bonded, particle 0 fixed."""
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * (2 * R + gap)
    fixed = np.zeros(n, bool)
    fixed[0] = True
    p = Particles(x, np.full(n, R), np.zeros(n, int), fixed=fixed, external_force=kw.pop("external_force", None))
    model = model or elastic_bond(d=2 * R)
    b = Bonds(np.arange(n - 1), np.arange(1, n), 0)
    kw.setdefault("gravity", (0, 0, 0))
    return Simulation(p, materials(), bond_models=[model], bonds=b, **kw)


def bonded_cluster(n_side=3, R=0.5e-3, overlap=0.02, seed=0, model=None, velocity_scale=0.01, **kw):
    """A cubic lattice cluster with slightly jittered positions, bonds between near neighbours
    (surface gap within ±0.3 R), random velocities and spins."""
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * 2 * R * (1 - overlap)
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += rng.normal(scale=0.02 * R, size=x.shape)
    n = len(x)
    d = np.linalg.norm(x[:, None] - x[None], axis=2) - 2 * R
    i, j = np.nonzero(np.triu(np.abs(d) < 0.3 * R, 1))
    v = rng.normal(scale=velocity_scale, size=(n, 3))
    w = rng.normal(scale=velocity_scale / R, size=(n, 3))
    p = Particles(x, np.full(n, R), np.zeros(n, int), velocity=v, angular_velocity=w)
    model = model or elastic_bond(d=R)
    kw.setdefault("gravity", (0, 0, 0))
    return Simulation(p, kw.pop("mats", materials()), bond_models=[model], bonds=Bonds(i, j, 0), **kw)




def agglomerate_between_plates(D=2.28e-3, d=0.25e-3, seed=1, punch_speed=0.5, threads=1, law="micro-cracking",
                               **kw):
    """An LF-like agglomerate (porosity 0.36, gap window ±d/2) between a base plate and a punch
    moving down at ``punch_speed`` [m/s]; study-like materials, mass scaling 100."""
    from dembpm.granules.bonds import gap_window_pairs
    from dembpm.granules.packing import pack_sphere
    pk = pack_sphere(D, d, 0.36, seed=seed)
    i, j = gap_window_pairs(pk.position, pk.radius, -0.5 * d, 0.5 * d)
    poraver = Material("poraver", 792.395, 502e6, 0.30)
    mats = MaterialTable((poraver, STEEL), {("poraver", "poraver"): PairProperties(0.1, 0.87, 0.1),
                                            ("poraver", "steel"): PairProperties(0.1, 0.48, 0.1)})
    bond = BondModel(law, 502e6, 0.30, d, yield_stress=2.5e6, breakage_strain=0.0033)
    x = pk.position
    zlo, zhi = x[:, 2].min() - 0.5 * d, x[:, 2].max() + 0.5 * d
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel", name="base"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -punch_speed), name="punch")]
    kw.setdefault("dt", 5e-8)
    return Simulation(Particles(x, pk.radius, np.zeros(len(x), int)), mats, bond_models=[bond],
                      bonds=Bonds(i, j, 0), walls=walls, mass_scaling=100.0, seed=seed, threads=threads, **kw)


#: a calibration configuration on a small, fast LF-structure granule (1 mm, 41 spheres; the
#: advised step uncapped): its [study] … [spt] tables, ``{out}`` the results folder
SMALL_CALIBRATION_TOML = """
[study]
out = "{out}"
workers = 0
[preset]
name = "LF"
[preset.overrides]
"structure.outer_diameter" = 1.0e-3
[space]
study = "LF"
[target]
curve = "coated"
max_displacement_m = 3e-4
[spt]
seed = 1
velocity_m_per_s = 0.05
max_dt_s = "none"
outputs = 100
"""
