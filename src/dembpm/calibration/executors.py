"""Where evaluations run: any ``concurrent.futures``-style executor.

* :func:`local_executor` — a process pool on this machine, one worker per core by default
  ("spawn" start method: workers do not inherit the parent's OpenMP/Numba threads); the workers
  exit when their parent is gone, ``kill -9`` included;
* :func:`dask_executor` — a Dask distributed cluster given its scheduler address
  (``tcp://host:8786``) or a ``distributed.Client``;
* :class:`SerialExecutor` — in this process, one after the other (debugging, tests).

:func:`executor` picks one from ``workers`` / ``scheduler`` and closes it afterwards.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os

from .._validate import ParameterError
from .runs import EVALUATION_ERRORS, make_record, run_one


class SerialExecutor(cf.Executor):
    """Runs each task at submission, in this process."""

    def submit(self, fn, /, *args, **kwargs):
        f = cf.Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:       # noqa: BLE001  (delivered through the future)
            f.set_exception(e)
        return f


#: seconds between a worker's checks that its parent is alive
PARENT_POLL_S = 0.5


def _watch_parent(parent_pid: int) -> None:
    """Worker initializer: exit this worker as soon as the process that started it is gone
    (``kill -9`` included: the worker is then re-parented and ``getppid`` changes), so that no
    orphaned worker finishes an evaluation that a rerun computes again."""
    import threading
    import time

    def watch():
        while True:
            if os.getppid() != parent_pid:
                os._exit(3)
            time.sleep(PARENT_POLL_S)
    threading.Thread(target=watch, name="dembpm-parent-watch", daemon=True).start()


class _LocalPool(cf.ProcessPoolExecutor):
    """A process pool whose workers never see Ctrl-C: a SIGINT to the whole process group (a
    terminal's Ctrl-C) is this process's to act on (it stops the evaluator, which cancels what is
    pending), not the workers' — one arriving while a worker starts would print multiprocessing's
    tracebacks.  Workers are started inside :meth:`submit` (the spawn context starts them on
    demand), with SIGINT blocked in this thread: a started worker inherits the blocked signal for
    its lifetime, and a Ctrl-C meant for this process stays pending until the submit returns —
    delayed by the start, never lost."""

    def submit(self, fn, /, *args, **kwargs):
        import signal
        import threading
        if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
            return super().submit(fn, *args, **kwargs)
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return super().submit(fn, *args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


def local_executor(workers: int | None = None) -> cf.ProcessPoolExecutor:
    """A process pool whose workers die with this process (:func:`_watch_parent`) and leave
    Ctrl-C to it (:class:`_LocalPool`)."""
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"workers = {workers!r} must be an integer ≥ 1 (processes)")
    return _LocalPool(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                      initializer=_watch_parent, initargs=(os.getpid(),))


class DaskExecutor(cf.Executor):
    """A ``concurrent.futures`` executor on a Dask distributed cluster.  Tasks are submitted
    with ``pure=False`` (every submission runs); results come back as ordinary futures."""

    def __init__(self, scheduler):
        try:
            from distributed import Client
        except ImportError:
            raise ParameterError("a Dask scheduler was given but 'distributed' is not installed: "
                                 "pip install 'dembpm[dask]'") from None
        if isinstance(scheduler, Client):
            self.client, self._own = scheduler, False
        else:
            if not isinstance(scheduler, str) or not scheduler:
                raise ParameterError(f"scheduler = {scheduler!r} must be an address such as tcp://host:8786")
            try:
                self.client, self._own = Client(scheduler, timeout="30s"), True
            except OSError as e:
                raise ParameterError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
        self._exec = self.client.get_executor(pure=False)

    @property
    def workers(self) -> int:
        return sum(w.get("nthreads", 1) for w in self.client.scheduler_info()["workers"].values())

    def submit(self, fn, /, *args, **kwargs):
        return self._exec.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._exec.shutdown(wait=wait)
        if self._own:
            self.client.close()


def dask_executor(scheduler) -> DaskExecutor:
    return DaskExecutor(scheduler)


@contextlib.contextmanager
def executor(workers: int | None = None, scheduler=None, backend: str = "cpu"):
    """Local processes (``workers``; 0 = serial in this process) or a Dask cluster; with
    ``backend="cuda"``: the batches of SPTs on this machine's GPU; with ``"cpu-batch"``: the SPTs
    of one granule as lanes of one vectorised step loop on one core (:class:`BatchExecutor`)."""
    if backend != "cpu":
        if workers is not None or scheduler is not None:
            where = "this machine's GPU" if backend == "cuda" else "one core of this machine"
            raise ParameterError(f"--backend {backend} runs the evaluations as batches on {where}: "
                                 "give no --workers or --scheduler with it")
        ex = BatchExecutor(backend)
    elif scheduler is not None:
        ex = dask_executor(scheduler)
    elif workers == 0:
        ex = SerialExecutor()
    else:
        ex = local_executor(workers)
    try:
        yield ex
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


class BatchExecutor(cf.Executor):
    """Runs the SPT evaluations submitted between two :meth:`flush` calls together, as one batch
    (:func:`dembpm.scenarios.batch.run_spts`): on the CUDA backend, a whole swarm iteration or
    ensemble in one set of kernel launches per step.  The :class:`Evaluator` flushes after each
    round of submissions.  A task that is not the evaluation of an SPT problem (one with
    ``scenario`` and ``outcome``) runs at submission.  On ``"cpu-batch"`` a member that goes
    unstable gets its own failed record while the others run on; on the GPU, if the batch fails,
    its members run again one by one, so each gets its own record."""

    def __init__(self, backend: str = "cuda"):
        from ..engine.batch import check_batch_backend, member_backend
        self.backend = check_batch_backend(backend)
        self._member_backend = member_backend(self.backend)
        self._queue = []

    def submit(self, fn, /, *args, **kwargs):
        if fn is run_one and not kwargs and hasattr(args[0], "scenario") and hasattr(args[0], "outcome"):
            f = cf.Future()
            self._queue.append((f, args))
            return f
        return SerialExecutor().submit(fn, *args, **kwargs)

    def flush(self) -> None:
        """Run the queued evaluations as one batch and deliver their records."""
        import time

        from ..engine.simulation import SimulationError
        from ..scenarios.batch import run_spts
        queue, self._queue = self._queue, []
        if not queue:
            return
        t0 = time.perf_counter()
        try:
            scenarios = [problem.scenario(values) for _, (problem, values, *_) in queue]
            for scen in scenarios:
                scen.backend = self._member_backend
            if self.backend == "cpu-batch":
                results = run_spts(scenarios, backend=self.backend, keep_going=True)
            else:
                results = run_spts(scenarios, backend=self.backend)
        except (SimulationError, *EVALUATION_ERRORS):
            for f, (problem, values, key, fp, store) in queue:     # one by one: each its own record
                t1 = time.perf_counter()
                try:
                    scen = problem.scenario(values)
                    scen.backend = self._member_backend
                    out, err = problem.outcome(values, scen.run()), None
                except (SimulationError, *EVALUATION_ERRORS) as e:
                    out, err = None, e
                f.set_result(make_record(problem, values, key, fp, store, out, err, time.perf_counter() - t1))
            return
        wall = (time.perf_counter() - t0) / len(queue)
        for (f, (problem, values, key, fp, store)), r in zip(queue, results):
            if isinstance(r, SimulationError):          # this member failed; the others ran on
                out, err = None, r
            else:
                try:
                    out, err = problem.outcome(values, r), None
                except EVALUATION_ERRORS as e:
                    out, err = None, e
            f.set_result(make_record(problem, values, key, fp, store, out, err, wall))

    def shutdown(self, wait=True, *, cancel_futures=False):
        if cancel_futures:
            for f, _ in self._queue:
                f.cancel()
            self._queue = []
        else:
            self.flush()
