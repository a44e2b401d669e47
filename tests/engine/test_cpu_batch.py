"""The CPU batch backend (engine/cpu_batch.py, engine/lane_kernels.py): members of one granule
with their own parameters, run as lanes of one step loop, against their lone runs."""
import os
import sys

import numpy as np
import pytest

from dembpm.engine import cpu_batch
from dembpm.engine.batch import Batch
from dembpm.engine.simulation import SimulationError
from dembpm.errors import ParameterError
from dembpm.granules.presets import preset

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "benchmarks"))
from scenes import small_granule_between_plates  # noqa: E402


def granule(**kw):
    """A small LF-structure granule (1.2 mm) between a base plate and a punch (5 m/s unless
    given): bonds break within a few hundred steps."""
    kw.setdefault("D", 1.2e-3)
    return small_granule_between_plates(**kw)


BASE = preset("LF")
MEMBERS = [dict(),
           dict(overrides={"core_youngs_modulus": 1.5 * BASE.core.youngs_modulus}),
           dict(overrides={"bond.core-core.breakage_strain": 0.7 * BASE.bonds["core-core"].breakage_strain}),
           dict(overrides={"core.density": 2.0 * BASE.core.density}, punch_speed=3.0, gravity=(0.0, 0.0, 0.0))]


@pytest.fixture(autouse=True)
def lanes_for_any_number(monkeypatch):
    """Members run as lanes however few they are (by default a group must fill the lanes)."""
    monkeypatch.setattr(cpu_batch, "MIN_LANES", 1)


