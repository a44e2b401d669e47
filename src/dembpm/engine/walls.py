"""Rigid walls with prescribed velocity schedules, theory.md (24)–(26)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as V
from ..layout import CYLINDER, PLANE


@dataclass(frozen=True)
class VelocitySchedule:
    """Piecewise-linear velocity v(t) [m/s] through knots (times [s], velocities [m/s]); held
    constant before the first and after the last knot.  One knot = constant velocity."""
    times: tuple
    velocities: tuple

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float).reshape(-1)
        v = np.asarray(self.velocities, dtype=float).reshape(-1, 3) if len(self.times) else np.zeros((0, 3))
        if t.size == 0 or v.shape[0] != t.size:
            raise V.ParameterError("VelocitySchedule needs as many velocities (m/s, 3 each) as times (s), "
                                   f"at least one; got {t.size} times and {v.shape[0]} velocities")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise V.ParameterError("VelocitySchedule times (s) and velocities (m/s) must be finite")
        if np.any(np.diff(t) <= 0):
            raise V.ParameterError(f"VelocitySchedule.times (s) must increase strictly, got {t.tolist()}")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "velocities", tuple(tuple(r) for r in v.tolist()))

    @classmethod
    def constant(cls, velocity=(0.0, 0.0, 0.0)) -> "VelocitySchedule":
        return cls((0.0,), (V.vector("velocity", velocity, "m/s"),))

    def at(self, t: float) -> np.ndarray:
        """Velocity [m/s] at time t [s] (same rule as the compiled code)."""
        tt = np.asarray(self.times)
        vv = np.asarray(self.velocities)
        return np.array([np.interp(t, tt, vv[:, k]) for k in range(3)])


def _unit(name: str, value) -> tuple:
    v = np.asarray(V.vector(name, value, "-"))
    norm = np.linalg.norm(v)
    if norm == 0:
        raise V.ParameterError(f"{name} must be a non-zero vector")
    return tuple((v / norm).tolist())


def _schedule(velocity) -> VelocitySchedule:
    if isinstance(velocity, VelocitySchedule):
        return velocity
    return VelocitySchedule.constant(velocity)


@dataclass(frozen=True)
class PlaneWall:
    """Infinite plane through ``point`` [m] with ``normal`` pointing to the particles' side."""
    point: tuple
    normal: tuple
    material: object = 0
    velocity: object = (0.0, 0.0, 0.0)
    name: str = "plane"

    def __post_init__(self):
        object.__setattr__(self, "point", V.vector(f"{self.name}.point", self.point, "m"))
        object.__setattr__(self, "normal", _unit(f"{self.name}.normal", self.normal))
        object.__setattr__(self, "velocity", _schedule(self.velocity))

    kind = PLANE
    radius = 0.0
    axis = property(lambda self: self.normal)


@dataclass(frozen=True)
class CylinderWall:
    """Inner surface of a cylinder: axis through ``point`` [m] along ``axis``, ``radius`` [m];
    particles are inside."""
    point: tuple
    axis: tuple
    radius: float
    material: object = 0
    velocity: object = (0.0, 0.0, 0.0)
    name: str = "cylinder"

    def __post_init__(self):
        object.__setattr__(self, "point", V.vector(f"{self.name}.point", self.point, "m"))
        object.__setattr__(self, "axis", _unit(f"{self.name}.axis", self.axis))
        object.__setattr__(self, "radius", V.number(f"{self.name}.radius", self.radius, "m", 0.0,
                                                    math.inf, lo_open=True, hi_open=True))
        object.__setattr__(self, "velocity", _schedule(self.velocity))

    kind = CYLINDER
