"""Evaluation store and evaluator: round trip, repeated points served, concurrent writers,
resume without recomputation, process pool and Dask executors give the serial results."""
import concurrent.futures as cf
import math
import multiprocessing
import os
import signal
import sqlite3
import time

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.calibration import testfunctions as tf
from dembpm.calibration.bayes import BayesOptions
from dembpm.calibration.calibrate import calibrate
from dembpm.calibration.evaluator import Evaluator
from dembpm.errors import Interrupted
from dembpm.calibration.executors import SerialExecutor, executor, local_executor
from dembpm.calibration.problem import FunctionProblem
from dembpm.calibration.pso import PSOOptions
from dembpm.calibration.store import Record, Store, evaluation_key


def rec(key, J=1.0, **kw):
    return Record(key=key, problem="p", params={"a": 1.5}, seed=0, objective=J, **kw)


def test_round_trip_and_special_objectives(tmp_path):
    s = Store(tmp_path / "e.sqlite")
    assert s.put(rec("k1", 2.5, summary={"crushing_force_N": 3.0}, curve={"force_N": [0.0, 1.0]}))
    assert not s.put(rec("k1", 9.0))                     # a key keeps its first row
    s.put(rec("k2", math.inf, status="failed", error="SimulationError: overlap"))
    s.put(rec("k3", math.nan))
    r1, r2, r3 = s.get("k1"), s.get("k2"), s.get("k3")
    assert r1.objective == 2.5 and r1.summary == {"crushing_force_N": 3.0} and r1.curve["force_N"] == [0.0, 1.0]
    assert r1.source == "store" and r1.params == {"a": 1.5}
    assert r2.objective == math.inf and r2.status == "failed" and "overlap" in r2.error
    assert math.isnan(r3.objective)
    assert s.count() == 3 and s.integrity() == "ok"


def test_key_depends_on_exact_bits_problem_and_seed():
    k = evaluation_key("p", {"a": 0.1, "b": 2.0}, 0)
    assert k == evaluation_key("p", {"b": 2.0, "a": 0.1}, 0)
    assert k != evaluation_key("p", {"a": np.nextafter(0.1, 1), "b": 2.0}, 0)
    assert k != evaluation_key("q", {"a": 0.1, "b": 2.0}, 0)
    assert k != evaluation_key("p", {"a": 0.1, "b": 2.0}, 1)


def test_not_a_store(tmp_path):
    p = tmp_path / "x.sqlite"
    p.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(ParameterError, match="not a dembpm evaluation store"):
        Store(p)


def _writer(path, w, n):
    s = Store(path)
    for k in range(n):
        s.put(Record(key=f"w{w}-{k}", problem="p", params={"k": k}, seed=w, objective=float(k),
                     curve={"force_N": list(np.linspace(0, 1, 200))}))


def test_concurrent_writers_do_not_corrupt(tmp_path):
    path = str(tmp_path / "c.sqlite")
    Store(path)
    ctx = multiprocessing.get_context("spawn")
    ps = [ctx.Process(target=_writer, args=(path, w, 60)) for w in range(4)]
    for p in ps:
        p.start()
    for p in ps:
        p.join(120)
        assert p.exitcode == 0
    s = Store(path)
    assert s.count() == 240 and s.integrity() == "ok"
    assert sorted(r.objective for r in s.records() if r.seed == 2) == [float(k) for k in range(60)]


class Counting(FunctionProblem):
    """Counts the evaluations it computes (in this process)."""
    calls = 0

    def evaluate(self, values):
        Counting.calls += 1
        return super().evaluate(values)


def test_repeated_points_are_served_and_batches_deduplicated(tmp_path):
    Counting.calls = 0
    pr = Counting(tf.sphere, tf.space("sphere", 2))
    ev = Evaluator(pr, None, tmp_path / "s.sqlite")
    pts = [{"x0": 1.0, "x1": 2.0}, {"x0": 3.0, "x1": 0.0}, {"x0": 1.0, "x1": 2.0}]
    a = ev.evaluate(pts)
    assert [r.objective for r in a] == [5.0, 9.0, 5.0] and Counting.calls == 2
    assert ev.computed == 2 and ev.served == 1
    ev2 = Evaluator(pr, None, tmp_path / "s.sqlite")                 # a new session, same store
    b = ev2.evaluate(pts[::-1])
    assert [r.objective for r in b] == [5.0, 9.0, 5.0] and Counting.calls == 2
    assert ev2.computed == 0 and ev2.served == 3 and all(r.source == "store" for r in b)
    # another problem (other space) does not see these points
    other = Counting(tf.rastrigin, tf.space("sphere", 2))
    Evaluator(other, None, tmp_path / "s.sqlite").evaluate(pts[:1])
    assert Counting.calls == 3


PSO = PSOOptions(swarm_size=12, max_iterations=15)


def _calibration(store, stop_after=None, ex=None, opts=PSO):
    pr = FunctionProblem(tf.rastrigin, tf.space("rastrigin", 3))
    ev = Evaluator(pr, ex, store, stop_after=stop_after)
    return calibrate(ev, opts, seed=7), ev


@pytest.mark.parametrize("opts,k", [(PSO, 57),                                          # inside an iteration
                                    (BayesOptions(batch_size=4, max_evaluations=40), 23)])   # inside a round
def test_resume_gives_the_uninterrupted_result_without_recomputing(tmp_path, opts, k):
    """Ctrl-C (here: stop_after) and the same command again: the PSO and "bayes" replay their
    seeded sequence of points from the store and compute nothing twice (the interval checks
    included)."""
    full, ev_full = _calibration(tmp_path / "full.sqlite", opts=opts)
    total = ev_full.computed
    with pytest.raises(Interrupted):
        _calibration(tmp_path / "part.sqlite", stop_after=k, opts=opts)
    assert Store(tmp_path / "part.sqlite").count() == k
    res, ev = _calibration(tmp_path / "part.sqlite", opts=opts)
    assert ev.computed == total - k and ev.served >= k
    assert res.best == full.best and res.objective == full.objective and res.iterations == full.iterations
    assert Store(tmp_path / "part.sqlite").count() == total


