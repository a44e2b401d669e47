"""Batch evaluation through an executor, with the evaluation store in front of it.

``Evaluator.evaluate(points)`` takes a batch (one swarm iteration, one sensitivity design) and
returns one :class:`~dembpm.calibration.store.Record` per point, in order:

1. each point's key (problem fingerprint, exact values, seed) is looked up in the store: a hit
   is served, not recomputed (and re-scored when the problem has ``score``: the stored
   objective column is that of the problem that computed it); equal points within a batch
   are computed once;
2. the rest are submitted to the executor; a worker evaluates, stamps its wall time and — when
   the store is a shared file — commits the record itself; the caller commits it too
   (``INSERT OR IGNORE``: idempotent) as each future finishes, so a record is durable as soon
   as it exists;
3. ``stop_after`` (for tests and batch schedulers), Ctrl-C or SIGTERM (while a batch runs they
   only count, :class:`dembpm._signals.StopSignals`, and are acted on between the evaluator's steps): pending
   tasks are cancelled, running ones finish and are stored (a second Ctrl-C: not waited for),
   then :class:`Interrupted` is raised; a rerun with the same settings replays the same points and computes only what
   is missing.

Ensemble problems (a problem with ``members``, e.g. an SPT problem scored over K granules):
each point is K *runs*, one per member problem (its own fingerprint, seed and key, so a member's
run is the very record a single-granule problem of that seed stores); all runs of a batch go to
the executor together, and ``problem.combine(values, records, key)`` makes the point's record
(mean objective; failed when a member failed).  Counts (``computed``, ``served``,
``stop_after``) are in runs.

A failed run (the engine's instability guard, a preset value out of range) is a record with
status ``failed`` and objective +inf: the optimiser treats it as very bad, and it is served
from the store like any other result (it would fail again).  Any other exception is a bug: it
propagates and nothing is stored.
"""
from __future__ import annotations

import concurrent.futures as cf
import logging
import os
import time

from .._signals import StopSignals
from ..errors import Interrupted
from .executors import SerialExecutor
from .runs import run_one
from .store import Store, evaluation_key

__all__ = ["Evaluator", "Interrupted", "run_one"]
log = logging.getLogger(__name__)

#: seconds between two looks at the stop signals while waiting for evaluations
POLL_S = 0.2


class Evaluator:
    """Evaluate batches of points of ``problem`` through ``executor`` (default: in this process)
    with ``store`` (an :class:`Store` or a path; None: no store).  ``workers_write``: workers
    commit records themselves (local processes sharing the file system; set False for a
    remote cluster).  ``progress(record, evaluator)`` is called as each record arrives."""

    def __init__(self, problem, executor=None, store=None, *, workers_write: bool = True,
                 stop_after: int | None = None, progress=None):
        self.problem = problem
        self.executor = executor if executor is not None else SerialExecutor()
        self.store = Store(store) if isinstance(store, (str, os.PathLike)) else store
        self.fingerprint = problem.fingerprint()
        members = getattr(problem, "members", None)
        #: (problem, fingerprint) of each run a point needs: the problem itself, or its members
        self.units = ([(problem, self.fingerprint)] if not members
                      else [(m, m.fingerprint()) for m in members])
        if self.store is not None:
            self.store.register(self.fingerprint, problem.describe())
            if members:
                for m, fp in self.units:
                    self.store.register(fp, m.describe())
        self.workers_write = workers_write
        self.stop_after = stop_after
        self.progress = progress
        self.computed = 0           # runs computed in this session
        self.served = 0             # runs answered without computing (store, repeats in a batch)
        self.failed = 0
        self.t_start = time.time()

    def key(self, values: dict) -> str:
        return evaluation_key(self.fingerprint, values, self.problem.seed)

    def run_keys(self, values: dict) -> list:
        """The store keys of the runs that one point needs (one, or one per ensemble member)."""
        return [evaluation_key(fp, values, unit.seed) for unit, fp in self.units]

    @property
    def evaluations(self) -> int:
        return self.computed + self.served

    def rate_per_hour(self) -> float:
        dt = time.time() - self.t_start
        return 3600.0 * self.computed / dt if dt > 0 else 0.0

    def evaluate(self, points) -> list:
        points = [dict(p) for p in points]
        run_keys = [self.run_keys(p) for p in points]
        flat = [k for ks in run_keys for k in ks]
        unit_of = {}                                    # run key -> (unit problem, fingerprint, values)
        for p, ks in zip(points, run_keys):
            for k, u in zip(ks, self.units):
                unit_of.setdefault(k, (u[0], u[1], p))
        found = self.store.get_many(flat) if self.store is not None else {}
        out = {}
        for k, rec in found.items():
            score = getattr(unit_of[k][0], "score", None)
            if score is not None:                 # stored runs are scored against this problem's target
                rec.objective = score(rec)
            out[k] = rec
            self._notify(rec)
        todo = {k: unit_of[k] for k in dict.fromkeys(flat) if k not in out}
        if todo:
            self._compute(todo, out)
        self.served += len(flat) - len(todo)      # from the store, or a repeat within the batch
        failed = sum(1 for k in flat if out[k].status != "ok")
        log.info("batch of %d points (%d runs): %d computed, %d from the store or repeated, %d failed; "
                 "%d computed in all", len(points), len(flat), len(todo), len(flat) - len(todo), failed,
                 self.computed)
        if len(self.units) == 1:
            return [out[ks[0]] for ks in run_keys]
        return [self.problem.combine(p, [out[k] for k in ks], self.key(p)) for p, ks in zip(points, run_keys)]

    def _notify(self, rec):
        if self.progress is not None:
            self.progress(rec, self)

    def _compute(self, todo: dict, out: dict):
        budget = None if self.stop_after is None else self.stop_after - self.computed
        if budget is not None and budget <= 0:
            raise Interrupted(f"stopped after {self.computed} computed evaluations (stop_after)")
        wstore = self.store if self.workers_write else None
        futures = {}
        stop = False
        with StopSignals() as sig:
            for k, (unit, fp, p) in todo.items():
                if sig.count:
                    break
                if budget is not None and len(futures) >= budget:
                    stop = True
                    break
                futures[self.executor.submit(run_one, unit, p, k, fp, wstore)] = k
            flush = getattr(self.executor, "flush", None)
            if flush is not None and not sig.count:   # a batching executor: these runs form one batch
                flush()
            pending = set(futures)
            while pending and not sig.count:
                done, pending = cf.wait(pending, timeout=POLL_S, return_when=cf.FIRST_COMPLETED)
                for f in [g for g in futures if g in done]:             # submission order
                    self._collect(f.result(), futures[f], out)
            if sig.count:
                for g in pending:
                    g.cancel()
                running = [g for g in pending if not g.cancelled()]
                while running and sig.count < 2:      # store what the running tasks still deliver;
                    done, rest = cf.wait(running, timeout=POLL_S, return_when=cf.FIRST_COMPLETED)
                    for g in [g for g in futures if g in done]:        # a second Ctrl-C: give up
                        try:
                            self._collect(g.result(), futures[g], out)
                        except Exception:               # noqa: BLE001  (a failed task: not stored)
                            continue
                    running = list(rest)
                raise Interrupted("interrupted (Ctrl-C); finished evaluations are in the store")
        if stop:
            raise Interrupted(f"stopped after {self.computed} computed evaluations")

    def _collect(self, rec, key, out):
        if self.store is not None:
            self.store.put(rec)
        rec.source = "computed"
        out[key] = rec
        self.computed += 1
        self.failed += rec.status != "ok"
        self._notify(rec)
