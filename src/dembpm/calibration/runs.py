"""One evaluation, as a worker runs it: the record of a point's run and the errors that make a
run "failed" rather than a bug.  Used by the evaluator (which submits :func:`run_one` to an
executor) and by the executors that run a batch their own way
(:class:`~dembpm.calibration.executors.BatchExecutor`); neither imports the other for it."""
from __future__ import annotations

import math
import os
import socket
import time

from ..errors import ParameterError
from .store import Record, Store

__all__ = ["EVALUATION_ERRORS", "make_record", "run_one"]


#: what a failed evaluation raises (recorded as failed, the study goes on)
EVALUATION_ERRORS = (ParameterError, FloatingPointError)


def run_one(problem, values: dict, key: str, fingerprint: str, store: Store | None) -> Record:
    """Evaluate one point (in a worker) and return its record (committed if ``store``)."""
    from ..engine.simulation import SimulationError
    t0 = time.perf_counter()
    try:
        out, err = problem.evaluate(values), None
    except (SimulationError, *EVALUATION_ERRORS) as e:
        out, err = None, e
    return make_record(problem, values, key, fingerprint, store, out, err, time.perf_counter() - t0)


def make_record(problem, values, key, fingerprint, store, out, err, wall_time_s) -> Record:
    """The record of one evaluation: its outcome ``out`` (a dict with ``objective``, ``summary``,
    ``curve``) or the error ``err`` it raised; committed if ``store``."""
    if err is None:
        status, error = "ok", ""
        J = float(out["objective"])
        summary, curve = out.get("summary", {}), out.get("curve", {})
    else:
        status, error, J, summary, curve = "failed", f"{type(err).__name__}: {err}", math.inf, {}, {}
    rec = Record(key=key, problem=fingerprint, params=dict(values), seed=int(problem.seed),
                 objective=J if status == "ok" else math.inf,
                 status=status, error=error, summary=summary, curve=curve,
                 wall_time_s=wall_time_s, worker=f"{socket.gethostname()}:{os.getpid()}",
                 finished_at=time.time())
    if store is not None:
        store.put(rec)
    return rec
