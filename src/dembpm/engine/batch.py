"""Independent simulations advanced together (batched ensembles: one SPT per swarm member, one
per granule of an ensemble, one per point of a sensitivity study).

Backends (``Batch(sims, backend=…)``):

* ``"cuda"``: the members are merged on the device (:mod:`dembpm.engine.cuda_backend`): one set
  of kernel launches per step advances all of them, so that a hundred small systems fill one GPU
  instead of each leaving it idle.  Members never interact: each keeps its own cells, walls,
  materials, bond types, domain, seed and particle blocks; what they share is the time step,
  gravity and the switches (checked).
* ``"cpu-batch"``: members that are one granule — the same spheres, bonds and walls; their own
  materials, bond parameters, seed, gravity, state and wall motion — run as lanes of one
  compiled step loop with the member index innermost in every array
  (:mod:`dembpm.engine.cpu_batch`, :mod:`dembpm.engine.lane_kernels`): one core advances them
  all, each element's physics vectorised across the members, and each member's numbers are
  bitwise those of its lone run.  Members of different granules form separate groups, run one
  group after the other.  A member that becomes unstable stops there; the others go on.  An
  idle lane costs as much as a busy one, so a group runs as lanes only while it fills them
  (:data:`~dembpm.engine.cpu_batch.MIN_LANES` members, measured): a smaller group runs one by
  one, and the members left when others end leave the lanes and go on alone, bit for bit the
  same.
* ``"cpu"``: the members run one after the other (the reference).

Each member stays a :class:`~dembpm.engine.simulation.Simulation`: it records its own outputs,
its own broken-bond log, and its results, checkpoints and diagnostics are those of a lone run.
Members may stop at different steps (:meth:`Batch.run_to`): a member that reaches its target,
or whose output callback says it is done, leaves the batch; the others go on.
"""
from __future__ import annotations

import time

from .. import _validate as V
from .. import layout as L
from .simulation import Simulation, SimulationError, check_backend

#: the batch backends (a member simulation itself is built for "cpu" or "cuda")
BATCH_BACKENDS = ("cpu", "cpu-batch", "cuda")


def check_batch_backend(backend) -> str:
    """The batch backend's name, checked (one line naming the accepted ones)."""
    if backend == "cpu-batch":
        return backend
    if backend not in BATCH_BACKENDS:
        raise V.ParameterError(f"backend must be one of {', '.join(BATCH_BACKENDS)}, got {backend!r}")
    return check_backend(backend)


def member_backend(backend: str) -> str:
    """The backend a member's own simulation is built for under the batch ``backend``."""
    return "cpu" if backend == "cpu-batch" else backend


