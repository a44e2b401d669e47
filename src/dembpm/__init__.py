"""dembpm: discrete element method with bonded particles, for the breakage of agglomerates."""
from . import _jit  # noqa: F401  (configures Numba before any kernel is defined)
from ._validate import ParameterError

__version__ = "0.1.0"

__all__ = ["ParameterError", "__version__"]
