"""Calibration and sensitivity configuration files (TOML), validated before any work starts.

    [study]
    out = "results/calibration_lf"       # results folder
    store = "results/calibration_lf/evaluations.sqlite"   # default: <out>/evaluations.sqlite
    workers = 2                          # local processes (0: serial, in this process)
    scheduler = "tcp://host:8786"        # optional: a Dask cluster instead of local processes
    backend = "cuda"                     # optional: each round's SPTs as one batch on this machine's GPU;
                                         # "cpu-batch": the SPTs of one granule as lanes of one vectorised
                                         # loop on one core (groups of 8; ~1.1x one by one on an idle
                                         # core, slower with the other core busy: docs/performance.md)

    [preset]
    name = "LF"
    [preset.overrides]                   # any Preset.override key
    "structure.outer_diameter" = 2.28e-3

    [space]
    study = "LF"                         # a ready space: HF-A, HF-B, LF, uncoated (Tables 4, 5)
    log = true                           # search moduli and strains on a log scale
    parameters = ["E_poraver", "eb_poraver_poraver"]   # optional subset of the study space
    all = true                           # instead of study: every material parameter of the preset
                                         # (Fig. 6: 28 HF, 14 LF), ÷/×10 around its values
    [[space.parameter]]                  # and/or own parameters
    name = "mu_ps"
    keys = ["pair.poraver-steel.sliding_friction"]
    lo = 0.3
    hi = 0.9
    unit = "-"
    log = false

    [target]
    curve = "coated"                     # shipped (coated, uncoated) or a CSV file
    objective = "sse"                    # sse [N²] or nrmse [-]
    max_displacement_m = 6e-4            # optional: use the curve's points up to here
    post_crush = "zero"                  # simulated force after its crushing point: "zero" (as the
                                         # experimental average) or "raw"

    [spt]
    seed = 1
    velocity_m_per_s = 0.025             # default 0.025 (theory.md (55): equivalent to the study's 0.01)
    dt_s = "advised"                     # or a number [s]
    max_dt_s = 1e-7                      # "advised": but no larger than this (default 1e-7, theory (55));
                                         # "none": no cap
    outputs = 300
    max_strain = 0.3                     # optional (default: just past the last curve point)
    granules = 5                         # ensemble objective: mean J over the granules of seeds
                                         # seed … seed+4 (default 1: one granule)
    stop_at_crush = true                 # end each SPT where its crushing point is decided (J is the
                                         # full run's; default: on with post_crush = "zero")
    crush_margin = 0.1                   # rule (46)'s margin, fraction of the granule height

    [optimizer]
    method = "pso"                       # "pso" (the study's: options in [pso]) or "bayes"
    # "bayes" (theory.md (56)):
    seed = 0
    batch_size = 4                       # q points per round (default: fills the workers)
    initial_points = 20                  # Latin-hypercube design (default max(10·n, q))
    max_evaluations = 60                 # budget of points (default initial + 20·n)
    max_rounds = 50                      # optional
    ei_tolerance = 1e-3                  # stop: largest expected improvement (ln J) below this …
    stall_rounds = 3                     # … for this many rounds (and no better point)
    min_evaluations = 40                 # not before this many points (default initial + 10·n)
    start_from_preset = false            # first design point at the preset's values

    [uncertainty]
    intervals = true                     # an interval for every parameter (theory.md (58))
    check = true                         # evaluate points inside and outside each interval

    [pso]                                # MATLAB particleswarm options
    seed = 0
    swarm_size = 20                      # default min(100, 10·n)
    max_iterations = 30                  # default 200·n
    max_stall_iterations = 20
    function_tolerance = 1e-6
    objective_limit = -1e300
    max_evaluations = 600                # optional budget
    start_from_preset = false            # first particle at the preset's values
    inertia_range = [0.1, 1.1]
    self_weight = 1.49
    social_weight = 1.49
    min_neighbors_fraction = 0.25

    [sensitivity]
    method = "both"                      # oat, morris or both
    base = "preset"                      # or a table {parameter = value}
    factor = 10.0
    threshold = 0.05
    clip = false
    trajectories = 10
    levels = 4
    seed = 0
"""
from __future__ import annotations

import math
import os

from ..engine.batch import BATCH_BACKENDS
from .._validate import ParameterError, config_value, read_toml, sections
from ..scenarios import defaults as D
from .calibrate import METHODS

DEFAULT_CURVE = "coated"              # the study's calibration target

