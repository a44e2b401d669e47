"""dembpm: discrete element method with bonded particles, for the breakage of agglomerates."""
from importlib.metadata import PackageNotFoundError, version

from . import _jit  # noqa: F401  (configures Numba before any kernel is defined)
from .errors import Interrupted, ParameterError

try:
    __version__ = version("dembpm")          # one source: pyproject.toml
except PackageNotFoundError:                 # running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["Interrupted", "ParameterError", "__version__"]
