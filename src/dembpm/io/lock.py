"""One run per results folder.  :class:`FolderLock` holds ``.dembpm.lock`` in the folder — the
owner's pid, host, start time and command — for as long as a run writes there; a second run
into the same folder is refused with one line (exit 2) instead of overwriting the first one's
files.  A lock whose owner no longer runs (killed, machine restarted) is taken over."""
from __future__ import annotations

import json
import os
import socket
import sys
import time

from .._validate import ParameterError

NAME = ".dembpm.lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:                 # someone else's process: it runs
        return True
    except OSError:
        return False
    return True


class FolderLock:
    """Context manager: lock ``folder`` (created if needed) for this process; ``what`` names the
    flag in the refusal.  On release the lock file goes, and the folder too (with the parents it
    created) if this lock created it and nothing was written into it: a run refused after
    locking leaves nothing behind."""

    def __init__(self, folder: str, what: str = "--out"):
        self.folder = folder
        self.what = what
        self.path = os.path.join(folder, NAME)
        self.created = None                  # the folders the lock created (removed again if left empty)
        self.held = False

    def owner(self) -> dict | None:
        """The lock file's record, or None if there is none (or it cannot be read)."""
        try:
            with open(self.path, encoding="utf-8") as fh:
                return json.load(fh)
        except (OSError, ValueError):
            return None

    def acquire(self) -> "FolderLock":
        if not os.path.isdir(self.folder):
            missing = [os.path.abspath(self.folder)]          # the folders this lock creates, deepest first
            while not os.path.exists(os.path.dirname(missing[-1])):
                missing.append(os.path.dirname(missing[-1]))
            os.makedirs(self.folder, exist_ok=True)
            self.created = missing
        me = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
              "command": sys.argv}
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                other = self.owner()
                if other is not None and (other.get("host") != me["host"] or _alive(int(other.get("pid", -1)))):
                    self._cleanup_folder()
                    where = "" if other.get("host") == me["host"] else f" on {other.get('host')}"
                    raise ParameterError(
                        f"{self.what} {self.folder!r} is in use by another dembpm run (pid {other.get('pid')}{where}, "
                        f"since {other.get('started')}): wait for it to finish or give another folder (if that run "
                        f"no longer exists, delete {self.path!r})") from None
                try:                             # its owner is gone: take it over
                    os.unlink(self.path)
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(me, fh)
            self.held = True
            return self
        raise ParameterError(f"{self.what} {self.folder!r}: cannot take the folder's lock {self.path!r}")

    def release(self) -> None:
        if self.held:
            other = self.owner()
            if other is None or other.get("pid") == os.getpid():
                try:
                    os.unlink(self.path)
                except FileNotFoundError:
                    pass
            self.held = False
        self._cleanup_folder()

    def _cleanup_folder(self) -> None:
        for folder in self.created or ():
            try:
                os.rmdir(folder)                 # only if empty
            except OSError:
                break
        self.created = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
