"""Sliding and rolling friction against their analytic decelerations."""
import math

import numpy as np
import pytest

from dembpm.physics.contact import effective_moduli
from factories import GRAIN, STEEL, sphere_on_wall

R, G_ACC = 1e-3, 9.81


def resting_sphere(mu_s, mu_r, v0=(0, 0, 0), w0=(0, 0, 0), **kw):
    """A sphere resting on a plane at its static Hertz overlap, gravity on."""
    sim = sphere_on_wall(R=R, speed=0.0, restitution=0.5, gravity=(0, 0, -G_ACC))
    m = sim.mass[0]
    Es, _ = effective_moduli(GRAIN.youngs_modulus, GRAIN.poisson_ratio, STEEL.youngs_modulus, STEEL.poisson_ratio)
    xi = (m * G_ACC / (4 / 3 * Es * math.sqrt(R))) ** (2 / 3)
    from dembpm.engine import Particles, PlaneWall, Simulation
    from factories import materials
    p = Particles([[0, 0, R - xi]], [R], [0], velocity=[v0], angular_velocity=[w0])
    return Simulation(p, materials(0.5, mu_s, mu_r), walls=[PlaneWall((0, 0, 0), (0, 0, 1), material="steel")],
                      gravity=(0, 0, -G_ACC), dt=sim.dt, **kw)


def test_sliding_deceleration_is_mu_g():
    mu = 0.3
    v0 = 0.05
    sim = resting_sphere(mu, 0.0, v0=(v0, 0, 0))
    t, v = [], []
    # sliding lasts 2/7 v0/(μ g) ≈ 4.9 ms; sample the middle of it
    for _ in range(60):
        sim.run(20)
        t.append(sim.time)
        v.append(sim.velocity[0, 0])
    t, v = np.array(t), np.array(v)
    sel = (t > 0.5e-3) & (v > 5 / 7 * v0 * 1.05)
    a = np.polyfit(t[sel], v[sel], 1)[0]
    assert a == pytest.approx(-mu * G_ACC, rel=0.01)
    # ... and the sphere ends rolling at 5/7 v0 (angular momentum about the contact point)
    sim.run(3000)
    assert sim.velocity[0, 0] == pytest.approx(5 / 7 * v0, rel=0.01)
    assert sim.angular_velocity[0, 1] * R == pytest.approx(sim.velocity[0, 0], rel=0.01)


def test_rolling_friction_decelerates_spin():
    """Spin about the contact normal: no slip, only the rolling torque μ_r R F_n acts:
    dω/dt = μ_r R m g / I = 2.5 μ_r g / R."""
    mu_r, w0 = 0.1, 50.0
    sim = resting_sphere(0.5, mu_r, w0=(0, 0, w0))
    sim.run(200)
    t0, w_a = sim.time, sim.angular_velocity[0, 2]
    sim.run(2000)
    t1, w_b = sim.time, sim.angular_velocity[0, 2]
    alpha = (w_b - w_a) / (t1 - t0)
    assert alpha == pytest.approx(-2.5 * mu_r * G_ACC / R, rel=0.01)
    assert np.linalg.norm(sim.velocity[0, :2]) < 1e-9


def test_rolling_friction_stops_a_spin_instead_of_reversing_it():
    """theory.md (22a): once the constant rolling torque has brought the spin down, the last step
    cuts it to what stops the spin — the sphere then rests with ω = 0, step after step.  Applied
    in full (``rolling_limit=False``, MUSEN's rule) the torque flips the spin every step instead."""
    mu_r, w0 = 0.1, 50.0
    t_stop = w0 / (2.5 * mu_r * G_ACC / R)                        # ≈ 0.2 s
    sim = resting_sphere(0.5, mu_r, w0=(0, 0, w0))
    n = int(1.2 * t_stop / sim.dt)
    sim.run(n)
    assert sim.angular_velocity[0, 2] == 0.0
    spins = []
    for _ in range(5):
        sim.run(1)
        spins.append(sim.angular_velocity[0, 2])
    assert spins == [0.0] * 5
    full = resting_sphere(0.5, mu_r, w0=(0, 0, w0), rolling_limit=False)
    full.run(n)
    spins = []
    for _ in range(6):
        full.run(1)
        spins.append(full.angular_velocity[0, 2])
    step = 2.5 * mu_r * G_ACC / R * full.dt                       # the spin lost per step
    assert all(a * b < 0 for a, b in zip(spins, spins[1:]))      # reverses every step
    assert max(abs(x) for x in spins) < 1.01 * step
