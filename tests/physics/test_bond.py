"""Beam bonds and their laws through the engine (physics.md [15]–[20], [11]–[14])."""
import math

import numpy as np
import pytest

from dembpm.engine import BondModel, Bonds, Particles, Simulation
from dembpm.physics.rng import uniform_reference
from factories import elastic_bond, materials, one_bond

E, NU, R, L0 = 1e8, 0.3, 0.5e-3, 1e-3
D = 2 * R
A, I = math.pi * D ** 2 / 4, math.pi * D ** 4 / 64
G = E / (2 * (1 + NU))


def pair(model, xL, xR, vL=(0, 0, 0), vR=(0, 0, 0), wL=(0, 0, 0), wR=(0, 0, 0), dt=1e-9, L0=L0, **kw):
    """Two fixed particles (prescribed motion) joined by one bond of rest length L0."""
    p = Particles([xL, xR], [R, R], [0, 0], velocity=[vL, vR], angular_velocity=[wL, wR], fixed=[True, True])
    return Simulation(p, materials(), bond_models=[model], bonds=Bonds([0], [1], 0, length=[L0]),
                      gravity=(0, 0, 0), dt=dt, contacts_between_bonded=False, **kw)


def test_axial_stiffness():
    d = 1e-9
    sim = pair(elastic_bond(E, NU, D), (L0 + d, 0, 0), (0, 0, 0))
    sim.run(1)
    F = sim.force
    assert F[0, 0] == pytest.approx(-E * A / L0 * d, rel=1e-6)      # pulls L back towards R
    assert np.array_equal(F[1], -F[0])