def test_process_pool_matches_serial_and_workers_write(tmp_path):
    serial, _ = _calibration(tmp_path / "a.sqlite", ex=SerialExecutor())
    with local_executor(2) as ex:
        pooled, ev = _calibration(tmp_path / "b.sqlite", ex=ex)
    assert pooled.best == serial.best and pooled.objective == serial.objective
    workers = {r.worker for r in Store(tmp_path / "b.sqlite").records()}
    assert len(workers) >= 1 and all(":" in w for w in workers)
    with pytest.raises(ParameterError, match="workers"):
        local_executor(0)


def test_dask_local_cluster_matches_serial(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial, _ = _calibration(tmp_path / "a.sqlite")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with executor(scheduler=cl.scheduler_address) as ex:
            assert ex.workers == 2
            pr = FunctionProblem(tf.rastrigin, tf.space("rastrigin", 3))
            ev = Evaluator(pr, ex, tmp_path / "d.sqlite", workers_write=False)
            res = calibrate(ev, PSOOptions(swarm_size=12, max_iterations=15), seed=7)
    assert res.best == serial.best and res.objective == serial.objective
    assert Store(tmp_path / "d.sqlite").count() == ev.computed
    hosts = {r.worker.split(":")[1] for r in Store(tmp_path / "d.sqlite").records()}
    assert len(hosts) >= 1


def test_sqlite_file_is_a_plain_database(tmp_path):
    Evaluator(FunctionProblem(tf.sphere, tf.space("sphere", 2)), None, tmp_path / "p.sqlite").evaluate(
        [{"x0": 0.5, "x1": 0.5}])
    con = sqlite3.connect(tmp_path / "p.sqlite")
    (n,) = con.execute("SELECT COUNT(*) FROM evaluations WHERE status='ok'").fetchone()
    assert n == 1


STARTED = []        # the points _slow_sphere began on (list.append is atomic across threads)


def _slow_sphere(values):
    STARTED.append(values)
    time.sleep(0.2)
    return tf.sphere(values)


@pytest.mark.parametrize("second", [False, True])
def test_a_ctrl_c_while_a_batch_runs_stops_cleanly_and_keeps_what_finished(tmp_path, second):
    """Ctrl-C (here sent by the progress callback as the first record arrives: a known moment)
    only counts while a batch runs: the pending tasks are cancelled, the running ones are
    waited for and stored (with a second Ctrl-C: not waited for), and Interrupted is raised.
    No KeyboardInterrupt is raised inside the executor's bookkeeping (that could leave a
    future's lock held and hang the wait), and the previous SIGINT handler is back afterwards."""
    pr = FunctionProblem(_slow_sphere, tf.space("sphere", 2))
    points = [{"x0": 0.1 * k, "x1": -0.1 * k} for k in range(1, 13)]

    returned = []

    def progress(rec, ev):
        if ev.computed == 1 or (second and ev.computed == 2):    # (signals sent at once would merge)
            os.kill(os.getpid(), signal.SIGINT)
            returned.append(ev.computed)       # the signal did not raise here, in the middle of things

    # a known handler before (a pytest-xdist worker starts with SIGINT ignored), to check that it
    # is put back
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        STARTED.clear()
        with cf.ThreadPoolExecutor(2) as ex:
            ev = Evaluator(pr, ex, tmp_path / "s.sqlite", workers_write=False, progress=progress)
            t0 = time.perf_counter()
            with pytest.raises(Interrupted, match="Ctrl-C"):
                ev.evaluate(points)
            assert time.perf_counter() - t0 < 5.0
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler     # restored
    finally:
        signal.signal(signal.SIGINT, before)
    assert returned == ([1, 2] if second else [1])
    kept = Store(tmp_path / "s.sqlite").count()
    assert kept == ev.computed and 2 <= kept < len(points)      # the pending ones were cancelled
    if second:
        assert kept < len(STARTED)          # a task still running was not waited for
    else:
        assert kept == len(STARTED)         # every task that had started was waited for and stored


def _run_that_is_interrupted(values):
    """A stand-in for an SPT in this process: its own stop counter (as the runner's) catches a
    Ctrl-C that arrives while point x = 1 runs, and it stops as the runner does."""
    from dembpm._signals import StopSignals
    with StopSignals() as stop:
        if values["x"] == 1.0:
            os.kill(os.getpid(), signal.SIGINT)
        if stop.count:
            raise Interrupted("stopped inside the run")
    return values["x"]


def test_ctrl_c_inside_a_serial_run_stops_the_batch_after_that_run(tmp_path):
    """In one process (workers = 0) a Ctrl-C lands inside a run, whose counter catches it: the
    evaluator stops after that run, with what finished stored, instead of computing the rest of
    its batch (a calibration's initial design is 20 points × K runs)."""
    from dembpm.calibration.space import Parameter, ParameterSpace
    prob = FunctionProblem(_run_that_is_interrupted, ParameterSpace([Parameter("x", "x", 0.0, 10.0)]))
    ev = Evaluator(prob, SerialExecutor(), str(tmp_path / "s.sqlite"))
    with pytest.raises(Interrupted, match="Ctrl-C"):
        ev.evaluate([{"x": float(k)} for k in range(6)])
    assert ev.computed == 1 and Store(str(tmp_path / "s.sqlite")).count() == 1       # x = 0 only