INF = math.inf
# key: (unit, lo, hi, type): type num | num0 | int | str | bool | dt | list | table | base | pair
SCHEMA = {
    "study": {"out": ("", None, None, "str"), "store": ("", None, None, "str"),
              "workers": ("processes", 0, 4096, "int"), "scheduler": ("", None, None, "str"),
              "backend": ("", None, None, "str")},
    "preset": {"name": ("", None, None, "str"), "overrides": ("", None, None, "table")},
    "space": {"study": ("", None, None, "str"), "log": ("", None, None, "bool"), "all": ("", None, None, "bool"),
              "parameters": ("", None, None, "list"), "parameter": ("", None, None, "plist")},
    "target": {"curve": ("", None, None, "str"), "objective": ("", None, None, "str"),
               "max_displacement_m": ("m", 0.0, INF, "num"), "post_crush": ("", None, None, "str")},
    "spt": {"seed": ("", 0, 2 ** 63 - 1, "int"), "velocity_m_per_s": ("m/s", 0.0, INF, "num"),
            "dt_s": ("s", 0.0, INF, "dt"), "max_dt_s": ("s", 0.0, INF, "cap"), "outputs": ("count", 2, 10 ** 7, "int"),
            "max_strain": ("-", 0.0, 0.95, "num"), "threads": ("count", 1, 64, "int"),
            "granules": ("count", 1, 10 ** 4, "int"), "stop_at_crush": ("", None, None, "bool"),
            "crush_margin": ("fraction of the granule height", 0.0, 1.0, "num0")},
    "optimizer": {"method": ("", None, None, "str"), "seed": ("", 0, 2 ** 63 - 1, "int"),
                  "batch_size": ("points", 1, 10 ** 6, "int"), "initial_points": ("points", 2, 10 ** 6, "int"),
                  "max_evaluations": ("points", 2, 10 ** 9, "int"), "max_rounds": ("rounds", 0, 10 ** 9, "int"),
                  "ei_tolerance": ("ln J", 0.0, INF, "num0"), "stall_rounds": ("rounds", 1, 10 ** 6, "int"),
                  "min_evaluations": ("points", 0, 10 ** 9, "int"),
                  "start_from_preset": ("", None, None, "bool")},
    "uncertainty": {"intervals": ("", None, None, "bool"), "check": ("", None, None, "bool")},
    "pso": {"seed": ("", 0, 2 ** 63 - 1, "int"), "swarm_size": ("particles", 2, 10 ** 6, "int"),
            "max_iterations": ("iterations", 0, 10 ** 9, "int"),
            "max_stall_iterations": ("iterations", 1, 10 ** 9, "int"),
            "function_tolerance": ("-", 0.0, INF, "num0"), "objective_limit": ("objective unit", -INF, INF, "num"),
            "max_evaluations": ("evaluations", 1, 10 ** 12, "int"), "start_from_preset": ("", None, None, "bool"),
            "inertia_range": ("-", None, None, "pair"), "self_weight": ("-", 0.0, INF, "num0"),
            "social_weight": ("-", 0.0, INF, "num0"), "min_neighbors_fraction": ("-", 0.0, 1.0, "num0")},
    "sensitivity": {"method": ("", None, None, "str"), "base": ("", None, None, "base"),
                    "factor": ("-", 1.0, INF, "num"), "threshold": ("-", 0.0, 1.0, "num"),
                    "clip": ("", None, None, "bool"), "trajectories": ("count", 2, 10 ** 6, "int"),
                    "levels": ("count", 2, 1000, "int"), "seed": ("", 0, 2 ** 63 - 1, "int")},
}


def _check(section, key, value):
    unit, lo, hi, typ = SCHEMA[section][key]
    where = f"[{section}] {key}"
    if typ == "list":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ParameterError(f"{where} must be a list of parameter names")
        return value
    if typ == "plist":
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ParameterError(f"{where}: use [[space.parameter]] tables (name, keys, lo, hi, unit, log)")
        return value
    if typ == "base":
        if value == "preset" or isinstance(value, dict):
            return value
        raise ParameterError(f'{where} must be "preset" or a table of parameter values')
    if typ == "cap":
        return None if value == "none" else config_value(where, value, unit, lo, hi, "num")
    if typ == "pair":
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise ParameterError(f"{where} = {value!r} must be two numbers [lo, hi]")
        return tuple(float(v) for v in value)
    return config_value(where, value, unit, lo, hi, typ)


def load(path: str) -> dict:
    """Read and validate a configuration file (relative curve paths: from the file's folder)."""
    return resolve(read_toml(path), os.path.dirname(os.path.abspath(path)))


