"""Particles that leave the domain are removed with their bonds (cause "left domain") and the run
goes on (MUSEN's behaviour, theory.md (42a)); what they carried off is booked."""
import numpy as np
import pytest

from dembpm.engine import Bonds, Particles, PlaneWall, Simulation
from factories import elastic_bond, materials

BOX = ((-0.01, -0.01, -0.01), (0.01, 0.01, 0.01))
R = 1e-3


def shot(speed=50.0, bonded=True, **kw):
    """A bonded pair at rest (0, 1) and particle 2 bonded to 1 and fired out along +y; a weak
    bond so that it breaks by strain first is not wanted: the bond to 2 is strong."""
    x = [[-3e-3, 0, 0], [-1e-3, 0, 0], [1e-3, 0, 0]]
    v = [[0, 0, 0], [0, 0, 0], [0, speed, 0]]
    p = Particles(x, [R] * 3, [0] * 3, velocity=v)
    bonds = Bonds([0, 1], [1, 2], 0) if bonded else None
    model = elastic_bond(E=1e3, d=2 * R)            # soft: it stretches rather than stops the shot
    return Simulation(p, materials(), bond_models=[model] if bonded else [], bonds=bonds, gravity=(0, 0, 0),
                      domain=BOX, dt=1e-6, **kw)


def test_particle_shot_out_is_removed_with_its_bonds():
    sim = shot()
    out = sim.run(2000, output_interval=100)
    assert sim.n_removed == 1 and sim.removed.tolist() == [False, False, True]
    log = sim.broken_bonds
    assert list(log["cause"]) == ["left domain"] and int(log["bond"][0]) == 1
    assert out[-1].active_bonds == 1 and out[-1].removed_particles == 1
    assert np.all(sim.velocity[2] == 0) and np.all(sim.position[2] > -1)        # parked where it left
    assert sim.step == 2000                                                     # the run went on
    # the remaining pair keeps its bond and sees no contact with the removed particle
    assert sim.bond_state()["active"].tolist() == [True, False]


def test_energy_and_momentum_bookkeeping():
    """Free particles: kinetic energy + energy carried off is conserved through a removal, and so
    is momentum."""
    p = Particles([[0, 0, 0], [5e-3, 0, 0]], [R, R], [0, 0], velocity=[[0, 0, 1.0], [0, 50.0, 0]])
    sim = Simulation(p, materials(), gravity=(0, 0, 0), domain=BOX, dt=1e-6)
    out = sim.run(1000, output_interval=50)
    first, last = out[0], out[-1]
    assert last.removed_particles == 1
    assert last.kinetic_energy + last.removed_kinetic_energy == pytest.approx(first.kinetic_energy, rel=1e-12)
    assert np.allclose(last.momentum + last.removed_momentum, first.momentum, rtol=1e-12, atol=0)
    m = sim.mass[1]
    assert last.removed_kinetic_energy == pytest.approx(0.5 * m * 50.0 ** 2, rel=1e-12)


def test_removed_particle_feels_no_wall():
    """A particle sliding on an (infinite) plate out of the domain (driven: prescribed velocity,
    so it stays pressed into the plate) is removed and leaves the plate: no wall contact, no
    reaction on the plate afterwards."""
    p = Particles([[0, 0, R - 1e-7]], [R], [0], velocity=[[40.0, 0, 0]], fixed=[True])
    sim = Simulation(p, materials(sliding=0.0), walls=[PlaneWall((0, 0, 0), (0, 0, 1), material="steel")],
                     gravity=(0, 0, 0), domain=((-0.01, -0.01, -0.005), (0.01, 0.01, 0.01)), dt=1e-6)
    first = sim.run(1)[-1]
    assert first.wall_contacts == 1
    out = sim.run(1000, output_interval=100)
    assert sim.n_removed == 1 and out[-1].wall_contacts == 0 and np.all(sim.wall_force() == 0)


def test_removal_changes_nothing_while_no_particle_leaves():
    a = shot(speed=0.0)
    b = shot(speed=0.0, remove_escaped=False)
    a.run(300, output_interval=100)
    b.run(300, output_interval=100)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)


# ---------------------------------------------------------------- overlap policy (theory.md (48c))
def _sandwich_run(policy, steps=40000, every=2000, **kw):
    from dembpm.engine.simulation import SimulationError
    from factories import sandwich
    sim = sandwich(overlap_policy=policy, overlap_guard=0.5, **kw)
    try:
        sim.run(steps, output_interval=every)
    except SimulationError as e:
        return sim, e
    return sim, None


def test_an_overlap_beyond_the_guard_stops_the_run_under_policy_stop():
    sim, err = _sandwich_run("stop")
    assert err is not None and err.cause == "overlap beyond the guard fraction of the radius"
    assert sorted(err.particles) == [0, 1]                  # the pair's overlap (R* = R/2) grows fastest
    assert sim.n_removed == 0 and sim.n_through == 0


def test_under_policy_continue_the_pair_goes_on_and_spheres_pushed_through_a_wall_are_removed():
    """The punch closes on two stacked spheres: under "continue" the pair's overlap passes the
    guard without stopping the run; each sphere whose wall overlap passes it is pushed through
    (removed, counted, its bond broken with cause "left domain", its kinetic energy booked); the
    run reaches its end.  Up to the step where "stop" stops, the two policies are bit for bit the
    same run."""
    stop, err = _sandwich_run("stop", bonded=True)
    go, none = _sandwich_run("continue", bonded=True)
    assert err is not None and none is None and go.step == 40000
    assert go.n_through == 2 and go.n_removed == 2 and go.removed.tolist() == [True, True]
    out = go.outputs
    assert [o.through_wall for o in out] == [o.removed_particles for o in out]
    first = next(k for k, o in enumerate(out) if o.through_wall)
    assert max(o.overlap_max for o in out[:first]) > 0.5 * 1e-3     # the pair went past the guard, on
    assert list(go.broken_bonds["cause"]) == ["left domain"]
    assert out[-1].removed_kinetic_energy > 0 and out[-1].wall_contacts == 0 and out[-1].contacts == 0
    a, _ = _sandwich_run("stop", steps=err.step, every=err.step, bonded=True)
    b, _ = _sandwich_run("continue", steps=err.step, every=err.step, bonded=True)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)


def test_overlap_policy_is_checked():
    from dembpm import ParameterError
    from factories import sandwich
    with pytest.raises(ParameterError, match="overlap_policy must be one of 'stop', 'continue', got 'go'"):
        sandwich(overlap_policy="go")
