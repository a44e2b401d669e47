"""dembpm: discrete element method with bonded particles, for the breakage of agglomerates."""
import os as _os
import sys as _sys


def _interrupted_hook(kind, value, tb, _previous=_sys.excepthook):
    """The ``dembpm`` command's hook for an exception that nothing caught: a Ctrl-C while Python
    is still importing the package (before the command's own handler is in place, ~1 s) is one
    line, as it is later, not a traceback; anything else goes to the previous hook."""
    if issubclass(kind, KeyboardInterrupt):
        print("dembpm: interrupted", file=_sys.stderr)
        return
    _previous(kind, value, tb)


if _sys.argv and _os.path.basename(_sys.argv[0]) == "dembpm":     # the console script, not a library user
    _sys.excepthook = _interrupted_hook

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

from . import _jit  # noqa: E402,F401  (configures Numba before any kernel is defined)
from .errors import Interrupted, ParameterError  # noqa: E402

try:
    __version__ = version("dembpm")          # one source: pyproject.toml
except PackageNotFoundError:                 # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["Interrupted", "ParameterError", "__version__"]
