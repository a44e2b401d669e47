"""Neighbour lists against brute force, across rebuilds, and buffer overflow handling."""
import numpy as np
import pytest

from dembpm.engine import Particles, Simulation
from dembpm.engine import kernels as K
from factories import materials


def random_gas(n=300, seed=0, polydisperse=True, **kw):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5e-3, 1.5e-3, n) if polydisperse else np.full(n, 1e-3)
    box = (n * (4 / 3) * np.pi * np.mean(r ** 3) / 0.2) ** (1 / 3)
    x = np.zeros((n, 3))
    for k in range(n):                       # random sequential placement without overlap
        while True:
            x[k] = rng.uniform(0, box, 3)
            if k == 0 or np.all(np.linalg.norm(x[:k] - x[k], axis=1) > r[:k] + r[k]):
                break
    v = rng.normal(scale=0.5, size=(n, 3))
    p = Particles(x, r, np.zeros(n, int), velocity=v)
    kw.setdefault("gravity", (0, 0, 0))
    return Simulation(p, materials(0.9, 0.3, 0.0), domain=((-box, -box, -box), (2 * box, 2 * box, 2 * box)),
                      overlap_guard=1.0, **kw)


def brute_contacts(sim):
    x, r = sim.position, sim.radius
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None], 1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("seed", [0, 1])
def test_contact_set_equals_brute_force_across_rebuilds(seed):
    sim = random_gas(seed=seed)
    checked = 0
    for _ in range(30):
        sim.run(40)
        assert sim.contact_pairs() == brute_contacts(sim)
        checked += len(brute_contacts(sim))
    assert sim.outputs[-1].rebuilds >= 5 and checked > 50


def test_list_right_after_rebuild_is_exactly_the_skin_set():
    """Each pair within R_i + R_j + skin appears once, under its lower internal index."""
    sim = random_gas(seed=3)
    sim.run(1)                     # the list was built from the positions kept in xref
    x, r = sim._xref, sim._r
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    np.fill_diagonal(d, np.inf)
    cut = r[:, None] + r[None] + sim.skin
    for i in range(len(x)):
        got = sim._nbr_j[sim._nbr_off[i]:sim._nbr_off[i + 1]]
        want = np.nonzero(d[i] < cut[i])[0]
        assert sorted(got.tolist()) == want[want > i].tolist()       # half list: j > i


def test_history_survives_rebuilds_and_overflow_growth_is_exact():
    """Start with empty buffers (every growth path taken) vs. pre-sized buffers: bitwise equal."""
    a = random_gas(seed=5)
    b = random_gas(seed=5)
    b._grow("_nbr_j", "_nbr_h", 20000)
    b._grow("_live_j", "_live_h", 20000)
    a.run(1500, output_interval=100)
    b.run(1500, output_interval=100)
    assert a.outputs[-1].rebuilds >= 5
    assert np.array_equal(a.position, b.position) and np.array_equal(a.angular_velocity, b.angular_velocity)
    assert a._live_j.size < b._live_j.size         # a really grew its buffers on demand


def test_tangential_history_carried_by_pair_identity():
    """A sphere resting and sliding slowly on another keeps its tangential history through a
    forced rebuild: forcing rebuilds every step changes nothing, bit for bit."""
    a = random_gas(seed=7, n=120)
    b = random_gas(seed=7, n=120)
    for _ in range(200):
        b._ip[K.IP_REBUILD] = 1          # force a rebuild before the next step
        b.run(1)
    a.run(200)
    assert b.outputs[-1].rebuilds >= 200
    assert np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)


def test_bonded_pairs_excluded_when_switched_off_and_enter_after_break():
    from dembpm.engine import Bonds
    from factories import elastic_bond
    R, L0 = 0.5e-3, 0.9e-3                            # overlapping by 0.1 mm
    model = elastic_bond(d=1e-3, normal_strength=1e4)
    out = {}
    for flag in (False, True):
        p = Particles([[L0, 0, 0], [0, 0, 0]], [R, R], [0, 0], velocity=[[1e-3, 0, 0], [0, 0, 0]],
                      fixed=[True, True])
        sim = Simulation(p, materials(), bond_models=[model], bonds=Bonds([0], [1], 0), gravity=(0, 0, 0),
                         dt=1e-7, contacts_between_bonded=flag)
        sim.run(1)
        out[flag] = (sim.outputs[-1].contacts, sim.force[0, 0])
        if not flag:
            sim.run(2000)
            log = sim.broken_bonds
            assert log["step"].size == 1 and log["cause"][0] == "normal stress"
            assert sim.outputs[-1].contacts == 1           # the freed pair is now in contact
            assert sim.force[0, 0] > 0                     # repulsion on L (at +x)
    assert out[False][0] == 0 and out[False][1] == 0.0     # bonded, contact switched off
    assert out[True][0] == 1 and out[True][1] > 0          # contact acts between bonded particles


def test_partner_index_lists_each_particles_entries_ascending():
    """The partner index of a live list: for each j exactly the entries (i, j) of the half
    list, ascending (the gather order of the partner terms)."""
    from dembpm.engine.neighbor import partners
    from factories import bonded_cluster
    sim = bonded_cluster(n_side=6, seed=2, velocity_scale=0.05)
    sim.run(30)
    off, nj = sim._nbr_off, sim._nbr_j[:sim._nbr_off[-1]]
    rev_off = np.zeros_like(off)
    rev = np.full(len(nj), -1, dtype=np.int32)
    partners(off, nj, rev_off, rev)
    assert (nj >= 0).sum() > 100                     # a real list, with partners
    for j in range(len(off) - 1):
        got = rev[rev_off[j]:rev_off[j + 1]]
        assert got.tolist() == np.nonzero(nj == j)[0].tolist()
    assert np.array_equal(rev_off, sim._rev_off) and np.array_equal(rev, sim._rev[:len(nj)])   # the engine's own


def test_particle_bond_lists_ascending_and_complete():
    from dembpm.engine.neighbor import particle_bonds
    rng = np.random.default_rng(2)
    n, nb = 50, 300
    L = rng.integers(0, n - 1, nb)
    R = L + 1 + (rng.integers(0, n, nb) % (n - 1 - L))
    o = np.lexsort((R, L))
    L, R = L[o].astype(np.int32), R[o].astype(np.int32)
    off = np.zeros(n + 1, dtype=np.int64)
    adj = np.full(2 * nb, -1, dtype=np.int32)
    particle_bonds(L, R, n, off, adj)
    for p in range(n):
        assert adj[off[p]:off[p + 1]].tolist() == np.nonzero((L == p) | (R == p))[0].tolist()
