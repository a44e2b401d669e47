"""Time-step advisor (physics.md, integration): dt = 0.1 · min(T_Rayleigh, T_bond)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class TimeStepWarning(UserWarning):
    """The chosen time step exceeds the advised one."""


@dataclass(frozen=True)
class TimeStepAdvice:
    rayleigh_s: float
    bond_s: float
    advised_s: float
    factor: float = 0.1

    def __str__(self):
        return (f"advised dt = {self.advised_s:.3e} s = {self.factor:g} x min(Rayleigh {self.rayleigh_s:.3e} s, "
                f"bond {self.bond_s:.3e} s)")


def rayleigh_time(radius, density, youngs_modulus, poisson_ratio) -> float:
    """min over particles of π R √(ρ/G) / (0.1631 ν + 0.8766), G = E/(2(1+ν)) [s]."""
    r = np.asarray(radius, float)
    rho = np.asarray(density, float)
    E = np.asarray(youngs_modulus, float)
    nu = np.asarray(poisson_ratio, float)
    G = E / (2.0 * (1.0 + nu))
    return float(np.min(math.pi * r * np.sqrt(rho / G) / (0.1631 * nu + 0.8766)))


def bond_time(m_min, E, G, area, L0) -> float:
    """min over bonds of 2 √(m_min / K_max), K_max = max(E A/L0, G A/L0) [s]."""
    if np.size(m_min) == 0:
        return math.inf
    K = np.maximum(np.asarray(E) * area / L0, np.asarray(G) * area / L0)
    return float(np.min(2.0 * np.sqrt(np.asarray(m_min) / K)))


def advise(radius, density, youngs_modulus, poisson_ratio, bond_m_min=(), bond_E=(), bond_G=(),
           bond_area=(), bond_L0=(), factor=0.1) -> TimeStepAdvice:
    tr = rayleigh_time(radius, density, youngs_modulus, poisson_ratio)
    tb = bond_time(np.asarray(bond_m_min, float), np.asarray(bond_E, float), np.asarray(bond_G, float),
                   np.asarray(bond_area, float), np.asarray(bond_L0, float))
    return TimeStepAdvice(tr, tb, factor * min(tr, tb), factor)
