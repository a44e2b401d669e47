"""Parameter spaces: named calibration parameters with bounds, optional log scale, mapped onto
fields of a :class:`~dembpm.granules.presets.Preset` (the study's Tables 4 and 5, theory.md section 10).

A :class:`Parameter` sets one value on one or several preset fields (``keys``; several = a tied
parameter, e.g. the breakage strain shared by the core–coating and coating–coating bonds).  Keys
are :meth:`Preset.override` keys: ``core_youngs_modulus`` (the material's particles *and* its
bonds, as the study ties them), ``bond.core-core.breakage_strain``,
``pair.poraver-steel.sliding_friction``, …

The optimiser works in *search coordinates*: the value itself, or log10 of it for a log-scale
parameter, so that a domain of several decades (1e-5 – 1e-2) is searched evenly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import ParameterError


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter.  ``lo``/``hi`` in ``unit``; ``log``: search log10(value)."""
    name: str
    keys: tuple
    lo: float
    hi: float
    unit: str = "-"
    log: bool = False

    def __post_init__(self):
        keys = (self.keys,) if isinstance(self.keys, str) else tuple(self.keys)
        if not self.name or not isinstance(self.name, str):
            raise ParameterError(f"parameter name {self.name!r} must be a non-empty string")
        if not keys or not all(isinstance(k, str) and k for k in keys):
            raise ParameterError(f"parameter {self.name}: keys must be preset field names, got {self.keys!r}")
        object.__setattr__(self, "keys", keys)
        for b in ("lo", "hi"):
            v = getattr(self, b)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"parameter {self.name}: {b} = {v!r} {self.unit} must be a finite number")
            object.__setattr__(self, b, float(v))
        if not self.lo < self.hi:
            raise ParameterError(f"parameter {self.name}: lo = {self.lo:g} {self.unit} must be below "
                                 f"hi = {self.hi:g} {self.unit}")
        if self.log and self.lo <= 0.0:
            raise ParameterError(f"parameter {self.name}: a log-scale parameter needs lo > 0 {self.unit}, "
                                 f"got {self.lo:g}")

    def to_search(self, value: float) -> float:
        return math.log10(value) if self.log else float(value)

    def from_search(self, s: float) -> float:
        return 10.0 ** float(s) if self.log else float(s)

    @property
    def search_bounds(self) -> tuple:
        return self.to_search(self.lo), self.to_search(self.hi)

    def check(self, value, where="") -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
            raise ParameterError(f"{where}{self.name} = {value!r} must be a finite number ({self.unit})")
        return float(value)


