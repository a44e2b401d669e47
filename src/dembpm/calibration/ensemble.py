"""Ensembles of SPTs: N random granules of one preset (seeds ``seed … seed + N − 1``, optionally
outer diameters drawn uniformly in a range), run through the calibration's executors and the
evaluation store, summarised as the study summarises its spread of experiments.

* :class:`SPTMemberProblem` — one member's run: its values are ``{"granule_seed": s}`` (and
  ``"outer_diameter_m"`` when drawn); the store key holds them, so an ensemble run again with
  the same settings serves every finished member and computes only the missing ones (Ctrl-C,
  ``kill``, a lost worker); ``runs_folder`` set: each member writes its complete results folder
  (series, summary, HDF5) as it finishes.
* :func:`members` — the members' values; member *k* depends only on ``seed + k`` (and the
  range), not on N: a larger ensemble extends a smaller one.
* :func:`run_ensemble` → :class:`EnsembleResult` — per-member table, statistics (theory.md (54):
  mean, sample standard deviation, min, max over the members that have the value) of crushing force and
  displacement, stiffness and energy; the force band on a common displacement grid (mean ± sd,
  min–max envelope, the number of members that reach each point).
* :meth:`EnsembleResult.write` — ``ensemble_summary.json``, ``members.csv``, ``band.csv`` and
  ``band.png`` (the members, the band and the study's averaged experimental curve).

Member runs are single-threaded by default: the ensemble's parallelism is across members.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from .. import _validate as V
from ..granules.presets import Preset, preset as get_preset
from ..provenance import code_digest
from ..scenarios import defaults as D
from .evaluator import Evaluator

#: per-member quantities that the ensemble summarises (summary key -> unit)
STATISTICS = {"crushing_force_N": "N", "crushing_displacement_m": "m", "stiffness_N_per_m": "N/m",
              "energy_absorbed_J": "J"}
#: per-member summary values kept in the store and in members.csv
MEMBER_KEYS = ("crushing_force_N", "crushing_displacement_m", "crushing_rule", "crushing_point_found",
               "stiffness_N_per_m", "energy_absorbed_J", "broken_bonds", "n_particles", "n_bonds",
               "granule_height_m", "steps", "dt_s", "wall_time_s", "quasi_static_ratio")
BAND_POINTS = 200                 # points of the common displacement grid
_DIAMETER_STREAM = 0xD1A          # seeds the diameter draw of a member: (member seed, this tag)


def member_folder(seed: int) -> str:
    return f"seed_{int(seed):04d}"


def check_no_foreign_members(runs_folder: str, n: int, seed: int) -> None:
    """Refuse an ensemble whose ``runs/`` already holds member folders of another ensemble (seeds
    outside ``seed … seed + n − 1``): they would sit beside this one's as if they belonged to it.
    The same ensemble resumed, or a larger one extending it, passes."""
    if not os.path.isdir(runs_folder):
        return
    ours = {member_folder(seed + k) for k in range(n)}
    foreign = sorted(f for f in os.listdir(runs_folder) if f.startswith("seed_") and f not in ours)
    if foreign:
        raise V.ParameterError(f"--out: {runs_folder} holds {len(foreign)} member folder(s) of another ensemble "
                             f"({', '.join(foreign[:3])}{' …' if len(foreign) > 3 else ''}), not members of this one "
                             f"(seeds {seed} … {seed + n - 1}); give a new --out, or remove them")


def draw_diameter(seed: int, diameter_range) -> float:
    """The outer diameter [m] of the member of ``seed``: uniform in ``diameter_range``."""
    lo, hi = diameter_range
    return float(np.random.default_rng([int(seed), _DIAMETER_STREAM]).uniform(lo, hi))


def members(n: int, seed: int = D.SEED, diameter_range=None) -> list:
    """The values of the ``n`` members: ``{"granule_seed": seed + k}`` (+ ``"outer_diameter_m"``)."""
    n = V.integer("ensemble", n, 1)
    seed = V.integer("seed", seed, 0)
    out = []
    for k in range(n):
        v = {"granule_seed": float(seed + k)}
        if diameter_range is not None:
            v["outer_diameter_m"] = draw_diameter(seed + k, diameter_range)
        out.append(v)
    return out


def check_diameter_range(diameter_range):
    """(lo, hi) [m], 0 < lo ≤ hi, or None."""
    if diameter_range is None:
        return None
    try:
        lo, hi = (float(x) for x in diameter_range)
    except (TypeError, ValueError):
        raise V.ParameterError(f"--diameter-range {diameter_range!r} must be two diameters LO HI in m") from None
    lo = V.number("--diameter-range LO", lo, "m", 0.0, 0.1, lo_open=True)
    hi = V.number("--diameter-range HI", hi, "m", lo, 0.1)
    return (lo, hi)


def check_buildable(problem, diameter_range):
    """Refuse, before any run, a diameter range that the preset's structure cannot build."""
    for d in (diameter_range or ()):
        try:
            problem.member_preset({"outer_diameter_m": d})
        except V.ParameterError as e:
            raise V.ParameterError(f"--diameter-range {d:g} m: preset {problem.preset.name} cannot build it: {e}") \
                from None


