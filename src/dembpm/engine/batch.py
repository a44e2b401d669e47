"""Independent simulations advanced together (batched ensembles: one SPT per swarm member, one
per granule of an ensemble).

On the CUDA backend a :class:`Batch` merges its members on the device
(:mod:`dembpm.engine.cuda_backend`): one set of kernel launches per step advances all of them,
so that a hundred small systems fill one GPU instead of each leaving it idle.  Members never
interact: each keeps its own cells, walls, materials, bond types, domain, seed and particle
blocks; what they share is the time step, gravity and the switches (checked).  Each member
stays a :class:`~dembpm.engine.simulation.Simulation`: it records its own outputs, its own
broken-bond log, and its results, checkpoints and diagnostics are those of a lone run.  With
``backend="cpu"`` the members run one after the other (the reference).

Members may stop at different steps (:meth:`Batch.run_to`): a member that reaches its target
leaves the batch, the others go on.
"""
from __future__ import annotations

import time

from .. import _validate as V
from .. import layout as L
from .simulation import Simulation, check_backend


class Batch:
    """Simulations ``sims`` advanced together on ``backend`` (``"cuda"``, or ``"cpu"``: one
    after the other)."""

    def __init__(self, sims, backend: str = "cuda"):
        self.sims = list(sims)
        for k, s in enumerate(self.sims):
            if not isinstance(s, Simulation):
                raise V.ParameterError(f"batch member {k} must be a dembpm.engine.Simulation")
        self.backend = check_backend(backend)
        from .cuda_backend import check_members
        check_members(self.sims)

    def __len__(self):
        return len(self.sims)

    def run(self, steps: int, output_interval: int | None = None, callback=None):
        """Advance every member by ``steps`` steps, each recording its output every
        ``output_interval`` steps (and at the end); ``callback(k, sim, output)`` after each."""
        steps = V.integer("steps", steps, 0)
        self.run_to([s.step + steps for s in self.sims], output_interval, callback)

    def run_to(self, targets, output_interval: int | None = None, callback=None):
        """Advance member k to step ``targets[k]``, recording its output every
        ``output_interval`` steps (one interval for all: the members step together) and at its
        target; ``callback(k, sim, output)`` after each record.  A member that became unstable
        raises its :class:`~dembpm.engine.simulation.SimulationError` (its ``member`` attribute
        says which); the others keep the state of that step."""
        targets = [V.integer(f"targets[{k}]", t, s.step) for k, (t, s) in enumerate(zip(targets, self.sims))]
        if len(targets) != len(self.sims):
            raise V.ParameterError(f"targets: one step per member ({len(self.sims)}), got {len(targets)}")
        if self.backend == "cpu":
            for k, (s, t) in enumerate(zip(self.sims, targets)):
                s.run(t - s.step, output_interval, None if callback is None else
                      (lambda sim, out, k=k: callback(k, sim, out)))
            return
        from .cuda_backend import run_steps
        every = None if output_interval is None else V.integer("output_interval", output_interval, 1)
        t_start = time.perf_counter()
        while True:
            active = [k for k, s in enumerate(self.sims) if s.step < targets[k]]
            if not active:
                break
            n = min(targets[k] - self.sims[k].step for k in active)
            if every is not None:
                n = min(n, min(every - self.sims[k]._interval_steps % every for k in active))
            members = [self.sims[k] for k in active]
            done = run_steps(members, n)
            t_now = time.perf_counter()
            for s in members:
                s.step += done
                s._interval_steps += done
                s.wall_time_s += (t_now - t_start) / len(members)
            t_start = t_now
            for k in active:
                s = self.sims[k]
                if s._status[L.S_CODE] == L.ST_UNSTABLE:
                    s._status[L.S_CODE] = L.ST_OK
                    try:
                        s._raise_unstable(None if callback is None else (lambda sim, out, k=k: callback(k, sim, out)))
                    except Exception as e:
                        e.member = k
                        raise
                s._status[L.S_CODE] = L.ST_OK
            for k in active:
                s = self.sims[k]
                if (every is not None and s._interval_steps % every == 0) or s.step == targets[k]:
                    out = s._record()
                    if callback is not None:
                        callback(k, s, out)
