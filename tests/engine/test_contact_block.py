"""The vectorised contact stage (engine/contact_block.py) against a plain pair-by-pair sum.

A dense lattice of overlapping spheres of two sizes between two plates: particle blocks hold
more than one sub-block of ``SIMD_PAIRS`` neighbour entries, so sub-blocks end inside a
particle's entries, and the last particles of the (half) list own no entry.  After one contacts-only step (fresh histories) every force
and torque equals the sum of ``contact_force`` over all touching pairs and wall contacts,
computed in Python (tolerance: the summation order differs).  With one particle material the
kernel takes one loop-invariant pair-table row; with two (randomly mixed, different moduli and
friction) it gathers each pair's row — both paths are checked against the same sum, and a
sub-block whose pairs share a row while the system has several materials against the
one-material path bit for bit."""
import numpy as np
import pytest

from dembpm.engine import Material, MaterialTable, PairProperties, Particles, PlaneWall, Simulation
from dembpm.engine import kernels as K
from dembpm.engine.contact_block import SIMD_PAIRS
from dembpm.layout import TQ_ROLL
from dembpm.physics.contact import CF_C, CF_F, CF_MR, body_torque, contact_force

from factories import GRAIN, STEEL, materials


def _packing(seed=3):
    """700 spheres of two sizes (0.5 and 0.45 mm) on a jittered cubic lattice of 0.9 mm: most
    neighbours overlap (by up to ~0.1 mm, below the guard), so each owns several entries; the
    lattice sits 0.1 mm inside the plates."""
    rng = np.random.default_rng(seed)
    g = np.arange(10) * 0.9e-3 + 0.6e-3
    x = np.stack(np.meshgrid(g, g, g[:7], indexing="ij"), -1).reshape(-1, 3)
    x += rng.normal(scale=0.02e-3, size=x.shape)
    n = len(x)
    r = np.where(rng.random(n) < 0.5, 0.5e-3, 0.45e-3)
    return x, r, rng.normal(scale=0.05, size=(n, 3)), rng.normal(scale=50.0, size=(n, 3))


def _two_materials():
    """grain, steel and a stiffer, rougher grain-b: every pair row differs."""
    b = Material("grain-b", 2000.0, 3e8, 0.25)
    pp = PairProperties(0.3, 0.5, 0.1)
    return MaterialTable((GRAIN, STEEL, b), {("grain", "grain"): pp, ("grain", "steel"): PairProperties(0.4, 0.3, 0.05),
                                             ("grain-b", "grain-b"): PairProperties(0.6, 0.7, 0.2),
                                             ("grain", "grain-b"): PairProperties(0.5, 0.6, 0.15),
                                             ("grain-b", "steel"): PairProperties(0.2, 0.4, 0.0)})


def _contacts_only_step(mats, mat, x, r, v, w, walls, one_material=None):
    sim = Simulation(Particles(x, r, mat, velocity=v, angular_velocity=w), mats, walls=walls,
                     gravity=(0, 0, 0), dt=1e-9, overlap_guard=1.0)
    if one_material is not None:
        sim._ip[K.IP_ONE_MATERIAL] = one_material
    sim.set_stages(bonds=False, integrate=False)
    sim.run(1)
    return sim


