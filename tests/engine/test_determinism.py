"""Bitwise determinism: same seed -> same numbers; 1 thread == 2 threads."""
import numpy as np
import pytest

from dembpm.engine import kernels as K
from factories import agglomerate_between_plates

STEPS = 3000


def run(threads=1, seed=1, draw_seed=None):
    sim = agglomerate_between_plates(seed=seed, threads=threads, punch_speed=2.0)
    if draw_seed is not None:
        sim._ip[K.IP_SEED] = draw_seed          # same packing, different random draws of the bond law
    sim.run(STEPS, output_interval=500)
    return sim


def fingerprint(sim):
    b = sim.bond_state()
    log = sim.broken_bonds
    return [sim.position, sim.velocity, sim.angular_velocity, sim.force, b["shear_displacement"],
            b["plastic_strain"], b["events"], log["step"], log["bond"], log["strain"],
            np.array([o.wall_force_mean for o in sim.outputs])]


@pytest.fixture(scope="module")
def reference():
    sim = run()
    b = sim.bond_state()
    assert sim.broken_bonds["step"].size > 0 and b["events"].sum() > 0   # bonds crack and break
    return fingerprint(sim)


def test_same_seed_bitwise_identical(reference):
    for a, b in zip(reference, fingerprint(run())):
        assert np.array_equal(a, b)


def test_one_and_two_threads_bitwise_identical(reference):
    sim = run(threads=2)
    assert sim.block_count > 2 and sim.n_particles > 128   # work really splits
    for a, b in zip(reference, fingerprint(sim)):
        assert np.array_equal(a, b)


def test_other_seed_other_draws(reference):
    other = fingerprint(run(draw_seed=2))
    assert not np.array_equal(reference[5], other[5])


def test_break_log_growth_mid_step_is_exact(reference):
    """A log far too small (grown mid-step, many times) gives the same run and the same log."""
    sim = agglomerate_between_plates(seed=1, punch_speed=2.0)
    sim._log_alloc(2)
    sim.run(STEPS, output_interval=500)
    assert sim._log[0].shape[0] > 2
    for a, b in zip(reference, fingerprint(sim)):
        assert np.array_equal(a, b)
