"""Typed, frozen parameter objects (SI units) and the tables the kernels read.

* :class:`Material`: a particle or wall material (density, Young's modulus, Poisson's ratio).
* :class:`PairProperties`: contact model, restitution, sliding and rolling friction of a
  material pair (and the stiffnesses of the linear model).
* :class:`BondModel`: a bond type — its law (elastic, elasto-plastic, micro-cracking) and
  parameters; ``G_b = E_b / (2 (1 + ν))``.
* :class:`MaterialTable`: materials by id plus pair properties; builds the per-pair table of
  model id, β, μ_s, μ_r and the model's coefficients used by the contact kernel (columns ``P_*``).

Every field is validated on construction; compiled code never sees invalid input.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as V
from .. import layout as L
from ..physics.contact import CONTACT_MODELS, DEFAULT_CONTACT_MODEL, HOOKE_TANGENTIAL_RATIO, damping_beta, effective_moduli  # noqa: F401

#: bond laws by name -> id (theory.md, section 5)
LAWS = {name: law for law, name in L.LAW_NAMES.items()}
#: the model-parameter fields of PairProperties: (unit, range open at 0); each contact model
#: names those it reads (ContactModel.parameters), and a pair refuses the others
MODEL_FIELDS = {"normal_stiffness": ("N/m", True), "tangential_stiffness": ("N/m", False)}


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
    friction coefficients [-] ≥ 0, and the contact ``model``: ``"hertz-mindlin"`` (default,
    stiffness from the materials' E and ν, theory.md (14)–(19)) or ``"hooke"`` (linear
    spring–dashpot, theory.md (20)) with ``normal_stiffness`` k_n [N/m] and
    ``tangential_stiffness`` k_t [N/m] (default 2/7 · k_n), or any model registered with
    :func:`dembpm.physics.contact.register_contact_model` (the fields of ``MODEL_FIELDS`` that it
    reads)."""
    restitution: float = 0.5
    sliding_friction: float = 0.5
    rolling_friction: float = 0.0
    model: str = DEFAULT_CONTACT_MODEL
    normal_stiffness: float | None = None
    tangential_stiffness: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "restitution", V.number("PairProperties.restitution", self.restitution,
                                                         "-", 0.0, 1.0, lo_open=True))
        object.__setattr__(self, "sliding_friction", V.number(
            "PairProperties.sliding_friction", self.sliding_friction, "-", 0.0, math.inf, hi_open=True))
        object.__setattr__(self, "rolling_friction", V.number(
            "PairProperties.rolling_friction", self.rolling_friction, "-", 0.0, math.inf, hi_open=True))
        if self.model not in CONTACT_MODELS:
            raise V.ParameterError(f"PairProperties.model must be one of {sorted(CONTACT_MODELS)}, got {self.model!r}")
        model = CONTACT_MODELS[self.model]
        for f, (unit, lo_open) in MODEL_FIELDS.items():
            value = getattr(self, f)
            if f not in model.parameters:
                if value is not None:
                    users = sorted(n for n, m in CONTACT_MODELS.items() if f in m.parameters)
                    raise V.ParameterError(f"PairProperties.{f} ({unit}) applies to the {' and '.join(users)} "
                                           f"model{'s' if len(users) > 1 else ''} only, not to {self.model!r}")
            elif value is None:
                if f in model.required:
                    raise V.ParameterError(f"PairProperties.{f} ({unit}) is required by the {self.model} model: "
                                           f"a number in {'(0' if lo_open else '[0'}, inf)")
            else:
                object.__setattr__(self, f, V.number(f"PairProperties.{f}", value, unit, 0.0, math.inf,
                                                     lo_open=lo_open, hi_open=True))

    #: units of the fields that have one (the others are dimensionless or names)
    UNITS = {"normal_stiffness": "N_per_m", "tangential_stiffness": "N_per_m"}

    @property
    def model_id(self) -> int:
        return CONTACT_MODELS[self.model].id

    @property
    def effective_tangential_stiffness(self) -> float | None:
        """k_t [N/m] of the hooke model: the given one, or 2/7 · k_n."""
        if self.normal_stiffness is None:
            return None
        return HOOKE_TANGENTIAL_RATIO * self.normal_stiffness if self.tangential_stiffness is None \
            else self.tangential_stiffness

    def to_dict(self) -> dict:
        """The fields that are set (the effective k_t of a hooke pair), units in the key names
        (``normal_stiffness_N_per_m``)."""
        out = {}
        for f in dataclasses.fields(self):
            v = self.effective_tangential_stiffness if f.name == "tangential_stiffness" else getattr(self, f.name)
            if v is not None:
                out[f.name + ("_" + self.UNITS[f.name] if f.name in self.UNITS else "")] = v
        return out

    def replace(self, **changes) -> "PairProperties":
        new = CONTACT_MODELS.get(changes.get("model"))
        if new is not None:                  # the fields the new model does not read are dropped
            for f in MODEL_FIELDS:
                if f not in new.parameters:
                    changes.setdefault(f, None)
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class BondModel:
    """A bond type (theory.md, section 5: bond laws).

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
        """The row of the compiled bond-type table (columns ``T_*`` of :mod:`dembpm.layout`)."""
        row = np.zeros(L.N_TYPE_COLUMNS)
        row[L.T_LAW] = LAWS[self.law]
        row[L.T_E] = self.youngs_modulus
        row[L.T_G] = self.shear_modulus
        row[L.T_SIG_Y] = self.yield_stress
        row[L.T_SIG_YC] = self.yield_stress * self.compressive_yield_ratio
        row[L.T_EPS_B] = self.breakage_strain
        row[L.T_EPS_BC] = math.inf if self.compressive_breakage_strain is None else \
            self.compressive_breakage_strain
        row[L.T_SIG_MAX] = self.normal_strength
        row[L.T_TAU_MAX] = self.shear_strength
        row[L.T_W] = self.damage_scale
        row[L.T_SHEAR] = float(self.shear_cap if self.law == "elasto-plastic" else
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
        """(M, M, N_PAIR_COLUMNS) table, columns ``P_*`` of :mod:`dembpm.layout`: model id, β, μ_s,
        μ_r and the model's coefficients (``ContactModel.coefficients``: E*, G* for Hertz–Mindlin,
        k_n, k_t for Hooke); symmetric bit for bit."""
        m = len(self.materials)
        tab = np.zeros((m, m, L.N_PAIR_COLUMNS))
        for a in range(m):
            for b in range(a, m):
                ma, mb = self.materials[a], self.materials[b]
                Es, Gs = effective_moduli(ma.youngs_modulus, ma.poisson_ratio, mb.youngs_modulus,
                                          mb.poisson_ratio)
                p = self.pair(a, b)
                model = CONTACT_MODELS[p.model]
                ks = model.coefficients(p, Es, Gs)
                row = np.zeros(L.N_PAIR_COLUMNS)
                row[L.P_MODEL] = model.id
                row[L.P_BETA] = damping_beta(p.restitution)
                row[L.P_MU_S] = p.sliding_friction
                row[L.P_MU_R] = p.rolling_friction
                row[L.P_COEF:L.P_COEF + len(ks)] = ks
                tab[a, b] = row
                tab[b, a] = row
        return tab
