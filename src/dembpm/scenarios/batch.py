"""SPTs run together (:class:`dembpm.engine.batch.Batch`): on the CUDA backend one set of
kernel launches per step advances every granule — a swarm iteration of a calibration, or the
members of an ensemble.

The members share one time step: the smallest of theirs (each SPT's own, given or advised), so
a member whose own step was larger runs with a finer one than alone; they share one output
interval: the smallest of theirs (a member records at least the points it asked for).  Each
member stops at its own end (its granule's height × its maximum strain) and leaves the batch.
Each returns the :class:`~dembpm.scenarios.result.Result` its own run would (no snapshots).
"""
from __future__ import annotations

from ..engine.batch import Batch


def run_spts(scenarios, backend: str = "cuda") -> list:
    """Run the SPTs ``scenarios`` together on ``backend``; their results, in order."""
    states = [scen.start() for scen in scenarios]
    dt = min(st["sim"].dt for st in states)
    for scen, st in zip(scenarios, states):
        if st["sim"].dt != dt:
            scen.retime(st, dt)
    every = min(st["every"] for st in states)
    for st in states:
        st["every"] = every
    Batch([st["sim"] for st in states], backend=backend).run_to([st["steps"] for st in states], every)
    for st in states:
        st["wall_time_s"] = st["sim"].wall_time_s
    return [scen.result(st) for scen, st in zip(scenarios, states)]