def test_shear_stiffness():
    u, dt, k = 1e-3, 1e-9, 100                                     # δ = 1e-10 m
    sim = pair(elastic_bond(E, NU, D), (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt)
    sim.run(k)
    F = sim.force[0]
    assert F[1] == pytest.approx(-G * A / L0 * (k * u * dt), rel=1e-6)


def test_torsion_stiffness():
    om, dt, k = 1.0, 1e-9, 100
    sim = pair(elastic_bond(E, NU, D), (L0, 0, 0), (0, 0, 0), wL=(om, 0, 0), dt=dt)
    sim.run(k)
    T = sim.torque
    assert T[0, 0] == pytest.approx(-G * 2 * I / L0 * k * om * dt, rel=1e-6)
    assert T[1, 0] == pytest.approx(+G * 2 * I / L0 * k * om * dt, rel=1e-6)


def test_bending_stiffness():
    om, dt, k = 1.0, 1e-9, 100                  # opposite spins: no shear from ω × b/2
    sim = pair(elastic_bond(E, NU, D), (L0, 0, 0), (0, 0, 0), wL=(0, om, 0), wR=(0, -om, 0), dt=dt)
    sim.run(k)
    T = sim.torque
    assert T[0, 1] == pytest.approx(-E * I / L0 * 2 * om * k * dt, rel=1e-6)
    assert abs(sim.force[0, 2]) < 1e-12 * E * I / L0 / L0


def test_stored_vectors_follow_a_rigid_rotation():
    """A bonded pair spinning rigidly about z: the shear displacement keeps its length and turns
    with the bond (proper rotation), so the force in the bond's frame is unchanged."""
    u, dt = 1e-3, 1e-9
    sim = pair(elastic_bond(E, NU, D), (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt)
    sim.run(100)
    xi0 = sim.bond_state()["shear_displacement"][0].copy()
    # now rotate rigidly about z through the bond centre at Ω (v = Ω × r, ω = Ω)
    Om = 200.0
    x = sim.position
    c = 0.5 * (x[0] + x[1])
    v = np.cross([0, 0, Om], x - c)
    sim.set_velocity(v, np.tile([0, 0, Om], (2, 1)))
    steps = 5000                                             # 1e-3 rad
    for _ in range(steps):
        x = sim.position
        sim.set_velocity(np.cross([0, 0, Om], x - c), None)
        sim.run(1)
    xi = sim.bond_state()["shear_displacement"][0]
    assert np.linalg.norm(xi) == pytest.approx(np.linalg.norm(xi0), rel=1e-9)
    b = sim.position[0] - sim.position[1]
    assert abs(np.dot(xi, b)) / (np.linalg.norm(xi) * np.linalg.norm(b)) < 1e-6   # stays tangential
    ang = math.atan2(np.cross(xi0, xi)[2], np.dot(xi0, xi))
    assert ang == pytest.approx(Om * steps * dt, rel=1e-3)


def _axial_path(model, velocities, dt=1e-8, seed=0):
    """Drive L along x with a sequence of (velocity, steps); return per-step strain (at the
    force evaluation), normal stress from the force, plastic strain, and the simulation."""
    sim = pair(model, (L0, 0, 0), (0, 0, 0), dt=dt, seed=seed)
    eps, sig, ep = [], [], []
    for vel, k in velocities:
        sim.set_velocity([[vel, 0, 0], [0, 0, 0]])
        for _ in range(k):
            x = sim.position
            eps.append((np.linalg.norm(x[0] - x[1]) - L0) / L0)
            sim.run(1)
            sig.append(-sim.force[0, 0] / A)
            ep.append(sim.bond_state()["plastic_strain"][0])
    return np.array(eps), np.array(sig), np.array(ep), sim


def test_elasto_plastic_path_and_break():
    sy, eb = 2e6, 0.05
    model = BondModel("elasto-plastic", E, NU, D, yield_stress=sy, breakage_strain=eb, compressive_yield_ratio=0.5)
    rate = 1e-3 * L0 / 1e-8 / 10                     # 1e-4 strain per step
    eps, sig, ep, sim = _axial_path(model, [(rate, 300), (-rate, 600), (rate, 1000)])
    # independent return mapping on the same strain path
    p = 0.0
    expect, broke = [], None
    for k, e in enumerate(eps):
        if e > eb and broke is None:
            broke = k
        if broke is not None:
            expect.append(0.0)
            continue
        s = E * (e - p)
        if s > sy:
            s, p = sy, e - sy / E
        elif s < -0.5 * sy:
            s, p = -0.5 * sy, e + 0.5 * sy / E
        expect.append(s)
    expect = np.array(expect)
    assert np.allclose(sig, expect, rtol=1e-9, atol=1e-6 * sy)
    assert sig.max() == pytest.approx(sy, rel=1e-12) and sig.min() == pytest.approx(-0.5 * sy, rel=1e-12)
    log = sim.broken_bonds
    assert list(log["step"]) == [broke] and log["cause"][0] == "tension strain"
    assert log["strain"][0] == pytest.approx(eps[broke], rel=1e-12) and log["strain"][0] > eb
    assert np.all(sig[broke:] == 0.0)
    assert not sim.bond_state()["active"][0] and sim.bond_state()["break_step"][0] == broke


@pytest.mark.parametrize("W", [1.0, 0.5])
def test_micro_cracking_drops(W):
    sy, seed = 2e5, 11
    model = BondModel("micro-cracking", E, NU, D, yield_stress=sy, breakage_strain=1.0, damage_scale=W)
    rate = 1e-3 * L0 / 1e-8 / 100                    # 1e-5 strain per step
    eps, sig, ep, sim = _axial_path(model, [(rate, 1500)], seed=seed)
    drops = np.nonzero(np.diff(sig) < 0)[0] + 1
    assert len(drops) >= 3
    for k, step in enumerate(drops):
        assert sig[step - 1] < sy <= E * (eps[step] - ep[step - 1]) * (1 + 1e-12)   # yield reached
        assert sig[step] == pytest.approx(W * uniform_reference(seed, 0, k) * sy, rel=1e-9)
    # between drops: elastic reloading with slope E
    ok = np.setdiff1d(np.arange(1, len(sig)), drops)
    assert np.allclose(np.diff(sig)[ok - 1], E * np.diff(eps)[ok - 1], rtol=1e-6)
    assert sim.bond_state()["events"][0] == len(drops)


def test_elastic_strength_break_causes():
    m = elastic_bond(E, NU, D, normal_strength=1e5, shear_strength=1e9)
    sim = pair(m, (L0 * (1 + 2e-3), 0, 0), (0, 0, 0))   # σ = 2e5 ≥ 1e5
    sim.run(1)
    assert sim.broken_bonds["cause"].tolist() == ["normal stress"]
    m = elastic_bond(E, NU, D, normal_strength=1e9, shear_strength=1e2)
    sim = pair(m, (L0, 0, 0), (0, 0, 0), vL=(0, 1.0, 0), dt=1e-8)
    sim.run(50)
    assert sim.broken_bonds["cause"].tolist() == ["shear stress"]
    assert np.all(sim.force == 0.0)


def test_one_bond_factory_gives_free_oscillation_at_axial_frequency():
    """L free, R fixed, pulled by δ: L oscillates at ω = √(k/m), k = E A/L0."""
    sim = one_bond(elastic_bond(E, NU, D), R=R, L0=L0, dt=2e-8)
    m = sim.mass[0]
    k = E * A / L0
    period = 2 * math.pi * math.sqrt(m / k)
    x0 = sim.position.copy()
    x0[0, 0] += 1e-7
    sim._x[sim._inv[0], 0] = x0[0, 0]
    xs = []
    n = int(2 * period / sim.dt)
    for _ in range(n):
        sim.run(1)
        xs.append(sim.position[0, 0] - L0)
    xs = np.array(xs)
    cross = np.nonzero((xs[:-1] > 0) & (xs[1:] <= 0))[0]
    assert len(cross) >= 2
    T = (cross[1] - cross[0]) * sim.dt
    assert T == pytest.approx(period, rel=2e-3)