class SPTMemberProblem:
    """One ensemble member: the SPT of the granule of ``values["granule_seed"]`` (outer diameter
    ``values["outer_diameter_m"]`` when given) with the ensemble's preset and settings."""

    seed = 0                        # the store key's seed slot; the member's seed is one of its values

    def __init__(self, preset, *, velocity: float = D.SPT_VELOCITY, max_strain: float = D.SPT_MAX_STRAIN,
                 dt=None, outputs: int = D.OUTPUTS, threads: int = 1, overlap_guard: float = D.OVERLAP_GUARD,
                 runs_folder: str | None = None):
        self.preset = preset if isinstance(preset, Preset) else get_preset(preset)
        self.velocity = V.number("velocity", velocity, "m/s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.max_strain = V.number("max_strain", max_strain, "-", 0.0, 0.95, lo_open=True)
        self.dt = None if dt is None else V.number("dt", dt, "s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.outputs = V.integer("outputs", outputs, 2)
        self.threads = V.integer("threads", threads, 1)
        self.overlap_guard = V.number("overlap_guard", overlap_guard, "fraction of the smaller radius", 0.0, 1.0,
                                      lo_open=True)
        self.runs_folder = runs_folder

    def describe(self) -> dict:
        return {"problem": "SPT-ensemble-member", "dembpm": __version__, "code": code_digest(),
                "preset": self.preset.to_dict(), "velocity_m_per_s": self.velocity, "max_strain": self.max_strain,
                "dt_s": self.dt if self.dt is not None else "advised", "outputs": self.outputs,
                "overlap_guard": self.overlap_guard}

    def fingerprint(self) -> str:
        """Everything that determines a member's run except its values (not the threads, not where
        it writes)."""
        return hashlib.sha256(json.dumps(self.describe(), sort_keys=True, default=str).encode()).hexdigest()[:24]

    def member_preset(self, values: dict) -> Preset:
        d = values.get("outer_diameter_m")
        return self.preset if d is None else self.preset.override(**{"structure.outer_diameter": float(d)})

    def scenario(self, values: dict):
        from ..scenarios.spt import SPT
        return SPT(self.member_preset(values), seed=int(values["granule_seed"]), velocity=self.velocity,
                   max_strain=self.max_strain, dt=self.dt, outputs=self.outputs, threads=self.threads,
                   overlap_guard=self.overlap_guard, snapshots=0)

    def evaluate(self, values: dict) -> dict:
        return self.outcome(values, self.scenario(values).run())

    def outcome(self, values: dict, r) -> dict:
        """The member's evaluation from the result ``r`` of its SPT (run alone or in a batch)."""
        if self.runs_folder is not None:
            r.config["ensemble_member"] = {k: v for k, v in values.items()}
            r.write(os.path.join(self.runs_folder, member_folder(int(values["granule_seed"]))))
        s = r.series
        curve = {"displacement_m": [float(x) for x in s["displacement_m"]],
                 "force_N": [float(x) for x in s["punch_force_N"]],
                 "active_bonds": [int(b) for b in s["active_bonds"]]}
        summary = {k: r.summary.get(k) for k in MEMBER_KEYS}
        summary["outer_diameter_m"] = self.member_preset(values).structure.outer_diameter
        return {"objective": math.nan, "summary": summary, "curve": curve}


def statistics(values) -> dict:
    """n, mean, sample sd (None below 2 values), min, max of the finite numbers in ``values``."""
    x = np.array([v for v in values if v is not None and np.isfinite(v)], float)
    if len(x) == 0:
        return {"n": 0, "mean": None, "sd": None, "min": None, "max": None}
    return {"n": int(len(x)), "mean": float(np.mean(x)), "sd": float(np.std(x, ddof=1)) if len(x) > 1 else None,
            "min": float(np.min(x)), "max": float(np.max(x))}


def band(curves, points: int = BAND_POINTS) -> dict:
    """The force band of ``curves`` (dicts with displacement_m, force_N) on a common grid from 0 to
    the longest travel: at each point the members whose run reaches it (``n_members``), their
    mean, sample sd, min and max force (linear interpolation of each member's record, from
    F = 0 at displacement 0)."""
    if not curves:
        return {k: np.zeros(0) for k in ("displacement_m", "n_members", "mean_force_N", "sd_force_N",
                                         "min_force_N", "max_force_N")}
    umax = max(float(np.max(c["displacement_m"])) for c in curves)
    u = np.linspace(0.0, umax, points)
    F = np.stack([np.interp(u, *_from_zero(c), left=np.nan, right=np.nan) for c in curves])
    n = np.sum(np.isfinite(F), axis=0)
    with np.errstate(invalid="ignore"):
        masked = np.ma.masked_invalid(F)
        mean = masked.mean(axis=0).filled(np.nan)
        sd = masked.std(axis=0, ddof=1).filled(np.nan) if len(curves) > 1 else np.full(points, np.nan)
        lo, hi = masked.min(axis=0).filled(np.nan), masked.max(axis=0).filled(np.nan)
    sd = np.where(n > 1, sd, np.nan)
    return {"displacement_m": u, "n_members": n.astype(np.int64), "mean_force_N": mean, "sd_force_N": sd,
            "min_force_N": lo, "max_force_N": hi}


def _from_zero(c):
    """A member's record from displacement 0, where the punch starts touching the granule (F = 0):
    the series holds output intervals from the first one on."""
    u, F = np.asarray(c["displacement_m"], float), np.asarray(c["force_N"], float)
    if len(u) and u[0] > 0.0:
        u, F = np.concatenate([[0.0], u]), np.concatenate([[0.0], F])
    return u, F


@dataclass
class EnsembleResult:
    preset: str
    config: dict
    members: list                   # one dict per member: seed, diameter, status, summary values
    curves: list                    # the members' curves (ok members), in member order
    computed: int = 0
    served: int = 0
    warnings: list = field(default_factory=list)

    @property
    def ok(self) -> list:
        return [m for m in self.members if m["status"] == "ok"]

    def statistics(self) -> dict:
        return {k: {"unit": u, **statistics([m.get(k) for m in self.ok])} for k, u in STATISTICS.items()}

    def band(self) -> dict:
        return band(self.curves)

    def summary(self) -> dict:
        return {"kind": "SPT-ensemble", "preset": self.preset, "members": len(self.members), "ok": len(self.ok),
                "failed": len(self.members) - len(self.ok), "computed": self.computed, "served": self.served,
                "statistics": self.statistics(), "warnings": self.warnings, "config": self.config}

    def write(self, folder: str) -> dict:
        from ..io.atomic import write_text
        from ..io.jsontext import json_text
        os.makedirs(folder, exist_ok=True)
        paths = {"summary": os.path.join(folder, "ensemble_summary.json"),
                 "members": os.path.join(folder, "members.csv"), "band": os.path.join(folder, "band.csv"),
                 "plot": os.path.join(folder, "band.png")}
        write_text(paths["summary"], json_text(self.summary(), indent=2))
        cols = ["granule_seed", "outer_diameter_m", "status", *MEMBER_KEYS, "folder", "source", "error"]
        lines = [",".join(cols)]
        for m in self.members:
            lines.append(",".join(_cell(m.get(c)) for c in cols))
        write_text(paths["members"], "\n".join(lines) + "\n")
        b = self.band()
        bl = [",".join(b)]
        for row in zip(*b.values()):
            bl.append(",".join(_cell(v) for v in row))
        write_text(paths["band"], "\n".join(bl) + "\n")
        band_plot(self, paths["plot"])
        return paths


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else repr(float(v))
    s = str(v)
    return '"' + s.replace('"', "'") + '"' if ("," in s or '"' in s) else s


def band_plot(result: EnsembleResult, path: str, experiment: str = "auto") -> str:
    """Force against displacement: each member (thin), the min–max envelope, mean ± sd, the
    crushing points and the study's averaged experimental curve."""
    from ..io.atomic import pyplot, save_png
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 4.4))
    b = result.band()
    u = b["displacement_m"] * 1e3
    for k, c in enumerate(result.curves):
        ax.plot(np.asarray(c["displacement_m"]) * 1e3, c["force_N"], "-", color="0.75", lw=0.6,
                label="members" if k == 0 else None)
    if len(u):
        ax.fill_between(u, b["min_force_N"], b["max_force_N"], color="C0", alpha=0.15, lw=0,
                        label="min–max envelope")
        ok = np.isfinite(b["sd_force_N"])
        ax.fill_between(u[ok], (b["mean_force_N"] - b["sd_force_N"])[ok], (b["mean_force_N"] + b["sd_force_N"])[ok],
                        color="C0", alpha=0.35, lw=0, label="mean ± sd")
        ax.plot(u, b["mean_force_N"], "C0-", lw=1.8, label=f"mean of {len(result.curves)} granules")
    cps = [(m["crushing_displacement_m"], m["crushing_force_N"]) for m in result.ok
           if m.get("crushing_point_found") and m.get("crushing_force_N") is not None]
    if cps:
        ax.plot([c[0] * 1e3 for c in cps], [c[1] for c in cps], "C3.", ms=5, label="crushing points")
    from ..scenarios.plots import plot_experiment
    plot_experiment(ax, experiment, result.preset)
    st = result.statistics()["crushing_force_N"]
    if st["mean"] is not None:
        sd = f" ± {st['sd']:.2f}" if st["sd"] is not None else ""
        ax.set_title(f"{result.preset}: crushing force {st['mean']:.2f}{sd} N (n = {st['n']})", fontsize=10)
    ax.set_xlabel("punch displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def run_ensemble(problem: SPTMemberProblem, n: int, seed: int = D.SEED, diameter_range=None, executor=None,
                 store=None, *, workers_write: bool = True, stop_after: int | None = None,
                 progress=None) -> EnsembleResult:
    """Run the ``n`` members through ``executor`` with ``store`` (resumable) and gather them.
    Raises :class:`~dembpm.errors.Interrupted` when stopped (finished members are stored)."""
    diameter_range = check_diameter_range(diameter_range)
    values = members(n, seed, diameter_range)
    check_buildable(problem, diameter_range)
    ev = Evaluator(problem, executor, store, workers_write=workers_write, stop_after=stop_after, progress=progress)
    records = ev.evaluate(values)
    rows, curves, warnings = [], [], []
    for v, rec in zip(values, records):
        s = int(v["granule_seed"])
        row = {"granule_seed": s, "outer_diameter_m": rec.summary.get("outer_diameter_m",
                                                                      v.get("outer_diameter_m")),
               "status": rec.status, "error": rec.error, "source": rec.source, "folder": member_folder(s)}
        row.update({k: rec.summary.get(k) for k in MEMBER_KEYS})
        rows.append(row)
        if rec.status == "ok":
            curves.append(rec.curve)
            if rec.summary.get("crushing_force_N") is None:
                warnings.append(f"seed {s}: the punch never loaded the granule; no crushing values")
            elif not rec.summary.get("crushing_point_found"):
                warnings.append(f"seed {s}: no crushing point found; its largest force is its crushing value "
                                "(crushing_rule 'maximum')")
        else:
            warnings.append(f"seed {s}: the run failed ({rec.error}); it is left out of the statistics")
        if problem.runs_folder is not None and rec.status == "ok":
            _ensure_member_folder(problem.runs_folder, s, rec)
    config = {"scenario": "SPT-ensemble", "preset": problem.preset.name, "ensemble": len(values), "seed": seed,
              "diameter_range_m": list(diameter_range) if diameter_range else None,
              "velocity_m_per_s": problem.velocity, "max_strain": problem.max_strain,
              "dt_s": problem.dt if problem.dt is not None else "advised", "outputs": problem.outputs,
              "overlap_guard": problem.overlap_guard, "fingerprint": ev.fingerprint,
              "preset_values": problem.preset.to_dict()}
    return EnsembleResult(problem.preset.name, config, rows, curves, ev.computed, ev.served, warnings)


def _ensure_member_folder(runs_folder: str, seed: int, rec):
    """A member served from the store whose folder is missing (another --out, a remote worker):
    its summary and curve from the store record."""
    from ..io.atomic import write_text
    from ..io.jsontext import json_text
    folder = os.path.join(runs_folder, member_folder(seed))
    if os.path.isfile(os.path.join(folder, "summary.json")):
        return
    os.makedirs(folder, exist_ok=True)
    c = rec.curve
    text = "displacement_m,punch_force_N,active_bonds\n" + "".join(
        f"{u!r},{F!r},{b}\n" for u, F, b in zip(c["displacement_m"], c["force_N"], c["active_bonds"]))
    write_text(os.path.join(folder, "series.csv"), text)
    write_text(os.path.join(folder, "summary.json"),
               json_text({"kind": "SPT", "summary": rec.summary, "config": {"from_store": rec.key}}, indent=2))
