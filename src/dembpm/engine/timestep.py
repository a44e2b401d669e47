"""Time-step advisor, theory.md (5)–(8): dt = f · min(T_Rayleigh, T_bond, T_Hooke), f = 0.1."""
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
    hooke_s: float = math.inf

    def __str__(self):
        hooke = f", Hooke contact {self.hooke_s:.3e} s" if math.isfinite(self.hooke_s) else ""
        return (f"advised dt = {self.advised_s:.3e} s = {self.factor:g} x min(Rayleigh {self.rayleigh_s:.3e} s, "
                f"bond {self.bond_s:.3e} s{hooke})")


def rayleigh_time(radius, density, youngs_modulus, poisson_ratio) -> float:
    """theory.md (5): min over particles of π R √(ρ/G) / (0.1631 ν + 0.8766), G = E/(2(1+ν)) [s]
    (inf without particles)."""
    r = np.asarray(radius, float)
    if r.size == 0:
        return math.inf
    rho = np.asarray(density, float)
    E = np.asarray(youngs_modulus, float)
    nu = np.asarray(poisson_ratio, float)
    G = E / (2.0 * (1.0 + nu))
    return float(np.min(math.pi * r * np.sqrt(rho / G) / (0.1631 * nu + 0.8766)))


def bond_time(m_min, E, G, area, L0) -> float:
    """theory.md (6): min over bonds of 2 √(m_min / K_max), K_max = max(E A/L0, G A/L0) [s]."""
    if np.size(m_min) == 0:
        return math.inf
    K = np.maximum(np.asarray(E) * area / L0, np.asarray(G) * area / L0)
    return float(np.min(2.0 * np.sqrt(np.asarray(m_min) / K)))


def hooke_time(m_star, kn) -> float:
    """theory.md (7): min over linear contact pairs of 2 √(m*/k_n) [s], the leapfrog stability
    limit of the contact spring (the same form as the bond time (6))."""
    if np.size(m_star) == 0:
        return math.inf
    return float(np.min(2.0 * np.sqrt(np.asarray(m_star, float) / np.asarray(kn, float))))


def advise(radius, density, youngs_modulus, poisson_ratio, bond_m_min=(), bond_E=(), bond_G=(),
           bond_area=(), bond_L0=(), hooke_m_star=(), hooke_kn=(), factor=0.1) -> TimeStepAdvice:
    """theory.md (8).  Particles: those in Hertz–Mindlin pairs; bonds; Hooke pairs (reduced mass of
    their lightest particles [kg], normal stiffness [N/m])."""
    tr = rayleigh_time(radius, density, youngs_modulus, poisson_ratio)
    tb = bond_time(np.asarray(bond_m_min, float), np.asarray(bond_E, float), np.asarray(bond_G, float),
                   np.asarray(bond_area, float), np.asarray(bond_L0, float))
    th = hooke_time(hooke_m_star, hooke_kn)
    return TimeStepAdvice(tr, tb, factor * min(tr, tb, th), factor, th)