def resolve(raw: dict, base_dir: str = ".") -> dict:
    cfg = sections(raw, SCHEMA, _check)
    for s in SCHEMA:
        cfg.setdefault(s, {})
    t = cfg["target"]
    if t.get("objective", "sse") not in ("sse", "nrmse"):
        raise ParameterError(f"[target] objective = {t['objective']!r} must be \"sse\" or \"nrmse\"")
    c = t.get("curve", DEFAULT_CURVE)
    if c not in ("coated", "uncoated") and not os.path.isabs(c):
        c = os.path.join(base_dir, c)
    t["curve"] = c
    om = cfg["optimizer"].get("method", "pso")
    if om not in METHODS:
        raise ParameterError(f"[optimizer] method = {om!r} must be one of {', '.join(repr(x) for x in METHODS)}")
    if om == "pso":
        extra = sorted(set(cfg["optimizer"]) - {"method"})
        if extra:
            raise ParameterError(f"[optimizer] {extra[0]} is an option of method = \"bayes\"; the PSO's options "
                                 "are in [pso]")
    m = cfg["sensitivity"].get("method", "both")
    if m not in ("oat", "morris", "both"):
        raise ParameterError(f"[sensitivity] method = {m!r} must be \"oat\", \"morris\" or \"both\"")
    if cfg["study"].get("scheduler") and "workers" in cfg["study"]:
        raise ParameterError("[study] give workers (local processes) or scheduler (Dask), not both")
    backend = cfg["study"].get("backend", "cpu")
    if backend not in BATCH_BACKENDS:
        raise ParameterError(f"[study] backend = {backend!r} must be one of {', '.join(BATCH_BACKENDS)}")
    if backend != "cpu" and ("workers" in cfg["study"] or cfg["study"].get("scheduler")):
        where = "this machine's GPU" if backend == "cuda" else "one core of this machine"
        raise ParameterError(f"[study] backend = {backend!r} runs each round as one batch on {where}: "
                             "give no workers or scheduler with it")
    build(cfg)                                   # builds every object: all values checked now
    return cfg


def build(cfg: dict) -> dict:
    """The objects a configuration describes: preset, space, curve, problem, PSO options."""
    from ..granules.presets import preset as get_preset
    from ..data.curves import curve as get_curve
    from .problem import SPTProblem
    from .pso import PSOOptions
    from .space import ParameterSpace, model_space, study_space
    p = get_preset(cfg["preset"].get("name", D.PRESET), **cfg["preset"].get("overrides", {}))
    sp = cfg["space"]
    params = []
    if "study" in sp and sp.get("all"):
        raise ParameterError("[space] give study (a Table 4/5 domain) or all = true (every material parameter), "
                             "not both")
    if "study" in sp or sp.get("all"):
        s = study_space(sp["study"], log=sp.get("log", True)) if "study" in sp else model_space(p)
        chosen = sp.get("parameters", s.names)
        params += [s[n] for n in chosen]
    elif "parameters" in sp:
        raise ParameterError("[space] parameters selects from a study space: give [space] study (or all = true) too")
    if "parameter" in sp:
        params += list(ParameterSpace.from_dict({"parameters": sp["parameter"]}))
    if not params:
        raise ParameterError("[space] give study = \"LF\" (etc.), all = true and/or [[space.parameter]] tables")
    space = ParameterSpace(params, sp.get("study", "all" if sp.get("all") else "custom"))
    cur = get_curve(cfg["target"].get("curve", DEFAULT_CURVE))
    if "max_displacement_m" in cfg["target"]:
        cur = cur.truncated(cfg["target"]["max_displacement_m"])
    keys = {"seed": "seed", "velocity_m_per_s": "velocity", "dt_s": "dt", "max_dt_s": "max_dt", "max_strain": "max_strain",
            "outputs": "outputs", "threads": "threads", "granules": "granules", "stop_at_crush": "stop_at_crush",
            "crush_margin": "crush_margin"}              # absent keys: SPTProblem's defaults
    kw = {keys[k]: v for k, v in cfg["spt"].items() if k in keys}
    for key, name in (("objective", "objective_kind"), ("post_crush", "post_crush")):
        if key in cfg["target"]:
            kw[name] = cfg["target"][key]
    problem = SPTProblem(p, space, cur, name=cfg["study"].get("out", ""), **kw)
    o = {k: v for k, v in cfg["pso"].items() if k not in ("seed", "start_from_preset")}
    opts = PSOOptions(**o)
    sens = cfg["sensitivity"]
    if isinstance(sens.get("base"), dict):
        space.search(sens["base"])                # names and numbers checked
    bayes = None
    if cfg["optimizer"].get("method", "pso") == "bayes":
        from .bayes import BayesOptions
        bo = {k: v for k, v in cfg["optimizer"].items() if k not in ("method", "seed", "start_from_preset")}
        bayes = BayesOptions(**bo)
        bayes.resolved(len(space))                # a budget below the initial design: refused now
    return {"preset": p, "space": space, "curve": cur, "problem": problem, "pso": opts, "bayes": bayes}


def optimizer_options(cfg: dict, objs: dict, parallel: int):
    """(options, seed, start_from_preset) of the configured method; "bayes" without a
    batch_size gets the points that fill ``parallel`` workers (an ensemble point is K runs)."""
    if cfg["optimizer"].get("method", "pso") == "pso":
        return objs["pso"], cfg["pso"].get("seed", 0), cfg["pso"].get("start_from_preset", False)
    from dataclasses import replace
    o = objs["bayes"]
    if "batch_size" not in cfg["optimizer"]:
        k = getattr(objs["problem"], "granules", 1)
        o = replace(o, batch_size=max(1, -(-int(parallel) // int(k))))
        o.resolved(len(objs["space"]))
    return o, cfg["optimizer"].get("seed", 0), cfg["optimizer"].get("start_from_preset", False)
