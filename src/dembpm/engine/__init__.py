"""Engine: state, neighbour search, the compiled step loop and its Python API."""
from .materials import BondModel, Material, MaterialTable, PairProperties
from .simulation import Bonds, Output, Particles, Simulation, SimulationError
from .timestep import TimeStepAdvice, TimeStepWarning, advise
from .walls import CylinderWall, PlaneWall, VelocitySchedule

__all__ = ["BondModel", "Bonds", "CylinderWall", "Material", "MaterialTable", "Output", "PairProperties",
           "Particles", "PlaneWall", "Simulation", "SimulationError", "TimeStepAdvice", "TimeStepWarning",
           "VelocitySchedule", "advise"]