@pytest.mark.parametrize("kind", ["one material", "two materials"])
def test_contact_stage_equals_the_pair_by_pair_sum(kind):
    x, r, v, w = _packing()
    zlo, zhi = float((x[:, 2] - r).min()) + 0.05e-3, float((x[:, 2] + r).max()) - 0.05e-3
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -0.1))]
    if kind == "one material":
        mats = materials(restitution=0.3, sliding=0.5, rolling=0.1)
        mat = np.zeros(len(x), int)
    else:
        mats = _two_materials()
        mat = np.where(np.random.default_rng(5).random(len(x)) < 0.5, 0, 2)
    sim = _contacts_only_step(mats, mat, x, r, v, w, walls)
    assert (sim._ip[K.IP_ONE_MATERIAL] >= 0) == (kind == "one material")
    mat = sim.material                                   # the engine's own order
    # the test exercises what it is named for: a particle block holds more than one sub-block of
    # entries on average, so sub-blocks end inside blocks (and inside a particle's entries)
    pb = K.block_size(len(x))
    assert sim.neighbour_entries / -(-len(x) // pb) > 1.2 * SIMD_PAIRS
    dt = sim.dt
    F = np.zeros_like(x)
    T = np.zeros_like(x)
    roll = np.zeros(len(x))                              # rolling-torque sizes
    m = sim.mass
    steel = mats.index("steel")
    touching = 0
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            e = x[j] - x[i]
            d = np.linalg.norm(e)
            if d >= r[i] + r[j]:
                continue
            touching += 1
            n = e / d
            out = contact_force.py_func(*n, r[i] + r[j] - d, r[i], r[j], r[i] * r[j] / (r[i] + r[j]),
                                        m[i] * m[j] / (m[i] + m[j]), *v[i], *w[i], *v[j], *w[j], 0.0, 0.0, 0.0,
                                        tuple(sim._ptab[mat[i], mat[j]]), dt)
            F[i] += out[CF_F]
            F[j] -= out[CF_F]
            for k in (i, j):
                tq = body_torque(r[k], *out[CF_C], out[CF_MR], *w[k])
                T[k] += tq[0:3]
                roll[k] += tq[3]
        for k, (z0, nz, vz) in enumerate(((zlo, 1.0, 0.0), (zhi, -1.0, -0.1))):
            gap = nz * (x[i, 2] - z0) - r[i]
            if gap >= 0.0:
                continue
            out = contact_force.py_func(0.0, 0.0, -nz, -gap, r[i], 0.0, r[i], m[i], *v[i], *w[i],
                                        0.0, 0.0, vz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                        tuple(sim._ptab[mat[i], steel]), dt)
            F[i] += out[CF_F]
            tq = body_torque(r[i], *out[CF_C], out[CF_MR], *w[i])
            T[i] += tq[0:3]
            roll[i] += tq[3]
    assert touching > 500
    scale = np.abs(F).max()
    assert np.allclose(sim.force, F, rtol=1e-10, atol=1e-12 * scale)
    assert np.allclose(sim.torque, T, rtol=1e-10, atol=1e-12 * np.abs(T).max())
    assert np.allclose(sim._user(sim._t[:, TQ_ROLL]), roll, rtol=1e-10, atol=0.0) and roll.max() > 0.0



def test_one_row_per_sub_block_is_the_one_material_path_bit_for_bit():
    """Every particle of one material, but the kernel told the system has several
    (IP_ONE_MATERIAL = -1): each sub-block finds its pairs share one row and takes it
    loop-invariant — the same bits as the one-material path; and forcing the gathered rows is
    exercised by the two-material case above."""
    x, r, v, w = _packing()
    zlo, zhi = float((x[:, 2] - r).min()) + 0.05e-3, float((x[:, 2] + r).max()) - 0.05e-3
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -0.1))]
    mats = materials(restitution=0.3, sliding=0.5, rolling=0.1)
    mat = np.zeros(len(x), int)
    a = _contacts_only_step(mats, mat, x, r, v, w, walls)
    b = _contacts_only_step(mats, mat, x, r, v, w, walls, one_material=-1)
    assert a._ip[K.IP_ONE_MATERIAL] == 0
    assert np.array_equal(a.force, b.force) and np.array_equal(a.torque, b.torque)
    assert np.abs(a.force).max() > 0.0


def test_force_and_torque_are_the_loads_the_step_integrated():
    """After a step, ``force`` and ``torque`` hold the loads that step's kick used: the velocity
    and spin changed by dt F/m and dt T/I (two touching spheres sliding past each other; no
    gravity, no rolling friction).  Guards the stores of the particle stage, which run inside
    the sweep's parallel loop."""
    from factories import two_spheres
    sim = two_spheres(gap=-2e-6, speed=0.05, restitution=0.5)
    sim.set_velocity(velocity=[[0.05, 0.01, 0.0], [-0.05, -0.01, 0.0]])
    sim.run(3)
    v0, w0 = sim.velocity.copy(), sim.angular_velocity.copy()
    sim.run(1)
    f, t = sim.force, sim.torque
    assert np.all(np.abs(f[:, 0]) > 0) and np.all(np.abs(t[:, 2]) > 0)
    np.testing.assert_allclose(sim.velocity - v0, sim.dt * f / sim.mass[:, None], rtol=1e-9, atol=0)
    np.testing.assert_allclose(sim.angular_velocity - w0, sim.dt * t / sim.inertia[:, None], rtol=1e-9, atol=1e-30)
