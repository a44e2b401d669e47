"""Scenario configuration files (TOML), validated before any work starts.

Every key carries its unit in its name (``velocity_m_per_s``, ``dt_s``); a bad file gives an
error naming the key, the value, its unit and the accepted range, and nothing is written.
Every key is optional: an absent key takes the constructor's default
(:mod:`dembpm.scenarios.defaults`); the values below are examples.

    [scenario]
    kind = "spt"                      # "spt" or "mpt"
    out = "results/spt_lf"            # results folder

    [study]                           # optional: a variant of the study (the files in examples/mpt_study)
    name = "lf2306"
    title = "LF, 2306 granules, 14.3 mm tall bed"
    figures = "Figs. 9-10"
    scale = 0.02                      # mpt: granule count x f, cylinder diameter x sqrt(f), theory.md (48b)

    [granule]                         # optional: your granule instead of the preset's
    file = "granule.txt"              # MUSEN text scene, LAMMPS .data or dembpm .npz (relative to this file)
    plates = "scene"                  # spt, MUSEN scene: its own base and punch (default "preset": plates
                                      # on the granule's extremes at [spt] velocity_m_per_s)
    materials = "scene"               # MUSEN scene: its compounds and interactions applied to the preset

    [preset]
    name = "LF"                       # HF-A, HF-B, LF, uncoated
    [preset.overrides]                # any Preset.override key, e.g.
    "bond.core-core.breakage_strain" = 0.004

    [simulation]
    dt_s = "advised"                  # or a number [s]
    mass_scaling = 100.0              # densities x s, gravity / s (default: the preset's, 100)
    contacts_between_bonded = true    # contacts between bonded spheres (default: the preset's, on)
    seed = 1
    threads = 1
    backend = "cpu"                   # or "cuda": an NVIDIA GPU (pip install "dembpm[cuda]")
    outputs = 400
    snapshots = 10                    # particle/bond snapshots (HDF5, ParaView)

    [spt]
    velocity_m_per_s = 0.01
    max_strain = 0.35

    [mpt]
    n_agglomerates = 1300             # or target_mass_kg = 7.1e-3
    cylinder_diameter_m = 0.05
    height_m = 0.0143
    velocity_m_per_s = 0.1
    displacement_m = 0.011
    threshold_stress_Pa = 509295.8    # strain counted from this punch stress (default: the study's
                                      # 1 kN on 50 mm); or threshold_N = 1000.0 for a fixed force
    bed = "packed"                    # or "poured": settled under gravity before the punch moves
    settled_fraction = 0.001          # poured: kinetic / released potential energy [-]
    pour = "spheres"                  # poured: each granule falls as one sphere first, or "granules"
"""
from __future__ import annotations

import math
import os

from .._validate import ParameterError, config_value, read_toml, sections
from ..granules.presets import preset as get_preset
from . import defaults as D

INF = math.inf
# key: (unit, lo, hi, type) ; type "num" | "int" | "str" | "dt" | "table"
SCHEMA = {
    "scenario": {"kind": ("", None, None, "str"), "out": ("", None, None, "str")},
    "study": {"name": ("", None, None, "str"), "title": ("", None, None, "str"), "figures": ("", None, None, "str"),
              "scale": ("-", 0.0, 1.0, "num")},
    "preset": {"name": ("", None, None, "str"), "overrides": ("", None, None, "table")},
    "granule": {"file": ("", None, None, "str"), "plates": ("", None, None, "str"),
                "materials": ("", None, None, "str")},
    "simulation": {"dt_s": ("s", 0.0, INF, "dt"), "seed": ("", 0, 2 ** 63 - 1, "int"),
                   "mass_scaling": ("-", 0.0, INF, "num"),
                   "contacts_between_bonded": ("", None, None, "bool"),
                   "threads": ("count", 1, 64, "int"), "outputs": ("count", 2, 10 ** 7, "int"),
                   "backend": ("", None, None, "str"),
                   "overlap_guard": ("fraction of radius", 0.0, 1.0, "num"),
                   "overlap_policy": ("", None, None, "str"),
                   "snapshots": ("count", 0, 10 ** 6, "int")},
    "spt": {"velocity_m_per_s": ("m/s", 0.0, INF, "num"), "max_strain": ("-", 0.0, 0.95, "num")},
    "mpt": {"n_agglomerates": ("count", 1, 10 ** 7, "int"), "target_mass_kg": ("kg", 0.0, INF, "num"),
            "cylinder_diameter_m": ("m", 0.0, INF, "num"), "height_m": ("m", 0.0, INF, "num"),
            "velocity_m_per_s": ("m/s", 0.0, INF, "num"), "displacement_m": ("m", 0.0, INF, "num"),
            "threshold_N": ("N", 0.0, INF, "num"), "threshold_stress_Pa": ("Pa", 0.0, INF, "num"), "bed": ("", None, None, "str"),
            "pour": ("", None, None, "str"),
            "settled_fraction": ("-", 0.0, 1.0, "num"), "max_settle_time_s": ("s", 0.0, INF, "num")},
}


