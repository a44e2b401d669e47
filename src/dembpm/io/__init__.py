"""Input/output: atomic file writing (config, HDF5 and VTK writers: issue 4)."""
from .atomic import atomic_write

__all__ = ["atomic_write"]