class ParameterSpace:
    """An ordered set of :class:`Parameter` s."""

    def __init__(self, parameters, name: str = ""):
        self.parameters = tuple(parameters)
        self.name = name
        if not self.parameters:
            raise ParameterError("a parameter space needs at least one parameter")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ParameterError(f"parameter names must be unique, got {names}")
        keys = [k for p in self.parameters for k in p.keys]
        if len(set(keys)) != len(keys):
            raise ParameterError(f"a preset field may belong to one parameter only, got keys {keys}")

    def __len__(self):
        return len(self.parameters)

    def __iter__(self):
        return iter(self.parameters)

    @property
    def names(self) -> list:
        return [p.name for p in self.parameters]

    def __getitem__(self, name) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise ParameterError(f"no parameter {name!r} in the space; parameters: {self.names}")

    @property
    def search_bounds(self) -> tuple:
        """(lower, upper) arrays in search coordinates."""
        b = np.array([p.search_bounds for p in self.parameters])
        return b[:, 0].copy(), b[:, 1].copy()

    def values(self, s) -> dict:
        """Search coordinates → {name: value}."""
        s = np.asarray(s, float).reshape(-1)
        if len(s) != len(self):
            raise ParameterError(f"expected {len(self)} coordinates ({self.names}), got {len(s)}")
        return {p.name: p.from_search(v) for p, v in zip(self.parameters, s)}

    def search(self, values: dict) -> np.ndarray:
        """{name: value} → search coordinates."""
        self._check_names(values)
        return np.array([p.to_search(p.check(values[p.name])) for p in self.parameters])

    def _check_names(self, values):
        missing = [n for n in self.names if n not in values]
        extra = [n for n in values if n not in self.names]
        if missing or extra:
            raise ParameterError(f"parameter values: missing {missing}, unknown {extra}; expected {self.names}")

    def overrides(self, values: dict) -> dict:
        """{preset key: value} for :meth:`Preset.override` (tied parameters set every key)."""
        self._check_names(values)
        return {k: self[n].check(v) for n, v in values.items() for k in self[n].keys}

    def apply(self, preset, values: dict):
        """The preset with the parameter values set (preset validation names any bad value)."""
        return preset.override(**self.overrides(values))

    def from_preset(self, preset) -> dict:
        """The values a preset has for this space's parameters (the first key of each)."""
        d = preset.to_dict()
        return {p.name: _read(preset, d, p.keys[0]) for p in self.parameters}

    def in_bounds(self, values: dict) -> bool:
        return all(p.lo <= values[p.name] <= p.hi for p in self.parameters)

    def to_dict(self) -> dict:
        return {"name": self.name, "parameters": [
            {"name": p.name, "keys": list(p.keys), "lo": p.lo, "hi": p.hi, "unit": p.unit, "log": p.log}
            for p in self.parameters]}

    @classmethod
    def from_dict(cls, d: dict) -> "ParameterSpace":
        if not isinstance(d, dict) or "parameters" not in d:
            raise ParameterError("a parameter space is a table with a 'parameters' list")
        ps = []
        for k, q in enumerate(d["parameters"]):
            if not isinstance(q, dict):
                raise ParameterError(f"parameter {k}: must be a table (name, keys, lo, hi, unit, log)")
            unknown = set(q) - {"name", "keys", "key", "lo", "hi", "unit", "log"}
            if unknown:
                raise ParameterError(f"parameter {q.get('name', k)}: unknown fields {sorted(unknown)}")
            keys = q.get("keys", q.get("key"))
            if keys is None:
                raise ParameterError(f"parameter {q.get('name', k)}: give 'key' or 'keys' (preset fields)")
            for f in ("name", "lo", "hi"):
                if f not in q:
                    raise ParameterError(f"parameter {q.get('name', k)}: '{f}' missing")
            ps.append(Parameter(q["name"], keys, q["lo"], q["hi"], q.get("unit", "-"), bool(q.get("log", False))))
        return cls(ps, d.get("name", ""))


def _read(preset, d, key):
    """The value of an override key in a preset."""
    if key == "core_youngs_modulus":
        return preset.core.youngs_modulus
    if key == "coating_youngs_modulus":
        return preset.coating.youngs_modulus
    parts = key.split(".")
    try:
        if parts[0] in ("structure", "core", "coating", "wall"):
            return float(getattr(getattr(preset, parts[0]), parts[1]))
        if parts[0] == "bond":
            return float(getattr(preset.bonds[parts[1]], parts[2]))
        if parts[0] == "pair":
            a, b = parts[1].split("-", 1)
            pp = preset.pairs.get((a, b)) or preset.pairs[(b, a)]
            return float(getattr(pp, parts[2]))
        return float(getattr(preset, key))
    except (AttributeError, KeyError, IndexError, TypeError):
        raise ParameterError(f"preset {preset.name}: unknown field {key!r}") from None


# --------------------------------------------------------------------------- the study's domains
def _E(name, keys, lo, hi):
    return Parameter(name, keys, lo, hi, "Pa", log=True)


def _eb(name, keys, lo, hi):
    return Parameter(name, keys, lo, hi, "-", log=True)


def _mu(name, key):
    return Parameter(name, key, 0.5, 0.9, "-")


_COAT_BONDS = ("bond.core-coating.breakage_strain", "bond.coating-coating.breakage_strain")


