"""Beam bonds and their laws through the engine (theory.md (27)–(40))."""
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
    sim.set_position(x0)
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


def test_elasto_plastic_shear_cap():
    """MUSEN's cap: the shear stress G|ξ_t|/L0 never exceeds σ_y; the shear force plateaus at σ_y·A."""
    sy = 2e5
    model = BondModel("elasto-plastic", E, NU, D, yield_stress=sy, breakage_strain=1.0)
    u, dt = 1.0, 1e-8
    sim = pair(model, (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt)
    def tangential(s, x):
        n = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
        F = s.force[0]
        return np.linalg.norm(F - np.dot(F, n) * n)

    ft = []
    for _ in range(1200):
        x = sim.position
        sim.run(1)
        ft.append(tangential(sim, x))
    ft = np.array(ft)
    k_cap = int(sy * L0 / (G * u * dt))                      # ~520 steps until G ξ/L0 reaches σ_y
    assert ft[k_cap // 2] == pytest.approx(G * A / L0 * (k_cap // 2 + 1) * u * dt, rel=1e-3)
    assert np.all(ft <= sy * A * (1 + 1e-9))
    assert np.allclose(ft[k_cap + 10:], sy * A, rtol=1e-9)
    no_cap = pair(model.replace(shear_cap=False), (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt)
    x = no_cap.position
    no_cap.run(1200)
    assert tangential(no_cap, no_cap.position) > 1.5 * sy * A


def test_micro_cracking_shear_drop():
    """When G|ξ_t|/L0 exceeds σ_y, ξ_t drops by an independent factor η = W·U(seed, id, event)."""
    sy, seed, W = 2e5, 5, 0.8
    model = BondModel("micro-cracking", E, NU, D, yield_stress=sy, breakage_strain=1.0, damage_scale=W)
    u, dt = 1.0, 1e-8
    sim = pair(model, (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt, seed=seed)
    xi, ev, vt = [], [], []
    for _ in range(1500):
        x = sim.position
        n = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])
        vt.append(u * math.sqrt(1 - n[1] ** 2))               # |v_rel,t| in the current tangent plane
        sim.run(1)
        b = sim.bond_state()
        xi.append(np.linalg.norm(b["shear_displacement"][0]))
        ev.append(b["events"][0])
    xi, ev, vt = np.array(xi), np.array(ev), np.array(vt)
    drops = np.nonzero(np.diff(ev) > 0)[0] + 1
    assert len(drops) >= 2
    for s in drops:
        before = xi[s - 1] + vt[s] * dt                        # the shear displacement the step reached
        assert G * before / L0 > sy                            # it exceeded the yield stress
        eta = W * uniform_reference(seed, 0, int(ev[s]) - 1)
        assert xi[s] == pytest.approx(eta * before, rel=1e-6)
    off = pair(model.replace(shear_drop=False), (L0, 0, 0), (0, 0, 0), vL=(0, u, 0), dt=dt, seed=seed)
    off.run(1500)
    assert off.bond_state()["events"][0] == 0


def test_compressive_yield_and_breakage_strain():
    sy = 2e5
    model = BondModel("elasto-plastic", E, NU, D, yield_stress=sy, breakage_strain=1.0,
                      compressive_yield_ratio=2.0, compressive_breakage_strain=0.01)
    rate = 1e-3 * L0 / 1e-8 / 100                          # 1e-5 strain per step
    eps, sig, ep, sim = _axial_path(model, [(-rate, 1500)])
    live = sig[eps > -0.01]
    assert live.min() == pytest.approx(-2 * sy, rel=1e-12)  # compressive plateau at 2 σ_y
    log = sim.broken_bonds
    assert log["cause"].tolist() == ["compression strain"] and log["strain"][0] < -0.01
    assert log["step"][0] == int(np.argmax(eps < -0.01))
