"""Input/output: atomic file writing, checkpoints, HDF5, ParaView (VTK), LAMMPS and MUSEN formats, JSON text, run logs."""
from .atomic import atomic_write

__all__ = ["atomic_write"]