class Batch:
    """Simulations ``sims`` advanced together on ``backend`` (module docstring)."""

    def __init__(self, sims, backend: str = "cuda"):
        self.sims = list(sims)
        for k, s in enumerate(self.sims):
            if not isinstance(s, Simulation):
                raise V.ParameterError(f"batch member {k} must be a dembpm.engine.Simulation")
        self.backend = check_batch_backend(backend)
        if self.backend == "cpu-batch":
            from .cpu_batch import lane_groups
            self.groups = lane_groups(self.sims)
        else:
            from .cuda_backend import check_members
            check_members(self.sims)

    def __len__(self):
        return len(self.sims)

    def run(self, steps: int, output_interval: int | None = None, callback=None, keep_going: bool = False):
        """Advance every member by ``steps`` steps, each recording its output every
        ``output_interval`` steps (and at the end); ``callback(k, sim, output)`` after each."""
        steps = V.integer("steps", steps, 0)
        return self.run_to([s.step + steps for s in self.sims], output_interval, callback, keep_going)

    def run_to(self, targets, output_interval: int | None = None, callback=None, keep_going: bool = False):
        """Advance member k to step ``targets[k]``, recording its output every
        ``output_interval`` steps (one interval for all: the members step together) and at its
        target; ``callback(k, sim, output)`` after each record — if it returns True, member k
        ends there.  A member that became unstable raises its
        :class:`~dembpm.engine.simulation.SimulationError` (its ``member`` attribute says which;
        the others keep the state of that step) — or, with ``keep_going``, leaves the batch
        while the others go on.  Returns the members' errors (None for each that ran through)."""
        targets = [V.integer(f"targets[{k}]", t, s.step) for k, (t, s) in enumerate(zip(targets, self.sims))]
        if len(targets) != len(self.sims):
            raise V.ParameterError(f"targets: one step per member ({len(self.sims)}), got {len(targets)}")
        every = None if output_interval is None else V.integer("output_interval", output_interval, 1)
        errors = [None] * len(self.sims)
        if self.backend == "cpu":
            self._run_cpu(targets, every, callback, keep_going, errors)
        elif self.backend == "cpu-batch":
            from .cpu_batch import Lanes, worth_lanes
            for group in self.groups:
                rest = group
                if worth_lanes(len(group)):
                    rest = self._run_together(group, Lanes([self.sims[k] for k in group]), targets, every,
                                              callback, keep_going, errors)
                if rest:
                    self._run_cpu(targets, every, callback, keep_going, errors, rest)
        else:
            self._run_together(list(range(len(self.sims))), None, targets, every, callback, keep_going, errors)
        return errors

    def _run_cpu(self, targets, every, callback, keep_going, errors, members=None):
        """Members ``members`` (indices; all if None) one after the other."""
        for k in range(len(self.sims)) if members is None else members:
            s, t = self.sims[k], targets[k]
            done = []

            def cb(sim, out, k=k, done=done):
                if callback is not None and callback(k, sim, out) is True:
                    done.append(True)

            try:
                while s.step < t and not done:
                    n = t - s.step if every is None else min(t - s.step, every - s._interval_steps % every)
                    s.run(n, every, cb)
            except SimulationError as e:
                e.member = k
                if not keep_going:
                    raise
                errors[k] = e

    def _run_together(self, group, lanes, targets, every, callback, keep_going, errors):
        """Members ``group`` (indices) stepped together: as ``lanes`` (the CPU batch: lane g is
        member group[g]), or on the GPU (``lanes`` None).  Returns the members left to run one
        by one: on the CPU batch, once too few are active for the lanes to pay
        (:func:`~dembpm.engine.cpu_batch.worth_lanes`), they leave it, their state in their own
        simulations, and go on alone (bit for bit as in the lanes)."""
        if lanes is None:
            from .cuda_backend import run_steps
        else:
            from .cpu_batch import worth_lanes
        lane_of = {k: g for g, k in enumerate(group)}
        t_start = time.perf_counter()
        while True:
            active = [k for k in group if self.sims[k].step < targets[k] and errors[k] is None]
            if not active:
                return []
            if lanes is not None and not worth_lanes(len(active)):
                for k in active:
                    lanes.scatter(lane_of[k])
                return active
            n = min(targets[k] - self.sims[k].step for k in active)
            if every is not None:
                n = min(n, min(every - self.sims[k]._interval_steps % every for k in active))
            members = [self.sims[k] for k in active]
            if lanes is not None:
                lanes.set_active([lane_of[k] for k in active])
                lanes.run(n)
            else:
                done = run_steps(members, n)
            t_now = time.perf_counter()
            for k in active:
                s = self.sims[k]
                step = lanes.step_of(lane_of[k]) if lanes is not None else s.step + done
                s._interval_steps += step - s.step
                s.step = step
                s.wall_time_s += (t_now - t_start) / len(members)
            t_start = t_now
            for k in active:
                s = self.sims[k]
                if lanes is not None and lanes.failed(lane_of[k]):
                    lanes.scatter(lane_of[k])
                if s._status[L.S_CODE] == L.ST_UNSTABLE:
                    s._status[L.S_CODE] = L.ST_OK
                    try:
                        s._raise_unstable(None if callback is None else (lambda sim, out, k=k: callback(k, sim, out)))
                    except SimulationError as e:
                        e.member = k
                        if not keep_going:
                            raise
                        errors[k] = e
                    continue
                s._status[L.S_CODE] = L.ST_OK
                if (every is not None and s._interval_steps % every == 0) or s.step == targets[k]:
                    if lanes is not None:
                        lanes.scatter(lane_of[k])
                    out = s._record()
                    if lanes is not None:
                        lanes.recorded(lane_of[k])
                    if callback is not None and callback(k, s, out) is True:
                        targets[k] = s.step
