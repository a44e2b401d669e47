"""Typed, frozen parameter objects (SI units) and the tables the kernels read.

* :class:`Material`: a particle or wall material (density, Young's modulus, Poisson's ratio).
* :class:`PairProperties`: restitution, sliding and rolling friction of a material pair.
* :class:`BondModel`: a bond type — its law (elastic, elasto-plastic, micro-cracking) and
  parameters; ``G_b = E_b / (2 (1 + ν))``.
* :class:`MaterialTable`: materials by id plus pair properties; builds the per-pair table of
  E*, G*, β, μ_s, μ_r used by the contact kernel.

Every field is validated on construction; compiled code never sees invalid input.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as V
from ..physics import bond as _bond
from ..physics.contact import damping_beta, effective_moduli

LAWS = {"elastic": _bond.ELASTIC, "elasto-plastic": _bond.ELASTO_PLASTIC,
        "micro-cracking": _bond.MICRO_CRACKING}


@dataclass(frozen=True)
class Material:
    """A particle or wall material. density [kg/m³] (before mass scaling), youngs_modulus [Pa],
    poisson_ratio [-]."""
    name: str
    density: float
    youngs_modulus: float
    poisson_ratio: float

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise V.ParameterError(f"Material.name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "density", V.number(f"Material[{self.name}].density", self.density,
                                                     "kg/m^3", 0.0, math.inf, lo_open=True, hi_open=True))
        object.__setattr__(self, "youngs_modulus", V.number(
            f"Material[{self.name}].youngs_modulus", self.youngs_modulus, "Pa", 0.0, math.inf,
            lo_open=True, hi_open=True))
        object.__setattr__(self, "poisson_ratio", V.number(
            f"Material[{self.name}].poisson_ratio", self.poisson_ratio, "-", -1.0, 0.5,
            lo_open=True, hi_open=True))

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + ν)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def replace(self, **changes) -> "Material":
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class PairProperties:
    """Contact properties of a material pair: restitution [-] in (0, 1], sliding and rolling
    friction coefficients [-] ≥ 0."""
    restitution: float = 0.5
    sliding_friction: float = 0.5
    rolling_friction: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "restitution", V.number("PairProperties.restitution", self.restitution,
                                                         "-", 0.0, 1.0, lo_open=True))
        object.__setattr__(self, "sliding_friction", V.number(
            "PairProperties.sliding_friction", self.sliding_friction, "-", 0.0, math.inf, hi_open=True))
        object.__setattr__(self, "rolling_friction", V.number(
            "PairProperties.rolling_friction", self.rolling_friction, "-", 0.0, math.inf, hi_open=True))

    def replace(self, **changes) -> "PairProperties":
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class BondModel:
    """A bond type (physics.md, bond constitutive models).

    law: "elastic" | "elasto-plastic" | "micro-cracking".
    youngs_modulus [Pa] and poisson_ratio [-] give E_b and G_b = E_b / (2(1+ν)).
    diameter [m]: bond diameter (at most the smaller particle's diameter; set per bond).
    Elastic: normal_strength σ_max [Pa], shear_strength τ_max [Pa].
    Plastic laws: yield_stress σ_y [Pa]; compressive_yield_ratio (σ_yc = ratio·σ_y);
    breakage_strain ε_b,max [-] (tension); compressive_breakage_strain [-] (None = off).
    Elasto-plastic: shear_cap (cap G|ξ_t|/L0 at σ_y, MUSEN default on).
    Micro-cracking: damage_scale W (η_w = W·U, default 1) and shear_drop (default on).
    """
    law: str
    youngs_modulus: float
    poisson_ratio: float
    diameter: float
    normal_strength: float = math.inf
    shear_strength: float = math.inf
    yield_stress: float = math.inf
    compressive_yield_ratio: float = 1.0
    breakage_strain: float = math.inf
    compressive_breakage_strain: float | None = None
    shear_cap: bool = True
    damage_scale: float = 1.0
    shear_drop: bool = True
    name: str = ""

    def __post_init__(self):
        tag = f"BondModel[{self.name or self.law}]"
        if self.law not in LAWS:
            raise V.ParameterError(f"{tag}.law must be one of {sorted(LAWS)}, got {self.law!r}")
        pos = dict(lo=0.0, hi=math.inf, lo_open=True)
        object.__setattr__(self, "youngs_modulus", V.number(f"{tag}.youngs_modulus", self.youngs_modulus,
                                                            "Pa", hi_open=True, **pos))
        object.__setattr__(self, "poisson_ratio", V.number(f"{tag}.poisson_ratio", self.poisson_ratio,
                                                           "-", -1.0, 0.5, lo_open=True, hi_open=True))
        object.__setattr__(self, "diameter", V.number(f"{tag}.diameter", self.diameter, "m",
                                                      hi_open=True, **pos))
        for fld, unit in (("normal_strength", "Pa"), ("shear_strength", "Pa"), ("yield_stress", "Pa"),
                          ("breakage_strain", "-")):
            object.__setattr__(self, fld, V.number(f"{tag}.{fld}", getattr(self, fld), unit, **pos))
        object.__setattr__(self, "compressive_yield_ratio", V.number(
            f"{tag}.compressive_yield_ratio", self.compressive_yield_ratio, "-", hi_open=True, **pos))
        if self.compressive_breakage_strain is not None:
            object.__setattr__(self, "compressive_breakage_strain", V.number(
                f"{tag}.compressive_breakage_strain", self.compressive_breakage_strain, "-", **pos))
        object.__setattr__(self, "damage_scale", V.number(f"{tag}.damage_scale", self.damage_scale,
                                                          "-", 0.0, 1.0))
        if self.law != "elastic" and not math.isfinite(self.yield_stress):
            raise V.ParameterError(f"{tag}.yield_stress (Pa) must be finite for the {self.law} law")

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def replace(self, **changes) -> "BondModel":
        return dataclasses.replace(self, **changes)

    def table_row(self) -> np.ndarray:
        """The row of the compiled bond-type table (columns: physics.bond.T_*)."""
        row = np.zeros(_bond.N_TYPE_COLUMNS)
        row[_bond.T_LAW] = LAWS[self.law]
        row[_bond.T_E] = self.youngs_modulus
        row[_bond.T_G] = self.shear_modulus
        row[_bond.T_SIG_Y] = self.yield_stress
        row[_bond.T_SIG_YC] = self.yield_stress * self.compressive_yield_ratio
        row[_bond.T_EPS_B] = self.breakage_strain
        row[_bond.T_EPS_BC] = math.inf if self.compressive_breakage_strain is None else \
            self.compressive_breakage_strain
        row[_bond.T_SIG_MAX] = self.normal_strength
        row[_bond.T_TAU_MAX] = self.shear_strength
        row[_bond.T_W] = self.damage_scale
        row[_bond.T_SHEAR] = float(self.shear_cap if self.law == "elasto-plastic" else
                                   self.shear_drop if self.law == "micro-cracking" else 0)
        return row


@dataclass(frozen=True)
class MaterialTable:
    """Materials by id (their index) and pair properties by (id, id).

    ``pairs`` maps a pair of material names (or ids) to :class:`PairProperties`; a missing pair
    takes ``default_pair``."""
    materials: tuple
    pairs: dict = field(default_factory=dict)
    default_pair: PairProperties = PairProperties()

    def __post_init__(self):
        mats = tuple(self.materials)
        if not mats or not all(isinstance(m, Material) for m in mats):
            raise V.ParameterError("MaterialTable.materials must be a non-empty sequence of Material")
        names = [m.name for m in mats]
        if len(set(names)) != len(names):
            raise V.ParameterError(f"MaterialTable.materials has duplicate names: {names}")
        object.__setattr__(self, "materials", mats)
        norm = {}
        for key, props in dict(self.pairs).items():
            if not (isinstance(key, tuple) and len(key) == 2):
                raise V.ParameterError(f"MaterialTable.pairs keys must be (material, material), got {key!r}")
            if not isinstance(props, PairProperties):
                raise V.ParameterError(f"MaterialTable.pairs[{key!r}] must be PairProperties")
            a, b = (self.index(k) for k in key)
            norm[(min(a, b), max(a, b))] = props
        object.__setattr__(self, "pairs", norm)

    def index(self, key) -> int:
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            if 0 <= key < len(self.materials):
                return int(key)
        else:
            for i, m in enumerate(self.materials):
                if m.name == key:
                    return i
        raise V.ParameterError(f"unknown material {key!r}; known: {[m.name for m in self.materials]}")

    def pair(self, a, b) -> PairProperties:
        a, b = self.index(a), self.index(b)
        return self.pairs.get((min(a, b), max(a, b)), self.default_pair)

    def pair_table(self) -> np.ndarray:
        """(M, M, 5) table of E*, G*, β, μ_s, μ_r, symmetric bit for bit."""
        m = len(self.materials)
        tab = np.zeros((m, m, 5))
        for a in range(m):
            for b in range(a, m):
                ma, mb = self.materials[a], self.materials[b]
                Es, Gs = effective_moduli(ma.youngs_modulus, ma.poisson_ratio, mb.youngs_modulus,
                                          mb.poisson_ratio)
                p = self.pair(a, b)
                row = (Es, Gs, damping_beta(p.restitution), p.sliding_friction, p.rolling_friction)
                tab[a, b] = row
                tab[b, a] = row
        return tab
