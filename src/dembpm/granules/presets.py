"""The study's parameter sets as presets (theory.md, section 10: Tables 1–5).

A :class:`Preset` holds everything needed to build and simulate a granule: its structure
(:class:`Structure`: particle diameters, packing porosities, bond windows and diameters, outer
diameter, shell thickness), the particle and wall materials, the pair properties and the bond
models by material pair (core–core, core–coating, coating–coating), and the mass scaling.

Presets are frozen; ``preset.override(**{"bond.core-core.breakage_strain": 0.004, ...})`` or
``preset.override(core_youngs_modulus=...)`` returns a modified copy, field by field.
``preset.describe()`` prints every value with its unit.

Defaults that the study does not state, and how they were chosen:

* outer diameter of LF/HF granules 2.28 mm: the LF count 0.64·(D/0.25 mm)³ = 484 implies it
  (theory.md, section 10); uncoated: 2.16 mm (the study's section 6.3);
* HF: core of 2.02 mm and a 0.13 mm shell of 0.1 mm coating spheres at porosity 0.5 —
  0.64·(2.02/0.25)³ + 0.5·(2.28³ − 2.02³)/0.1³ = 338 + 1805 = 2143 particles (Table 1: 2141);
  with the shell spheres kept fully inside the shell volume (agglomerate.py) this gives
  8746 bonds (Table 1: 8685, +0.7 %) for HF and 3138–3147 (3180, −1 %) for LF on the force-biased
  packing (LF seeds 1–3, HF seed 1; the free packing gave ~9220 and 2997);
* steel walls: E = 210 GPa, ν = 0.3, ρ = 7850 kg/m³;
* bonds involving a coating particle use the coating window (±0.05 mm) and diameter 0.1 mm;
* Poisson's ratio of a bond = that of its material (coating bonds: coating).
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

from .. import _validate as V
from ..engine.materials import BondModel, Material, MaterialTable, PairProperties

CORE, COATING, STEEL = "poraver", "coating", "steel"
#: packings of a granule: "force-biased" (the study's: MUSEN's generator, bonds on the packing as
#: generated, pre-stressed), "free" (relaxed free, bonds at rest: a deviation from the study),
#: "confined" (overlap relaxation inside the sphere, deep residual overlaps)
PACKINGS = ("force-biased", "free", "confined")
PAIR_KINDS = ("core-core", "core-coating", "coating-coating")


@dataclass(frozen=True)
class Structure:
    """Geometry of a granule (Table 2). Lengths in m."""
    outer_diameter: float = 2.28e-3
    core_particle_diameter: float = 0.25e-3
    core_porosity: float = 0.36
    coating_particle_diameter: float = 0.1e-3
    coating_porosity: float = 0.5
    shell_thickness: float = 0.0              # 0 = no coating (LF, uncoated)
    core_gap: tuple = (-0.125e-3, 0.125e-3)   # surface-gap window of core–core bonds
    coating_gap: tuple = (-0.05e-3, 0.05e-3)  # window of bonds with a coating particle
    core_bond_diameter: float = 0.25e-3
    coating_bond_diameter: float = 0.1e-3
    packing: str = "force-biased"             # how the granule is packed: agglomerate.RELAX_MODES
    #: force-biased packing: its iteration limit (MUSEN's generator), which at the study's
    #: porosities ends the packing and so sets the residual overlaps the bonds are made on
    packing_iterations: int = 100_000

    def __post_init__(self):
        object.__setattr__(self, "packing_iterations",
                           V.integer("structure.packing_iterations", self.packing_iterations, 1, 10 ** 8, "iterations"))
        pos = dict(lo=0.0, hi=float("inf"), lo_open=True, hi_open=True)
        for f in ("outer_diameter", "core_particle_diameter", "coating_particle_diameter", "core_bond_diameter",
                  "coating_bond_diameter"):
            object.__setattr__(self, f, V.number(f"structure.{f}", getattr(self, f), "m", **pos))
        for f in ("core_porosity", "coating_porosity"):
            object.__setattr__(self, f, V.number(f"structure.{f}", getattr(self, f), "-", 0.0, 1.0,
                                                 lo_open=True, hi_open=True))
        object.__setattr__(self, "shell_thickness", V.number("structure.shell_thickness", self.shell_thickness,
                                                             "m", 0.0, 0.5 * self.outer_diameter, hi_open=True))
        for f in ("core_gap", "coating_gap"):
            lo, hi = (V.number(f"structure.{f}", g, "m") for g in getattr(self, f))
            if lo > hi:
                raise V.ParameterError(f"structure.{f} = ({lo:g}, {hi:g}) m: the lower gap must not exceed the upper")
            object.__setattr__(self, f, (lo, hi))
        if self.packing not in PACKINGS:
            raise V.ParameterError(f"structure.packing must be one of {PACKINGS}, got {self.packing!r}")
        if self.core_diameter <= self.core_particle_diameter:
            raise V.ParameterError("structure: the core (outer_diameter − 2·shell_thickness, m) must exceed one "
                                   "core particle diameter")

    @property
    def coated(self) -> bool:
        return self.shell_thickness > 0.0

    @property
    def core_diameter(self) -> float:
        return self.outer_diameter - 2.0 * self.shell_thickness


@dataclass(frozen=True)
class Preset:
    """A full parameter set: structure, materials, pair properties, bond models, mass scaling,
    contacts between bonded spheres."""
    name: str
    structure: Structure
    core: Material
    coating: Material | None
    wall: Material
    pairs: dict          # {(material name, material name): PairProperties}
    bonds: dict          # {"core-core" | "core-coating" | "coating-coating": BondModel}
    mass_scaling: float = 100.0
    description: str = ""
    source: str = ""
    #: contacts between two spheres joined by an active bond (theory.md section 2, last paragraph):
    #: on, MUSEN's default and the study's; off, such a pair interacts through its bond alone
    contacts_between_bonded: bool = True

    def __post_init__(self):
        V.number("mass_scaling", self.mass_scaling, "-", 1.0, float("inf"), hi_open=True)
        if not isinstance(self.contacts_between_bonded, bool):
            raise V.ParameterError(f"contacts_between_bonded = {self.contacts_between_bonded!r} must be true or false "
                                   "(contacts between bonded spheres on or off)")
        need = ("core-core",) + (("core-coating", "coating-coating") if self.structure.coated else ())
        for k in need:
            if k not in self.bonds:
                raise V.ParameterError(f"preset {self.name}: bond model '{k}' missing")
        if self.structure.coated and self.coating is None:
            raise V.ParameterError(f"preset {self.name}: a coated structure needs a coating material")

    # ------------------------------------------------------------------ engine objects
    def material_table(self) -> MaterialTable:
        """Materials in id order: 0 core, 1 coating (if any), then the wall material."""
        mats = (self.core,) + ((self.coating,) if self.coating is not None else ()) + (self.wall,)
        return MaterialTable(mats, dict(self.pairs))

    def bond_models(self) -> list:
        """Bond models in type-id order: 0 core-core, 1 core-coating, 2 coating-coating."""
        return [self.bonds[k] for k in PAIR_KINDS if k in self.bonds]

    # ------------------------------------------------------------------ overriding / printing
    def override(self, **changes) -> "Preset":
        """A copy with fields replaced.  Keys: a top-level field (``mass_scaling``), a dotted path
        (``structure.outer_diameter``, ``core.youngs_modulus``, ``bond.core-core.breakage_strain``,
        ``pair.poraver-steel.sliding_friction``), or a shortcut ``core_youngs_modulus`` /
        ``coating_youngs_modulus`` (sets the material and its bonds together, as the study ties them)."""
        p = self
        grouped: dict = {}        # fields of one material pair change together (model + stiffnesses)
        for key, value in changes.items():
            parts = key.split(".")
            if parts[0] == "pair" and len(parts) == 3:
                grouped.setdefault(parts[1], {})[parts[2]] = value
            else:
                p = p._set(key, value)
        for pair, fields in grouped.items():
            p = p._set_pair(pair, fields)
        return p

    def _set_pair(self, name: str, fields: dict) -> "Preset":
        a, _, b = name.partition("-")
        pairs = dict(self.pairs)
        k = (a, b) if (a, b) in pairs else (b, a)
        if k not in pairs:
            raise V.ParameterError(f"preset {self.name}: unknown material pair {name!r}; known: "
                                   f"{sorted(f'{x}-{y}' for x, y in pairs)}")
        try:
            pairs[k] = pairs[k].replace(**fields)
        except TypeError:
            raise V.ParameterError(f"preset {self.name}: unknown field in {sorted(fields)} of pair {name!r}; "
                                   "see Preset.fields()") from None
        return dataclasses.replace(self, pairs=pairs)

    def _set(self, key, value) -> "Preset":
        r = dataclasses.replace
        if key == "core_youngs_modulus":
            bonds = dict(self.bonds)
            bonds["core-core"] = bonds["core-core"].replace(youngs_modulus=value)
            return r(self, core=self.core.replace(youngs_modulus=value), bonds=bonds)
        if key == "coating_youngs_modulus":
            if self.coating is None:
                raise V.ParameterError(f"preset {self.name} has no coating (coating_youngs_modulus)")
            bonds = {k: (b.replace(youngs_modulus=value) if "coating" in k else b) for k, b in self.bonds.items()}
            return r(self, coating=self.coating.replace(youngs_modulus=value), bonds=bonds)
        parts = key.replace("__", ".").split(".")
        try:
            if len(parts) == 1:
                return r(self, **{key: value})
            head = parts[0]
            if head in ("structure", "core", "coating", "wall") and len(parts) == 2:
                return r(self, **{head: r(getattr(self, head), **{parts[1]: value})})
            if head == "bond" and len(parts) == 3 and parts[1] in self.bonds:
                bonds = dict(self.bonds)
                bonds[parts[1]] = bonds[parts[1]].replace(**{parts[2]: value})
                return r(self, bonds=bonds)
            if head == "pair" and len(parts) == 3:
                return self._set_pair(parts[1], {parts[2]: value})
        except (TypeError, KeyError, AttributeError):
            pass
        raise V.ParameterError(f"preset {self.name}: unknown field {key!r}; see Preset.fields()")

    def to_dict(self) -> dict:
        def mat(m):
            return None if m is None else {"name": m.name, "density_kg_m3": m.density,
                                           "youngs_modulus_Pa": m.youngs_modulus, "poisson_ratio": m.poisson_ratio}
        s = self.structure
        return {
            "name": self.name, "description": self.description, "source": self.source,
            "mass_scaling": self.mass_scaling,
            "contacts_between_bonded": self.contacts_between_bonded,
            "structure": {f.name + unit: getattr(s, f.name) for f in dataclasses.fields(s)
                          for unit in [("" if "porosity" in f.name or f.name.startswith("packing") else "_m")]},
            "materials": {"core": mat(self.core), "coating": mat(self.coating), "wall": mat(self.wall)},
            "pairs": {f"{a}-{b}": p.to_dict() for (a, b), p in self.pairs.items()},
            "bonds": {k: {"law": b.law, "youngs_modulus_Pa": b.youngs_modulus, "poisson_ratio": b.poisson_ratio,
                          "diameter_m": b.diameter, "yield_stress_Pa": b.yield_stress,
                          "breakage_strain": b.breakage_strain, "damage_scale": b.damage_scale}
                      for k, b in self.bonds.items()},
        }

    def describe(self) -> str:
        return json.dumps(self.to_dict(), indent=2, default=str)

    @staticmethod
    def fields() -> str:
        pair = "|".join(f.name for f in dataclasses.fields(PairProperties))
        return ("structure.<field>, core.<field>, coating.<field>, wall.<field>, bond.<core-core|core-coating|"
                f"coating-coating>.<field>, pair.<a>-<b>.<{pair}>, "
                "mass_scaling, contacts_between_bonded, core_youngs_modulus, coating_youngs_modulus")


# ---------------------------------------------------------------------- the study's sets
_E_STEEL = Material(STEEL, 7850.0, 210e9, 0.30)
_RESTITUTION, _ROLLING = 0.1, 0.1           # Table 3, all pairs


def _core(E):
    # Table 3 density 79 239.5 kg/m³ is already ×100: the unscaled density with mass_scaling 100
    return Material(CORE, 792.395, E, 0.30)


def _coating(E):
    return Material(COATING, 960.0, E, 0.37)


def _pp(mu):
    return PairProperties(_RESTITUTION, mu, _ROLLING)


def _bond(E, nu, d, sy, eb, name):
    return BondModel("micro-cracking", E, nu, d, yield_stress=sy, breakage_strain=eb, name=name)


def _coated(name, E_coat, E_core, mu_cc, mu_cs, mu_pc, eb_coat, eb_core, desc):
    st = Structure(shell_thickness=0.13e-3)
    return Preset(
        name=name, structure=st, core=_core(E_core), coating=_coating(E_coat), wall=_E_STEEL,
        pairs={(CORE, CORE): _pp(0.87), (CORE, STEEL): _pp(0.48), (COATING, COATING): _pp(mu_cc),
               (COATING, STEEL): _pp(mu_cs), (CORE, COATING): _pp(mu_pc)},
        bonds={"core-core": _bond(E_core, 0.30, st.core_bond_diameter, 2.5e6, eb_core, "core-core"),
               "core-coating": _bond(E_coat, 0.37, st.coating_bond_diameter, 6e6, eb_coat, "core-coating"),
               "coating-coating": _bond(E_coat, 0.37, st.coating_bond_diameter, 6e6, eb_coat, "coating-coating")},
        description=desc, source="the study, Tables 2-4 (theory.md, section 10)")


def _presets() -> dict:
    lf_st = Structure()
    un_st = Structure(outer_diameter=2.16e-3)
    return {
        "HF-A": _coated("HF-A", 2441e6, 861e6, 0.5273, 0.8306, 0.9000, 0.0026, 0.0050,
                        "high fidelity, coated: Poraver core + wax shell, optimised set A"),
        "HF-B": _coated("HF-B", 690e6, 993e6, 0.5008, 0.8796, 0.7924, 0.098795, 0.00005,
                        "high fidelity, coated: Poraver core + wax shell, optimised set B"),
        "LF": Preset("LF", lf_st, _core(502e6), None, _E_STEEL,
                     {(CORE, CORE): _pp(0.87), (CORE, STEEL): _pp(0.48)},
                     {"core-core": _bond(502e6, 0.30, lf_st.core_bond_diameter, 2.5e6, 0.0033, "core-core")},
                     description="low fidelity, coated granule modelled by its core structure only",
                     source="the study, Tables 2-4 (theory.md, section 10)"),
        "uncoated": Preset("uncoated", un_st, _core(400e6), None, _E_STEEL,
                           {(CORE, CORE): _pp(0.7518), (CORE, STEEL): _pp(0.7212)},
                           {"core-core": _bond(400e6, 0.30, un_st.core_bond_diameter, 9.2e6, 0.0045, "core-core")},
                           description="uncoated Poraver granule (section 6.3)", source="the study, Table 5 (theory.md, section 10)"),
    }


PRESETS = _presets()


def preset(name: str, **overrides) -> Preset:
    """The preset ``name`` (HF-A, HF-B, LF, uncoated), optionally with overrides."""
    if name not in PRESETS:
        raise V.ParameterError(f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
    return PRESETS[name].override(**overrides) if overrides else PRESETS[name]


def command_preset(name: str, contacts_between_bonded: bool | None = None) -> Preset:
    """The preset ``name`` as a command's flags set it (``--bonded-contacts``; None: the preset's)."""
    return preset(name, **({} if contacts_between_bonded is None else
                           {"contacts_between_bonded": contacts_between_bonded}))