def _check(section, key, value):
    unit, lo, hi, typ = SCHEMA[section][key]
    return config_value(f"[{section}] {key}", value, unit, lo, hi, typ)


def load(path: str) -> dict:
    """Read and validate a configuration file; returns the resolved configuration."""
    raw = read_toml(path)
    g = raw.get("granule")
    if isinstance(g, dict) and isinstance(g.get("file"), str) and not os.path.isabs(g["file"]):
        g["file"] = os.path.join(os.path.dirname(os.path.abspath(path)), g["file"])   # relative to the config file
    if not raw:
        raise ParameterError(f"{path}: the configuration file is empty; give at least [scenario] kind = \"spt\" "
                             "or \"mpt\" (see examples/ and dembpm/scenarios/config.py)")
    return resolve(raw)


def resolve(raw: dict) -> dict:
    cfg = sections(raw, SCHEMA, _check)
    kind = cfg.get("scenario", {}).get("kind", "spt")
    if kind not in ("spt", "mpt"):
        raise ParameterError(f"[scenario] kind = {kind!r} must be \"spt\" or \"mpt\"")
    cfg.setdefault("scenario", {})["kind"] = kind
    other = "mpt" if kind == "spt" else "spt"
    if other in cfg:
        raise ParameterError(f"[{other}] does not apply to a {kind} scenario")
    name = cfg.get("preset", {}).get("name", D.PRESET)
    from ..granules.presets import PRESETS
    if name not in PRESETS:
        raise ParameterError(f"[preset] name = {name!r}: unknown preset; choose one of {', '.join(PRESETS)}")
    overrides = dict(cfg.get("preset", {}).get("overrides", {}))
    for key in ("mass_scaling", "contacts_between_bonded"):     # preset fields set in [simulation]
        if key in cfg.get("simulation", {}):
            overrides[key] = cfg["simulation"][key]
    p = get_preset(name, **overrides)                     # validates names and values
    cfg["preset"] = {"name": name, "overrides": overrides, "values": p.to_dict()}
    g = cfg.get("granule", {})
    for key in ("plates", "materials"):
        if key in g:
            if g[key] not in ("preset", "scene"):
                raise ParameterError(f"[granule] {key} = {g[key]!r} must be \"preset\" or \"scene\"")
            if "file" not in g:
                raise ParameterError(f"[granule] {key} needs [granule] file (a MUSEN text scene)")
    if g.get("plates") == "scene":
        if kind != "spt":
            raise ParameterError("[granule] plates = \"scene\" applies to an spt scenario only")
        if "velocity_m_per_s" in cfg.get("spt", {}):
            raise ParameterError("[granule] plates = \"scene\" with [spt] velocity_m_per_s: the punch moves as "
                                 "the scene says; give one of them")
    m = cfg.get("mpt", {})
    if "scale" in cfg.get("study", {}):
        _scale(cfg, cfg["study"]["scale"])
    if "n_agglomerates" in m and "target_mass_kg" in m:
        raise ParameterError("[mpt] give n_agglomerates or target_mass_kg, not both")
    if "threshold_N" in m and "threshold_stress_Pa" in m:
        raise ParameterError("[mpt] give threshold_stress_Pa (a stress, Pa) or threshold_N (a force, N), not both")
    return cfg