def study_space(name: str, log: bool = True) -> ParameterSpace:
    """The search domains of the study's Tables 4 (HF-A, HF-B, LF) and 5 (uncoated).

    Young's moduli and breakage strains span one to four decades and are searched on a log
    scale (``log=False``: linear, as MATLAB's particleswarm would search the raw values)."""
    hf = [_mu("mu_coating_coating", "pair.coating-coating.sliding_friction"),
          _mu("mu_coating_steel", "pair.coating-steel.sliding_friction"),
          _mu("mu_poraver_coating", "pair.poraver-coating.sliding_friction")]
    spaces = {
        "HF-A": hf + [_E("E_coating", "coating_youngs_modulus", 1e9, 9e9),
                      _E("E_poraver", "core_youngs_modulus", 1e8, 1e9),
                      _eb("eb_poraver_coating_coating", _COAT_BONDS, 1e-4, 5e-3),
                      _eb("eb_poraver_poraver", "bond.core-core.breakage_strain", 5e-3, 1e-1)],
        "HF-B": hf + [_E("E_coating", "coating_youngs_modulus", 1e8, 1e9),
                      _E("E_poraver", "core_youngs_modulus", 1e8, 1e9),
                      _eb("eb_poraver_coating_coating", _COAT_BONDS, 1e-5, 1e-1),
                      _eb("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-5, 1e-1)],
        "LF": [_E("E_poraver", "core_youngs_modulus", 1e8, 1e10),
               _eb("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-5, 1e-2)],
        "uncoated": [_mu("mu_poraver_steel", "pair.poraver-steel.sliding_friction"),
                     _mu("mu_poraver_poraver", "pair.poraver-poraver.sliding_friction"),
                     _E("E_poraver", "core_youngs_modulus", 1e8, 1e9),
                     _eb("eb_poraver_poraver", "bond.core-core.breakage_strain", 1e-5, 1e-2),
                     Parameter("yield_poraver_poraver", "bond.core-core.yield_stress", 5e5, 1e7, "Pa", log=True)],
    }
    if name not in spaces:
        raise ParameterError(f"no study space {name!r}; choose one of {sorted(spaces)}")
    ps = spaces[name]
    if not log:
        ps = [Parameter(p.name, p.keys, p.lo, p.hi, p.unit, False) for p in ps]
    return ParameterSpace(ps, name)


STUDY_SPACES = ("HF-A", "HF-B", "LF", "uncoated")


# --------------------------------------------------------------------------- every material parameter
#: physical limits on the ×/÷10 domains of :func:`model_space` (the engine refuses values beyond):
#: Poisson's ratio below 0.5, restitution at most 1
NU_MAX, RESTITUTION_MAX = 0.49, 1.0
#: the pair fields a model's contacts have, with their short names
_PAIR_FIELDS = (("restitution", "e"), ("sliding_friction", "mu"), ("rolling_friction", "mur"))


def model_space(preset, factor: float = 10.0) -> ParameterSpace:
    """Every material parameter of a model, as the study's sensitivity analysis (Fig. 6) counts
    them: 28 for HF, 14 for LF and uncoated (theory.md (52)).

    * density, Young's modulus and Poisson's ratio of each material, the walls' steel included
      (Young's modulus and Poisson's ratio are a material's *and* its bonds', as the study ties
      them; the Poraver–coating and coating–coating bonds are the coating's);
    * restitution, sliding and rolling friction of each material pair of the preset;
    * yield stress and breakage strain of each bond set (Poraver–Poraver; Poraver–coating–coating,
      one set for the core–coating and coating–coating bonds).

    Domains: the preset's value ÷/× ``factor``, cut where physics bounds the value (Poisson's
    ratio ≤ :data:`NU_MAX`, restitution ≤ :data:`RESTITUTION_MAX`), searched on a log scale."""
    from ..granules.presets import preset as get_preset
    pre = get_preset(preset) if isinstance(preset, str) else preset
    coated = pre.coating is not None
    d = pre.to_dict()

    def around(name, keys, unit, cap=math.inf):
        v = _read(pre, d, keys[0] if isinstance(keys, tuple) else keys)
        return Parameter(name, keys, v / factor, min(v * factor, cap), unit, log=True)

    mats = [("poraver", "core", ("bond.core-core",))]
    if coated:
        mats.append(("coating", "coating", ("bond.core-coating", "bond.coating-coating")))
    mats.append(("steel", "wall", ()))
    ps = []
    for short, field, bonds in mats:
        ps.append(around(f"rho_{short}", f"{field}.density", "kg/m^3"))
        ps.append(around(f"E_{short}", f"{field}_youngs_modulus" if field != "wall" else "wall.youngs_modulus", "Pa"))
        ps.append(around(f"nu_{short}", (f"{field}.poisson_ratio",) + tuple(f"{b}.poisson_ratio" for b in bonds), "-",
                         NU_MAX))
    for a, b in pre.pairs:
        for fld, short in _PAIR_FIELDS:
            ps.append(around(f"{short}_{a}_{b}", f"pair.{a}-{b}.{fld}", "-",
                             RESTITUTION_MAX if fld == "restitution" else math.inf))
    sets = [("poraver_poraver", ("bond.core-core",))]
    if coated:
        sets.append(("poraver_coating_coating", ("bond.core-coating", "bond.coating-coating")))
    for short, bonds in sets:
        ps.append(around(f"sy_{short}", tuple(f"{b}.yield_stress" for b in bonds), "Pa"))
        ps.append(around(f"eb_{short}", tuple(f"{b}.breakage_strain" for b in bonds), "-"))
    return ParameterSpace(ps, f"{pre.name} (every material parameter)")
