"""The energy bound that stops an MPT which really blows up (theory.md (48c)): nothing can give
the particles more kinetic energy than the stored energy at the first output plus the walls'
work and gravity's since.  Checked against an elastic system where the bound is an equality,
and against a run made unstable by a time step beyond the critical one."""
import warnings

import numpy as np
import pytest

from dembpm.engine.simulation import SimulationError
from dembpm.engine.timestep import TimeStepWarning
from dembpm.scenarios import MPT
from dembpm.scenarios.series import energy_budget, energy_growth, energy_start

from factories import bonded_cluster, materials, sandwich


def test_the_bound_is_the_energy_an_elastic_system_gains_from_its_punch():
    """Restitution 1, no friction: kinetic + stored energy = start + the punch's work, so the
    bound holds with equality (to the contact law's integration error), at every output."""
    sim = sandwich(speed=0.05, dt=1e-7, mats=materials(restitution=1.0, sliding=0.0))
    sim.run(1000, output_interval=1000)
    start = energy_start(sim.outputs[0])
    for _ in range(19):
        sim.run(1000, output_interval=1000)
        o = sim.outputs[-1]
        ke, most = energy_budget(sim, start)
        assert energy_budget(sim, start) == (ke, most)   # each output's work counted once, however often asked
        assert ke <= most
        assert o.kinetic_energy + o.bond_energy + o.contact_energy == pytest.approx(most, rel=1e-3)
    assert most > 100 * start["energy_J"]               # the punch's work is what the bound is made of


def _cluster(factor):
    sim = bonded_cluster(n_side=3, velocity_scale=0.01, overlap_policy="continue")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TimeStepWarning)          # beyond the advisor's: wanted here
        sim.set_time_step(factor * sim.advice.advised_s)
    sim.run(1, output_interval=1)
    return sim, energy_start(sim.outputs[0])


def test_a_run_at_the_advised_step_stays_within_the_bound_and_one_beyond_the_critical_step_does_not():
    stable, start = _cluster(1.0)
    for _ in range(40):
        stable.run(20, output_interval=20)
        assert energy_growth(stable, start, 2.0) is None
    unstable, start = _cluster(5.0)
    unstable.run(20, output_interval=20)
    msg = energy_growth(unstable, start, 2.0)
    assert msg is not None and msg.startswith("energy growth: the kinetic energy given to the particles")
    assert unstable.n_removed > 0                      # thrown out of the domain: counted through what they carried


def test_the_mpt_stops_as_unstable_on_energy_growth():
    m = MPT("LF", n_agglomerates=1)                    # (not built: its check at each output is what is tested)
    sim, _ = _cluster(5.0)
    state = {}
    m.watch(state, sim, sim.outputs[-1])               # the first output: the reference
    sim.run(20, output_interval=20)
    with pytest.raises(SimulationError, match="energy growth") as e:
        m.watch(state, sim, sim.outputs[-1])
    assert e.value.cause == "energy growth" and e.value.step == 21
    assert np.isfinite(state["energy_start"]["energy_J"])
