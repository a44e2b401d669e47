"""Stopping at a consistent point: while a run or a batch of evaluations is under way, Ctrl-C
(SIGINT) and SIGTERM (kill, a batch scheduler) only count, and the code that owns the work looks
at the count where it can stop cleanly (the runner at chunk ends, the evaluator between its
steps).  A KeyboardInterrupt raised wherever the main thread happens to be could land inside a
library's bookkeeping — inside ``concurrent.futures`` it could leave a future's lock held, and
the wait for the running tasks then hung for ever.

The counting handlers replace whatever was there, an ignored SIGINT included (a job started in
the background of a script), and the previous handlers are restored at the end.  Counters nest:
a signal that arrives while an inner one is installed (a run inside an evaluator's batch, in one
process) counts in every enclosing one too, so the batch stops after that run instead of going
on with the rest.  Outside the main thread Python allows no handler: nothing is installed and
the count stays 0.
"""
from __future__ import annotations

import signal

__all__ = ["StopSignals"]


class StopSignals:
    """Count SIGINT and SIGTERM between :meth:`start` and :meth:`end` (or in a ``with`` block):
    ``count`` is how many arrived."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.count = 0
        self._old = {}

    def _count(self, signum, frame):
        self.count += 1
        outer = self._old.get(signum)
        if isinstance(getattr(outer, "__self__", None), StopSignals):     # an enclosing counter
            outer(signum, frame)

    def start(self) -> "StopSignals":
        try:
            for sig in self.SIGNALS:
                self._old[sig] = signal.signal(sig, self._count)
        except ValueError:           # not in the main thread: no handler, Ctrl-C behaves as usual
            pass
        return self

    def end(self) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old = {}

    def __enter__(self) -> "StopSignals":
        return self.start()

    def __exit__(self, *exc) -> bool:
        self.end()
        return False
