"""Time-step advisor, theory.md (5)–(8): dt = f · min(contact times, bond time), f = 0.1, each
contact model contributing its own rule (``ContactModel.critical_time``: the Rayleigh time (5)
of its particles for Hertz–Mindlin, the spring limit (7) for Hooke) over its contacts that can
occur."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the label of the particles' own Rayleigh time, advised when nothing can touch and nothing is bonded
PARTICLES = "particles (Rayleigh)"


class TimeStepWarning(UserWarning):
    """The chosen time step exceeds the advised one."""


@dataclass(frozen=True)
class TimeStepAdvice:
    """``contact_s``: ((contact model, its smallest critical time [s] over the contacts of that
    model that can occur), …); ``bond_s``: the bond time [s] (inf without bonds); ``advised_s``
    = ``factor`` × the smallest of them all."""
    contact_s: tuple
    bond_s: float
    advised_s: float
    factor: float = 0.1

    def contact(self, model: str) -> float:
        """The critical time [s] of the contacts of ``model`` (inf if none can occur)."""
        return dict(self.contact_s).get(model, math.inf)

    @property
    def rayleigh_s(self) -> float:
        """The Rayleigh time [s] of the particles in Hertz–Mindlin contacts (or of all particles
        when nothing can touch); inf if there are none."""
        return min(self.contact("hertz-mindlin"), self.contact(PARTICLES))

    @property
    def hooke_s(self) -> float:
        """The spring time [s] of the Hooke contacts (inf if none can occur)."""
        return self.contact("hooke")

    def __str__(self):
        parts = [f"{name} {t:.3e} s" for name, t in self.contact_s] + [f"bond {self.bond_s:.3e} s"]
        return f"advised dt = {self.advised_s:.3e} s = {self.factor:g} x min({', '.join(parts)})"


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


def advise(contact_s: dict, bond_m_min=(), bond_E=(), bond_G=(), bond_area=(), bond_L0=(),
           factor=0.1) -> TimeStepAdvice:
    """theory.md (8) from each contact model's critical time [s] and the bonds (mass of their
    lighter particle [kg], E_b, G_b [Pa], area [m²], L0 [m])."""
    tb = bond_time(np.asarray(bond_m_min, float), np.asarray(bond_E, float), np.asarray(bond_G, float),
                   np.asarray(bond_area, float), np.asarray(bond_L0, float))
    times = tuple(sorted((str(k), float(v)) for k, v in contact_s.items()))
    return TimeStepAdvice(times, tb, factor * min([tb] + [t for _, t in times]), factor)
