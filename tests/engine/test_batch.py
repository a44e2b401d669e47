"""Batch set-up rules (the CUDA runs themselves: test_cuda_backend.py, under the simulator)."""
import numpy as np
import pytest

from dembpm.engine.batch import Batch
from dembpm.errors import ParameterError

from factories import two_spheres


def test_members_must_share_the_time_step_and_gravity():
    with pytest.raises(ParameterError, match=r"batch member 1: time step dt \(s\)"):
        Batch([two_spheres(dt=1e-7), two_spheres(dt=2e-7)], backend="cpu")
    with pytest.raises(ParameterError, match=r"batch member 1: gravity"):
        Batch([two_spheres(dt=1e-7), two_spheres(dt=1e-7, gravity=(0, 0, -9.81))], backend="cpu")
    with pytest.raises(ParameterError, match="must be a dembpm.engine.Simulation"):
        Batch([two_spheres(dt=1e-7), "x"], backend="cpu")


def test_cpu_batch_runs_each_member_to_its_target_as_alone():
    a, b = two_spheres(dt=1e-7, speed=0.1), two_spheres(dt=1e-7, speed=0.2)
    seen = []
    Batch([a, b], backend="cpu").run_to([120, 80], 40, lambda k, sim, out: seen.append((k, out.step)))
    assert (a.step, b.step) == (120, 80)
    assert seen == [(0, 40), (0, 80), (0, 120), (1, 40), (1, 80)]
    c = two_spheres(dt=1e-7, speed=0.2)
    c.run(80, 40)
    assert np.array_equal(c.position, b.position)
    with pytest.raises(ParameterError, match="targets"):
        Batch([two_spheres(dt=1e-7), two_spheres(dt=1e-7)], backend="cpu").run_to([100], 40)


def test_time_step_changes_only_before_the_first_step():
    s = two_spheres(dt=1e-7)
    s.set_time_step(5e-8)
    assert s.dt == 5e-8
    s.run(1)
    with pytest.raises(ParameterError, match="only before the first step"):
        s.set_time_step(1e-8)
