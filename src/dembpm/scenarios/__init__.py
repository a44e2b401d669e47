"""Test scenarios (single- and multi-particle compression) and the analysis of their results."""
from .analysis import crushing_point, energy_absorbed, initial_stiffness, threshold_normalise
from .result import Result
from .spt import SPT
from .mpt import MPT

__all__ = ["MPT", "SPT", "Result", "crushing_point", "energy_absorbed", "initial_stiffness", "threshold_normalise"]
