"""SPTs run together (:class:`dembpm.engine.batch.Batch`): a swarm iteration of a calibration,
the points of a sensitivity study, or the members of an ensemble — on the CUDA backend in one
set of kernel launches per step; on ``"cpu-batch"`` as the lanes of one vectorised step loop on
one core (SPTs of one granule: :mod:`dembpm.engine.cpu_batch`); on ``"cpu"`` one after the other.

The members share one time step: the smallest of theirs (each SPT's own, given or advised), so
a member whose own step was larger runs with a finer one than alone; they share one output
interval: the smallest of theirs (a member records at least the points it asked for).  Each
member stops at its own end (its granule's height × its maximum strain), or where its own end
condition says so (an SPT that stops once its crushing point is decided), and leaves the batch.
Each returns the :class:`~dembpm.scenarios.result.Result` its own run would (no snapshots).
"""
from __future__ import annotations

from ..engine.batch import Batch


def run_spts(scenarios, backend: str = "cuda", keep_going: bool = False) -> list:
    """Run the SPTs ``scenarios`` together on ``backend``; their results, in order.  A member
    that becomes unstable raises its :class:`~dembpm.engine.simulation.SimulationError` — or,
    with ``keep_going``, takes that error's place in the list while the others run on."""
    states = [scen.start() for scen in scenarios]
    dt = min(st["sim"].dt for st in states)
    for scen, st in zip(scenarios, states):
        if st["sim"].dt != dt:
            scen.retime(st, dt)
    every = min(st["every"] for st in states)
    for st in states:
        st["every"] = every
    ends = [getattr(scen, "end_condition", None) for scen in scenarios]

    def ended(k, sim, out):
        if ends[k] is not None and sim.step < states[k]["steps"] and ends[k](states[k]):
            states[k]["steps"] = sim.step
            return True
        return False

    errors = Batch([st["sim"] for st in states], backend=backend).run_to(
        [st["steps"] for st in states], every, ended, keep_going=keep_going)
    for st in states:
        st["wall_time_s"] = st["sim"].wall_time_s
    return [scen.result(st) if err is None else err for scen, st, err in zip(scenarios, states, errors)]
