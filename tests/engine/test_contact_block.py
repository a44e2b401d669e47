"""The vectorised contact stage (kernels.contact_block) against a plain pair-by-pair sum.

A dense random packing of spheres of two sizes between two plates: particle blocks hold several
sub-blocks of ``SIMD_PAIRS`` neighbour entries, so sub-blocks end inside a particle's entries
and some particles own no entry.  After one contacts-only step (fresh histories) every force
and torque equals the sum of ``contact_force`` over all touching pairs and wall contacts,
computed in Python (tolerance: the summation order differs)."""
import numpy as np
import pytest

from dembpm.engine import Particles, PlaneWall, Simulation
from dembpm.engine import kernels as K
from dembpm.physics.contact import contact_force

from factories import materials


def _packing(n=700, seed=3):
    """Random spheres, each centre at least 0.75 (r_i + r_j) from the others' (overlaps below the
    guard), 0.1 mm inside the plates."""
    rng = np.random.default_rng(seed)
    x, r = [], []
    while len(x) < n:
        ri = 0.5e-3 if rng.random() < 0.5 else 0.3e-3
        xi = rng.random(3) * np.array([8e-3, 8e-3, 7.4e-3]) + np.array([0.0, 0.0, 0.3e-3])
        if x and np.min(np.linalg.norm(np.array(x) - xi, axis=1) / (np.array(r) + ri)) < 0.75:
            continue
        x.append(xi)
        r.append(ri)
    x, r = np.array(x), np.array(r)
    return x, r, rng.normal(scale=0.05, size=(n, 3)), rng.normal(scale=50.0, size=(n, 3))


def test_contact_stage_equals_the_pair_by_pair_sum():
    x, r, v, w = _packing()
    walls = [PlaneWall((0, 0, 0.2e-3), (0, 0, 1), material="steel"),
             PlaneWall((0, 0, 7.8e-3), (0, 0, -1), material="steel", velocity=(0, 0, -0.1))]
    mats = materials(restitution=0.3, sliding=0.5, rolling=0.1)
    sim = Simulation(Particles(x, r, np.zeros(len(x), int), velocity=v, angular_velocity=w), mats, walls=walls,
                     gravity=(0, 0, 0), dt=1e-9, overlap_guard=1.0)
    sim.set_stages(bonds=False, integrate=False)
    sim.run(1)
    # the test exercises what it is named for: blocks span several sub-blocks, cut mid-particle
    assert sim.neighbour_entries > 3 * K.SIMD_PAIRS
    dt = sim.dt
    F = np.zeros_like(x)
    T = np.zeros_like(x)
    m = sim.mass
    row_pp = tuple(sim._ptab[0, 0])                      # grain–grain and grain–steel rows as the engine holds them
    row_pw = tuple(sim._ptab[0, 1])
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
                                        row_pp, dt)
            F[i] += out[0:3]
            F[j] -= out[0:3]
            T[i] += out[3:6]
            T[j] += out[6:9]
        for k, (z0, nz, vz) in enumerate(((0.2e-3, 1.0, 0.0), (7.8e-3, -1.0, -0.1))):
            gap = nz * (x[i, 2] - z0) - r[i]
            if gap >= 0.0:
                continue
            out = contact_force.py_func(0.0, 0.0, -nz, -gap, r[i], 0.0, r[i], m[i], *v[i], *w[i],
                                        0.0, 0.0, vz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, row_pw, dt)
            F[i] += out[0:3]
            T[i] += out[3:6]
    assert touching > 500
    scale = np.abs(F).max()
    assert np.allclose(sim.force, F, rtol=1e-10, atol=1e-12 * scale)
    assert np.allclose(sim.torque[:, :3], T, rtol=1e-10, atol=1e-12 * np.abs(T).max())


def test_contact_stage_is_vectorised_by_construction():
    """The scratch rows the vector loop reads are named once and fill their arrays exactly."""
    assert K.C_NROWS == K.C_ROW + K.N_PAIR_ROW and K.R_NROWS == K.R_MR2 + 1
    rows = [K.C_N, K.C_OV, K.C_RI, K.C_RJ, K.C_RSTAR, K.C_MSTAR, K.C_VI, K.C_WI, K.C_VJ, K.C_WJ, K.C_H, K.C_ROW]
    assert rows == sorted(rows) and len(set(rows)) == len(rows)
    pytest.importorskip("numba")