def _scale(cfg: dict, f: float) -> None:
    """A scaled study specimen, theory.md (48b): granule count (or mass) x f, cylinder diameter x
    sqrt(f), height, punch and threshold stress unchanged; the unscaled values are kept in
    ``[study] unscaled``.  A threshold given as a force would change meaning: refused."""
    if cfg["scenario"]["kind"] != "mpt":
        raise ParameterError("[study] scale applies to an mpt scenario only")
    m = cfg.setdefault("mpt", {})
    if "threshold_N" in m:
        raise ParameterError("[study] scale with [mpt] threshold_N: a force threshold does not scale with the "
                             "cylinder; give threshold_stress_Pa (Pa) instead")
    if "n_agglomerates" not in m and "target_mass_kg" not in m:
        m["target_mass_kg"] = D.MPT_TARGET_MASS
    d = m.get("cylinder_diameter_m", D.MPT_CYLINDER_DIAMETER)
    cfg["study"]["unscaled"] = {k: m[k] for k in ("n_agglomerates", "target_mass_kg") if k in m}
    cfg["study"]["unscaled"]["cylinder_diameter_m"] = d
    if "n_agglomerates" in m:
        m["n_agglomerates"] = max(1, int(round(f * m["n_agglomerates"])))
    else:
        m["target_mass_kg"] = f * m["target_mass_kg"]
    m["cylinder_diameter_m"] = d * math.sqrt(f)


#: TOML key -> constructor keyword, per section (absent keys take the constructors' defaults,
#: :mod:`dembpm.scenarios.defaults`)
KEYWORDS = {
    "simulation": {"seed": "seed", "dt_s": "dt", "threads": "threads", "backend": "backend", "outputs": "outputs",
                   "overlap_guard": "overlap_guard", "overlap_policy": "overlap_policy", "snapshots": "snapshots"},
    "spt": {"velocity_m_per_s": "velocity", "max_strain": "max_strain"},
    "mpt": {"n_agglomerates": "n_agglomerates", "target_mass_kg": "target_mass",
            "cylinder_diameter_m": "cylinder_diameter", "height_m": "height", "velocity_m_per_s": "velocity",
            "displacement_m": "displacement", "threshold_N": "threshold",
            "threshold_stress_Pa": "threshold_stress", "bed": "bed", "pour": "pour",
            "settled_fraction": "settled_fraction", "max_settle_time_s": "max_settle_time"},
}


def scenario_from(cfg: dict):
    """The SPT or MPT object described by a resolved configuration."""
    from .mpt import MPT
    from .spt import SPT
    p = get_preset(cfg["preset"]["name"], **cfg["preset"]["overrides"])
    kind = cfg["scenario"]["kind"]
    kw = {}
    g = cfg.get("granule", {})
    if "file" in g:
        from ..granules.external import load_external
        ext = load_external(g["file"], p, plates=g.get("plates", "preset"), materials=g.get("materials", "preset"))
        kw["granule"], p = ext.granule, ext.preset
        if ext.plates is not None:
            kw["plates"] = (ext.plates.base_z, ext.plates.punch_z)
            kw["velocity"] = ext.plates.punch_speed
    for section in ("simulation", kind):
        for key, value in cfg.get(section, {}).items():
            if key in KEYWORDS[section]:
                kw[KEYWORDS[section][key]] = value
    try:
        return (SPT if kind == "spt" else MPT)(p, **kw)
    except ParameterError as e:               # name the file's key, not the constructor's keyword
        msg = str(e)
        for section in ("simulation", kind):
            for key, word in KEYWORDS[section].items():
                if msg.startswith(word + " ") or msg.startswith(word + "="):
                    given = key in cfg.get(section, {})
                    raise ParameterError(f"[{section}] {key}" + ("" if given else " (not in the file: its default)")
                                         + f": {msg}") from None
        raise
