"""The run log of a results folder (``run.log``): what ran, where, with which versions, what the
library logged (warnings included) and how long it took.

The library itself installs no logging handler: every module logs to ``logging.getLogger(__name__)``
under ``dembpm``.  A command that writes a results folder opens a :class:`RunLog`, which collects
the records of the ``dembpm`` logger from INFO up and every warning issued meanwhile (still shown
as usual) and rewrites ``run.log`` atomically whenever :meth:`RunLog.write` is called (at
checkpoints and at the end), so the file is always complete up to its last line.
"""
from __future__ import annotations

import logging
import os
import platform
import shlex
import socket
import sys
import time
import warnings

from .._validate import ParameterError
from .atomic import write_text

FORMAT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"


class RunLog(logging.Handler):
    """Collects log records for ``folder``/run.log; use as a context manager."""

    def __init__(self, folder: str, command: list | None = None, level=logging.INFO, keep_previous=False):
        """``keep_previous``: a resumed run keeps the log of the sessions before it, above its own."""
        super().__init__(level)
        self.path = os.path.join(folder, "run.log")
        self.lines: list[str] = []
        self.previous = ""
        if keep_previous and os.path.exists(self.path):
            with open(self.path, encoding="utf-8") as fh:
                self.previous = fh.read().rstrip("\n") + "\n\n--- resumed ---\n"
        self.setFormatter(logging.Formatter(FORMAT, "%Y-%m-%dT%H:%M:%S"))
        self.t0 = time.perf_counter()
        self.command = list(sys.argv if command is None else command)
        self._logger = logging.getLogger("dembpm")
        self._old_level = logging.NOTSET
        self._old_showwarning = None
        self.written = False                 # run.log written by this run yet

    def emit(self, record):
        self.lines.append(self.format(record))

    def header(self) -> list:
        from .. import __version__
        import numba
        import numpy
        return [f"dembpm {__version__}",
                f"command: {shlex.join(self.command)}",
                f"host: {socket.gethostname()} ({platform.platform()}, {os.cpu_count()} cores)",
                f"python {platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__}",
                f"working directory: {os.getcwd()}", ""]

    def write(self) -> str:
        """Rewrite run.log atomically with everything logged so far."""
        self.written = True
        elapsed = time.perf_counter() - self.t0
        return write_text(self.path, self.previous + "\n".join(self.header() + self.lines
                                                               + ["", f"wall time so far: {elapsed:.1f} s", ""]))

    def _showwarning(self, message, category, filename, lineno, file=None, line=None):
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S")
        self.lines.append(f"{stamp} WARNING {category.__name__}: {message}")
        self._old_showwarning(message, category, filename, lineno, file, line)

    def __enter__(self):
        self._old_level = self._logger.level
        if self._logger.level == logging.NOTSET or self._logger.level > self.level:
            self._logger.setLevel(self.level)
        self._logger.addHandler(self)
        self._old_showwarning = warnings.showwarning
        warnings.showwarning = self._showwarning
        return self

    def __exit__(self, *exc):
        self._logger.removeHandler(self)
        self._logger.setLevel(self._old_level)
        warnings.showwarning = self._old_showwarning
        if exc[0] is not None and issubclass(exc[0], ParameterError) and not self.written:
            return False                     # refused before anything ran: no run.log
        if exc[0] is not None and not issubclass(exc[0], (SystemExit,)):
            self.lines.append(f"stopped by {exc[0].__name__}: {exc[1]}")
        if os.path.isdir(os.path.dirname(self.path) or "."):
            self.write()
        return False
