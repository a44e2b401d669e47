"""Atomic file output: a crash leaves either the old file or the complete new one, never a
half-written file.  Only regular files are written: a device node, a pipe or a folder at the
target is refused (not replaced), a symbolic link is followed (its target file is replaced, the
link stays), and a new file gets the permissions the umask gives (an existing one keeps its
own)."""
from __future__ import annotations

import os
import stat
import tempfile
from typing import Callable

from .._validate import ParameterError, not_a_regular_file, shown

def target_of(path: str) -> str:
    """The file that writing ``path`` replaces: ``path``, or the file a symbolic link there
    points to.  ParameterError if that exists and is not a regular file."""
    what = not_a_regular_file(path)
    if what is not None:
        raise ParameterError(f"{shown(path)} is {what}, not a regular file: dembpm writes its output only into "
                             "regular files (give a file path)")
    return os.path.realpath(path)


def _mode_for(target: str) -> int:
    try:
        return stat.S_IMODE(os.stat(target).st_mode)       # an existing file keeps its permissions
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def atomic_write(path: str, write: Callable[[str], object]) -> str:
    """Call ``write(tmp_path)`` on a temporary file next to the target (:func:`target_of`), then
    rename it onto the target.  The temporary file keeps ``path``'s extension (some writers
    choose the format by it); an OSError while writing (a full disk) names ``path`` and leaves
    the target as it was.  Returns ``path``."""
    target = target_of(path)
    folder = os.path.dirname(target) or "."
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=os.path.splitext(path)[1])
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, _mode_for(target))
        os.replace(tmp, target)
    except OSError as e:                  # (a full disk): the error names the target, not the temporary file
        if e.filename in (None, tmp):
            raise OSError(e.errno, e.strerror or str(e), path) from e
        raise
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_text(path: str, text: str) -> str:
    """Write ``text`` (UTF-8) to ``path`` atomically. Returns the path."""
    def write(tmp):
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
    return atomic_write(path, write)


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (figures are only written to files)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_png(fig, path: str, dpi: int = 120) -> str:
    """Save ``fig`` as PNG to ``path`` atomically and close it. Returns the path."""
    try:
        return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    finally:
        pyplot().close(fig)
