"""Walls: reaction forces, velocity schedules, cylinder contacts."""
import math

import numpy as np
import pytest

from dembpm.engine import CylinderWall, Particles, PlaneWall, Simulation, VelocitySchedule
from factories import materials, sphere_on_wall

R = 1e-3


def test_reaction_of_a_resting_sphere_is_its_weight():
    sim = sphere_on_wall(R=R, speed=0.0, restitution=0.1, gravity=(0, 0, -9.81))
    sim.run(40000, output_interval=1000)
    m = sim.mass[0]
    out = sim.outputs[-1]
    assert out.wall_force[0, 2] == pytest.approx(-m * 9.81, rel=1e-6)       # pushed down by the sphere
    assert out.wall_force_mean[0, 2] == pytest.approx(-m * 9.81, rel=1e-6)
    assert np.allclose(sim.force[0], 0.0, atol=1e-9 * m * 9.81)            # equilibrium


def test_interval_mean_is_the_mean_of_the_step_values():
    a = sphere_on_wall(R=R, speed=0.2, restitution=0.5)
    b = sphere_on_wall(R=R, speed=0.2, restitution=0.5)
    a.run(400, output_interval=1)
    b.run(400, output_interval=40)
    last = np.array([o.wall_force for o in a.outputs])
    means = np.array([o.wall_force_mean for o in b.outputs])
    assert np.allclose(means, last.reshape(10, 40, 1, 3).mean(axis=1), rtol=1e-12, atol=1e-18)
    assert np.array_equal(b.outputs[-1].wall_force, a.outputs[-1].wall_force)
    assert np.abs(last[:, 0, 2]).max() > 0            # there was an impact


def test_piecewise_linear_schedule_displacement():
    T, V, dt = 1e-3, -0.01, 1e-6
    sched = VelocitySchedule((0.0, T, 2 * T), ((0, 0, 0), (0, 0, V), (0, 0, V)))
    p = Particles([[0, 0, 0.5]], [R], [0])
    wall = PlaneWall((0, 0, 1.0), (0, 0, -1), material="steel", velocity=sched, name="punch")
    sim = Simulation(p, materials(), walls=[wall], gravity=(0, 0, 0), dt=dt)
    steps = 3000                                  # t = 3 ms
    sim.run(steps)
    t = steps * dt
    expect = 0.5 * V * T + V * (t - T)
    assert sim.outputs[-1].wall_displacement[0, 2] == pytest.approx(expect, rel=1e-9)
    assert np.allclose(sched.at(0.5 * T), [0, 0, 0.5 * V])


def test_cylinder_inner_wall_contact():
    Rc = 5e-3
    p = Particles([[Rc - R - 1e-6, 0, 0]], [R], [0], velocity=[[0.1, 0, 0]])
    cyl = CylinderWall((0, 0, 0), (0, 0, 1), Rc, material="steel")
    sim = Simulation(p, materials(restitution=0.5), walls=[cyl], gravity=(0, 0, 0))
    peak = np.zeros(3)
    for _ in range(100):
        sim.run(40)
        f = sim.outputs[-1].wall_force[0]
        if np.linalg.norm(f) > np.linalg.norm(peak):
            peak = f
    assert sim.velocity[0, 0] == pytest.approx(-0.05, abs=0.001)     # bounced back, e ≈ 0.5
    assert peak[0] > 0 and abs(peak[1]) < 1e-12 * peak[0]          # outward, radial
    # a particle inside and away from the surface feels nothing
    assert sim.outputs[-1].wall_contacts == 0


def test_cylinder_radial_normal_off_axis():
    Rc = 5e-3
    ang = 0.7
    pos = (Rc - R + 1e-5) * np.array([math.cos(ang), math.sin(ang), 0.0])
    p = Particles([pos + [0, 0, 2e-3]], [R], [0], fixed=[True])
    sim = Simulation(p, materials(), walls=[CylinderWall((0, 0, 0), (0, 0, 1), Rc, material="steel")],
                     gravity=(0, 0, 0))
    sim.run(1)
    f = sim.force[0]
    assert np.allclose(f / np.linalg.norm(f), [-math.cos(ang), -math.sin(ang), 0.0], atol=1e-12)


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_a_moving_punch_knocks_a_free_sphere_off_at_one_plus_e_times_its_speed(e):
    """A punch (a plane moving down at V, infinitely massive) hits a free sphere at rest, no
    gravity: in the punch's frame the sphere comes in at V and leaves at e·V, so afterwards it
    moves at −(1+e)·V.  The punch starts a whole radius away (5 skins): it only finds the sphere
    if its own motion triggers the neighbour rebuild.  Tolerance: the restitution error at the
    advised step (≤ 0.01 of V, test_restitution.py)."""
    V, gap = 0.5, R
    p = Particles([[0.0, 0.0, 0.0]], [R], [0])
    punch = PlaneWall((0, 0, R + gap), (0, 0, -1), material="steel", velocity=(0, 0, -V), name="punch")
    sim = Simulation(p, materials(restitution=e), walls=[punch], gravity=(0, 0, 0))
    assert sim.skin < gap / 4
    t_hit = gap / V
    sim.run(int(1.6 * t_hit / sim.dt), output_interval=100)
    assert sim.outputs[-1].wall_contacts == 0                      # separated again
    assert sim.velocity[0, 2] == pytest.approx(-(1 + e) * V, abs=0.01 * V)
    assert abs(sim.velocity[0, 0]) < 1e-12 and abs(sim.velocity[0, 1]) < 1e-12
    # momentum went only one way: the punch pushed; the sphere is below the punch face
    assert sim.position[0, 2] + R <= sim.wall_position[0, 2] + 1e-12