def same(a, b):
    """Every state array, the log and every output of two simulations, bit for bit (but the
    rebuild count: a batch rebuilds its union list whenever one member needs it)."""
    for name in ("position", "velocity", "angular_velocity", "force", "wall_position"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    sa, sb = a.bond_state(), b.bond_state()
    for k in sa:
        assert np.array_equal(np.asarray(sa[k]), np.asarray(sb[k])), k
    la, lb = a.broken_bonds, b.broken_bonds
    for k in la:
        assert np.array_equal(np.asarray(la[k]), np.asarray(lb[k])), k
    assert len(a.outputs) == len(b.outputs)
    for oa, ob in zip(a.outputs, b.outputs):
        for k, va in vars(oa).items():
            if k == "rebuilds":
                continue
            assert np.array_equal(np.asarray(va), np.asarray(getattr(ob, k))), (oa.step, k)


def test_members_equal_their_lone_runs_bitwise_through_breakage():
    steps, every = 700, 50
    alone = []
    for kw in MEMBERS:
        s = granule(**kw)
        s.run(steps, every)
        alone.append(s)
    broken = [s.n_broken_bonds for s in alone]
    assert min(broken) > 0                                   # the runs break bonds
    assert len({tuple(sorted(s.broken_bonds["bond"])) for s in alone}) == len(alone)   # each its own breaks
    batch = [granule(**kw) for kw in MEMBERS]
    errors = Batch(batch, backend="cpu-batch").run(steps, every)
    assert errors == [None] * len(batch)
    for a, b in zip(alone, batch):
        same(a, b)
    # a member goes on alone from where the batch left it, as its lone run does
    alone[0].run(60, every)
    batch[0].run(60, every)
    same(alone[0], batch[0])


def test_bonded_contacts_off_and_a_member_pushed_through_a_wall_match_lone_runs():
    kw = dict(contacts_between_bonded=False, overlap_policy="continue")
    members = [dict(**kw), dict(punch_speed=40.0, **kw)]      # the fast punch pushes spheres through the base
    alone = []
    for m in members:
        s = granule(**m)
        s.run(500, 100)
        alone.append(s)
    assert alone[1].n_removed > 0 and alone[0].n_removed == 0
    batch = [granule(**m) for m in members]
    Batch(batch, backend="cpu-batch").run(500, 100)
    for a, b in zip(alone, batch):
        same(a, b)
        assert a.n_removed == b.n_removed and a.n_through == b.n_through


def test_a_member_that_ends_early_or_fails_does_not_stop_the_others():
    fast = dict(punch_speed=2000.0)                          # overlap beyond the guard within a few steps
    with pytest.raises(SimulationError) as lone_err:
        granule(**fast).run(400, 50)
    lone = granule()
    lone.run(300, 50)
    batch = [granule(), granule(**fast), granule()]
    stops = []

    def cb(k, sim, out):
        if k == 2 and out.step == 150:
            stops.append(k)
            return True                                      # member 2 is done at step 150
        return False

    errors = Batch(batch, backend="cpu-batch").run_to([300, 400, 300], 50, cb, keep_going=True)
    assert errors[0] is None and errors[2] is None and stops == [2]
    assert isinstance(errors[1], SimulationError) and errors[1].member == 1
    assert str(errors[1]) == str(lone_err.value) and errors[1].step == lone_err.value.step
    assert batch[2].step == 150 and batch[0].step == 300
    same(lone, batch[0])
    early = granule()
    early.run(150, 50)
    same(early, batch[2])
    with pytest.raises(SimulationError) as e:              # without keep_going the batch raises
        Batch([granule(), granule(**fast)], backend="cpu-batch").run(400, 50)
    assert e.value.member == 1


def test_too_few_members_for_the_lanes_run_one_by_one_and_leave_the_lanes_when_others_end(monkeypatch):
    monkeypatch.setattr(cpu_batch, "MIN_LANES", 3)
    built, one_by_one = [], []
    init, run_cpu = cpu_batch.Lanes.__init__, Batch._run_cpu

    def lanes_init(self, sims):
        built.append(len(sims))
        init(self, sims)

    def spy_run_cpu(self, targets, every, callback, keep_going, errors, members=None):
        one_by_one.append(list(members))
        return run_cpu(self, targets, every, callback, keep_going, errors, members)

    monkeypatch.setattr(cpu_batch.Lanes, "__init__", lanes_init)
    monkeypatch.setattr(Batch, "_run_cpu", spy_run_cpu)
    # three members as lanes; member 2 is done at step 150: the two left leave the lanes and go on
    # alone, each bit for bit its lone run
    batch = [granule(**MEMBERS[0]), granule(**MEMBERS[1]), granule()]
    Batch(batch, backend="cpu-batch").run(400, 50, lambda k, sim, out: k == 2 and out.step == 150)
    assert built == [3] and one_by_one == [[0, 1]]
    assert [s.step for s in batch] == [400, 400, 150]
    for kw, s, n in ((MEMBERS[0], batch[0], 400), (MEMBERS[1], batch[1], 400), ({}, batch[2], 150)):
        ref = granule(**kw)
        ref.run(n, 50)
        same(ref, s)
    assert batch[1].n_broken_bonds > 0
    # two members, fewer than the lanes need: one by one from the start
    built.clear()
    one_by_one.clear()
    Batch([granule(), granule()], backend="cpu-batch").run(100, 50)
    assert built == [] and one_by_one == [[0, 1]]


def test_members_of_other_granules_run_in_their_own_groups_and_unsupported_ones_are_refused():
    a, b, c = granule(seed=1), granule(seed=2), granule(seed=1, overrides={"core.density": 1000.0})
    batch = Batch([a, b, c], backend="cpu-batch")
    assert batch.groups == [[0, 2], [1]]
    batch.run(200, 100)
    for kw, s in ((dict(seed=1), a), (dict(seed=2), b), (dict(seed=1, overrides={"core.density": 1000.0}), c)):
        ref = granule(**kw)
        ref.run(200, 100)
        same(ref, s)
    loaded = granule()
    loaded.set_external_force(np.ones((loaded.n_particles, 3)) * 1e-6)
    with pytest.raises(ParameterError, match="external loads") as e:
        Batch([granule(), loaded], backend="cpu-batch")
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="backend must be one of cpu, cpu-batch, cuda"):
        Batch([granule()], backend="lanes")
