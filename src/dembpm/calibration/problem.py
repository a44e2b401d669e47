"""Calibration problems: what one evaluation computes.  A problem knows its parameter space and
how to evaluate a point; it knows nothing about the optimiser or where it runs.

Interface (duck-typed, picklable so that a process pool or a Dask worker can run it):

* ``space`` — a :class:`~dembpm.calibration.space.ParameterSpace`;
* ``seed`` — the seed recorded with every evaluation;
* ``fingerprint()`` — a digest of everything that determines a result (for an SPT: preset,
  parameter mapping, scenario settings, granule, dembpm version): the store serves a point
  only to a problem with the same fingerprint;
* ``score(record)`` (optional) — the objective of a stored run for this problem (an SPT
  problem re-scores the stored curve, so a new target curve or objective reuses the runs);
* ``evaluate(values) -> dict(objective, summary, curve)`` — raises on a failed run.
"""
from __future__ import annotations

import hashlib
import json
import math

import numpy as np

from ..provenance import code_digest  # noqa: F401  (part of the problem's fingerprint)
from .. import __version__
from .. import _validate as V
from ..granules.presets import Preset, preset as get_preset
from ..data.curves import Curve
from ..scenarios import defaults as D
from .objective import OBJECTIVES, objective
from .space import ParameterSpace

_GRANULES: dict = {}      # per process: (structure, seed) -> Agglomerate (geometry only)


def _granule(preset: Preset, seed: int):
    from ..granules.agglomerate import generate
    key = (repr(preset.structure), int(seed))
    g = _GRANULES.get(key)
    if g is None:
        g = _GRANULES[key] = generate(preset, seed=seed)
    return g


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:24]


class SPTProblem:
    """Fit SPT force–displacement curves: each evaluation builds the preset with the point's
    values, runs a single-particle compression test on the granule of ``seed`` (its geometry is
    built once per process and reused: parameters change materials, not the packing) and
    scores the punch force against ``curve`` at its displacement points.

    ``max_strain`` [-]: punch travel / granule height; default: just past the curve's last
    point (or 0.35 without a curve).  ``velocity`` [m/s], ``dt`` [s] (None: the advisor's step
    for each point — stiffer points get smaller steps — but no larger than ``max_dt`` [s]; None:
    no cap), ``outputs``: recorded points.  The defaults of velocity and max_dt (25 mm/s, 1e-7 s)
    are the cheapest setting found equivalent to the study's (10 mm/s, 5e-8 s), theory.md (55).

    ``post_crush``: how the simulated force after the simulated crushing point is scored.  The
    study's averaged experimental curve is 0 after the crush (the particle has failed; the
    test is over), so by default (``"zero"``) the simulated curve gets the same treatment: 0
    beyond its crushing point (:func:`~dembpm.scenarios.analysis.crushing_point`: a force drop,
    or the onset of a bond collapse that takes ≥ 5 % of the bonds; a curve with neither is
    scored raw).  ``"raw"`` scores the simulated punch force as it is — then debris
    compacted under the punch keeps carrying load where the experiment reads 0, and a fit
    that includes the post-crush points can prefer granules whose bonds break at once.
    The stored curve is always the raw one.

    ``stop_at_crush`` (default: on with ``post_crush = "zero"``): each SPT ends at the output
    where rule (46) decides its crushing point — nothing after it changes J (the scored force
    is 0 there, and no later point can move the crushing point), so J is the full run's
    (tested) at a fraction of the cost (a granule whose bonds all break at once stops within
    the first outputs).  The stored curve then ends there; the setting is part of the
    fingerprint.  ``crush_margin`` [fraction of the granule height]: rule (46)'s margin.

    ``granules`` = K > 1: the ensemble objective, theory.md (53) — a point is scored by the mean of J over the
    K granules of seeds ``seed, seed + 1, …, seed + K − 1`` (fixed, so the objective stays
    deterministic).  Each granule is a member problem (:attr:`members`: this problem with one
    seed, whose runs are the very records a single-granule calibration of that seed stores); the
    evaluator runs all K·points of a batch through the executor at once and :meth:`combine`
    averages them.  A default ``max_strain`` is resolved per member (just past the curve for that
    granule's height)."""

    def __init__(self, preset, space: ParameterSpace, curve: Curve | None = None, *, objective_kind: str = "sse",
                 seed: int = D.SEED, velocity: float = D.CALIBRATION_VELOCITY, dt=None,
                 max_dt: float | None = D.CALIBRATION_MAX_DT, max_strain: float | None = None,
                 outputs: int = 300, threads: int = 1, granule=None, name: str = "",
                 post_crush: str = "zero", granules: int = 1, stop_at_crush: bool | None = None,
                 crush_margin: float = D.SPT_CRUSH_MARGIN):
        self.preset = preset if isinstance(preset, Preset) else get_preset(preset)
        if not isinstance(space, ParameterSpace):
            raise V.ParameterError("space must be a ParameterSpace")
        self.space = space
        space.apply(self.preset, space.from_preset(self.preset))      # every key exists in the preset
        if curve is not None and not isinstance(curve, Curve):
            raise V.ParameterError("curve must be a Curve (dembpm.data.curves.curve(...))")
        self.curve = curve
        if objective_kind not in OBJECTIVES:
            raise V.ParameterError(f"objective must be one of {OBJECTIVES}, got {objective_kind!r}")
        self.objective_kind = objective_kind
        if post_crush not in POST_CRUSH:
            raise V.ParameterError(f"post_crush must be one of {POST_CRUSH}, got {post_crush!r}")
        self.post_crush = post_crush
        if stop_at_crush is None:
            stop_at_crush = post_crush == "zero"
        if not isinstance(stop_at_crush, bool):
            raise V.ParameterError(f"stop_at_crush = {stop_at_crush!r} must be true or false")
        if stop_at_crush and post_crush != "zero":
            raise V.ParameterError('stop_at_crush = true needs post_crush = "zero": with "raw" the force after the '
                                   "crushing point counts in J")
        self.stop_at_crush = stop_at_crush
        self.crush_margin = V.number("crush_margin", crush_margin, "fraction of the granule height", 0.0, math.inf)
        self.seed = V.integer("seed", seed, 0)
        self.velocity = V.number("velocity", velocity, "m/s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.dt = None if dt is None else V.number("dt", dt, "s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.max_dt = None if max_dt is None else V.number("max_dt", max_dt, "s", 0.0, math.inf, lo_open=True,
                                                            hi_open=True)
        self.outputs = V.integer("outputs", outputs, 2)
        self.threads = V.integer("threads", threads, 1)
        self.granule = granule
        self.name = name
        self.granules = V.integer("granules", granules, 1)
        if self.granules > 1 and granule is not None:
            raise V.ParameterError(f"granules = {self.granules}: an ensemble objective draws its own granules "
                                   "(seeds); it cannot use one given granule")
        g = self._granule()
        self.height = g.height
        self._max_strain_given = max_strain          # members resolve a default for their own granule
        if max_strain is None:
            max_strain = (1.02 * float(curve.displacement_m[-1]) / self.height) if curve is not None else D.SPT_MAX_STRAIN
        self.max_strain = V.number("max_strain", max_strain, "-", 0.0, 0.95, lo_open=True)
        if curve is not None and self.max_strain * self.height < curve.displacement_m[-1]:
            raise V.ParameterError(f"max_strain = {self.max_strain:g}: the punch travel "
                                   f"{self.max_strain * self.height * 1e3:.4f} mm stops short of the curve's "
                                   f"last point {curve.displacement_m[-1] * 1e3:.4f} mm")

    def _granule(self):
        return self.granule if self.granule is not None else _granule(self.preset, self.seed)

    @property
    def ensemble_seeds(self) -> list:
        return [self.seed + k for k in range(self.granules)]

    @property
    def members(self):
        """None for one granule; else one single-granule problem per ensemble seed (same
        settings)."""
        if self.granules == 1:
            return None
        if getattr(self, "_members", None) is None:
            self._members = [SPTProblem(self.preset, self.space, self.curve, objective_kind=self.objective_kind,
                                        seed=s, velocity=self.velocity, dt=self.dt, max_dt=self.max_dt,
                                        max_strain=self._max_strain_given,
                                        outputs=self.outputs, threads=self.threads, name=self.name,
                                        post_crush=self.post_crush, stop_at_crush=self.stop_at_crush,
                                        crush_margin=self.crush_margin) for s in self.ensemble_seeds]
        return self._members

    def __getstate__(self):                 # members are rebuilt where needed, not shipped to workers
        d = dict(self.__dict__)
        d.pop("_members", None)
        return d

    def combine(self, values: dict, records: list, key: str):
        """One point's record from its members' runs: the mean objective (+inf when a member
        failed), each member's objective and summary, the mean of the numeric summary values,
        and the members' curves (``curve["members"]``) next to their mean force on the first
        member's displacement points."""
        from .store import Record
        ok = all(r.status == "ok" for r in records)
        J = [float(r.objective) for r in records]
        objective = float(np.mean(J)) if ok else math.inf
        summary = {"granules": len(records), "objective_members": J,
                   "objective_sd": float(np.std(J, ddof=1)) if ok and len(J) > 1 else None,
                   "members": [{"seed": r.seed, "status": r.status, **r.summary} for r in records]}
        if ok:
            for name in records[0].summary:
                vals = [r.summary.get(name) for r in records]
                if all(isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None for v in vals):
                    summary[name] = float(np.mean(vals))
        curve = {}
        if ok and records[0].curve:
            u = np.asarray(records[0].curve["displacement_m"], float)
            F = [np.interp(u, np.asarray(r.curve["displacement_m"], float), np.asarray(r.curve["force_N"], float),
                           right=np.nan) for r in records]
            curve = {"displacement_m": u.tolist(), "force_N": np.nanmean(np.stack(F), axis=0).tolist(),
                     "members": [r.curve for r in records]}
        return Record(key=key, problem=self.fingerprint(), params=dict(values), seed=self.seed, objective=objective,
                      status="ok" if ok else "failed",
                      error="; ".join(f"seed {r.seed}: {r.error}" for r in records if r.status != "ok"),
                      summary=summary, curve=curve, wall_time_s=float(sum(r.wall_time_s for r in records)),
                      worker=",".join(sorted({r.worker for r in records})),
                      finished_at=max(r.finished_at for r in records),
                      source="store" if all(r.source == "store" for r in records) else "computed")

    def describe(self) -> dict:
        g = self._granule()
        return {"problem": "SPT", "name": self.name, "dembpm": __version__, "code": code_digest(),
                "preset": self.preset.to_dict(),
                "space": self.space.to_dict(),
                "curve": None if self.curve is None else {"name": self.curve.name, "digest": self.curve.digest(),
                                                          "points": len(self.curve.displacement_m)},
                "objective": self.objective_kind, "post_crush": self.post_crush, "seed": self.seed,
                "velocity_m_per_s": self.velocity,
                "dt_s": self.dt if self.dt is not None else "advised", "max_strain": self.max_strain,
                **({"max_dt_s": self.max_dt} if self.dt is None and self.max_dt is not None else {}),
                "outputs": self.outputs, "threads": self.threads, "stop_at_crush": self.stop_at_crush,
                "crush_margin": self.crush_margin,
                **({"ensemble_seeds": self.ensemble_seeds} if self.granules > 1 else {}),
                "granule": {"n_particles": len(g), "n_bonds": g.n_bonds, "height_m": self.height,
                            "digest": hashlib.sha256(g.position.tobytes() + g.radius.tobytes()
                                                     + g.bond_i.tobytes() + g.bond_j.tobytes()).hexdigest()[:16]}}

    def fingerprint(self) -> str:
        """What determines the *simulation*: preset, parameter names → preset fields, SPT
        settings (the early stop and the crushing margin included: they decide where a stored
        curve ends), granule, dembpm version and the digest of the simulation code.  Not the thread count (results are bitwise the same
        on any), nor the bounds, the target curve or the objective: stored runs are re-scored
        (:meth:`score`), so a new target, objective or narrower domain reuses them."""
        d = self.describe()
        for k in ("name", "threads", "curve", "objective", "post_crush"):
            d.pop(k)
        d["space"] = {p.name: list(p.keys) for p in self.space}
        return _digest(d)

    def score(self, record) -> float:
        """The objective of a stored run against this problem's target (a failed run keeps +inf;
        an ensemble's record: the mean over its members' curves)."""
        if record.status != "ok":
            return record.objective
        if "members" in record.curve:
            return float(np.mean([self._objective(c) for c in record.curve["members"]]))
        return self._objective(record.curve)

    def noise_level(self, record) -> float | None:
        """The noise level of J at a point (theory.md (57)): Σᵢ s²(xᵢ), the sample variance over
        the ensemble's granules of their scored force at each target point — the J that even the
        true parameters would leave.  None for one granule, a failed point or no target."""
        from .objective import simulated_at
        if record is None or record.status != "ok" or self.curve is None or "members" not in record.curve:
            return None
        F = []
        for m, c in zip(self.members, record.curve["members"]):
            u = np.asarray(c["displacement_m"], float)
            F.append(simulated_at(*m.scored_curve(u, c["force_N"], c.get("active_bonds"), c.get("initial_bonds")),
                                  self.curve.displacement_m))
        return float(np.sum(np.var(np.array(F), axis=0, ddof=1)))

    def target_sum_of_squares(self) -> float | None:
        """Σᵢ F_exp(xᵢ)² [N²]: the J of a granule that carries no load."""
        return None if self.curve is None else float(np.sum(self.curve.force_N ** 2))

    def _objective(self, curve: dict) -> float:
        if self.curve is None or not curve:
            return math.nan
        u, F = self.scored_curve(curve["displacement_m"], curve["force_N"], curve.get("active_bonds"),
                                 curve.get("initial_bonds"))
        return objective(self.curve, u, F, self.objective_kind)

    def scenario(self, values: dict):
        from ..scenarios.spt import SPT
        p = self.space.apply(self.preset, values)
        return SPT(p, seed=self.seed, velocity=self.velocity, max_strain=self.max_strain, dt=self.dt,
                   outputs=self.outputs, threads=self.threads, granule=self._granule(), snapshots=0,
                   crush_margin=self.crush_margin, stop_at_crush=self.stop_at_crush, max_dt=self.max_dt)

    def crush_rule(self) -> dict:
        """The arguments of rule (46) for this problem's granule (its margin in m)."""
        return {"margin": self.crush_margin * self.height}

    def evaluate(self, values: dict) -> dict:
        return self.outcome(values, self.scenario(values).run())

    def outcome(self, values: dict, r) -> dict:
        """The evaluation of ``values`` from the result ``r`` of its SPT (run alone or in a batch)."""
        s = r.series
        u, F = s["displacement_m"], s["punch_force_N"]
        keep = ("crushing_force_N", "crushing_displacement_m", "crushing_rule", "stiffness_N_per_m",
                "energy_absorbed_J", "energy_to_crush_J", "broken_bonds", "n_particles", "n_bonds", "steps", "dt_s",
                "wall_time_s", "quasi_static_ratio", "stopped_at_crush", "travel_m")
        curve = {"displacement_m": [float(x) for x in u], "force_N": [float(x) for x in F],
                 "active_bonds": [int(b) for b in s["active_bonds"]], "initial_bonds": int(r.summary["n_bonds"])}
        return {"objective": self._objective(curve), "summary": {k: r.summary[k] for k in keep}, "curve": curve}

    def scored_force(self, u, F, bonds=None, initial_bonds=None) -> np.ndarray:
        """The simulated force as the objective sees it (``post_crush``) at the stored points
        ``u``: with ``"zero"``, 0 beyond the crushing point that
        :func:`~dembpm.scenarios.analysis.crushing_point` finds in the stored curve, its
        active-bond series and the bonds at the start."""
        return self._scored(u, F, bonds, initial_bonds)[0]

    def scored_curve(self, u, F, bonds=None, initial_bonds=None) -> tuple[np.ndarray, np.ndarray]:
        """The curve the objective interpolates (theory.md (50)): the scored force of
        :meth:`scored_force`, from the origin (no load before the punch moves), and — when a
        crush was decided — 0 beyond the simulated travel too (a run that stopped at its
        crush, even at its first output, carries nothing further on)."""
        u = np.asarray(u, float)
        Fs, decided = self._scored(u, F, bonds, initial_bonds)
        if len(u) and u[0] > 0.0:
            u, Fs = np.concatenate(([0.0], u)), np.concatenate(([0.0], Fs))
        if decided and len(u) and Fs[-1] != 0.0:            # 0 from just after the last output on
            u, Fs = np.concatenate((u, [np.nextafter(u[-1], math.inf)])), np.concatenate((Fs, [0.0]))
        return u, Fs

    def _scored(self, u, F, bonds, initial_bonds):
        F = np.asarray(F, float)
        if self.post_crush != "zero" or len(F) == 0:
            return F, False
        from ..scenarios.analysis import crushing_point
        cp = crushing_point(u, F, bonds, initial_bonds=initial_bonds, **self.crush_rule())
        if cp.rule in ("force-drop", "bond-collapse"):
            return np.where(np.asarray(u) > cp.displacement_m, 0.0, F), True
        return F, False


POST_CRUSH = ("zero", "raw")


class FunctionProblem:
    """A problem from a plain function ``fun(values: dict)`` returning the objective or a dict
    (objective, summary) — tests, analytic benchmarks, user-defined objectives.  ``fun`` must
    be picklable (a module-level function) for process pools and Dask."""

    def __init__(self, fun, space: ParameterSpace, seed: int = 0, name: str = ""):
        self.fun = fun
        self.space = space
        self.seed = seed
        self.name = name or getattr(fun, "__name__", "function")

    def fingerprint(self) -> str:
        return _digest({"function": f"{getattr(self.fun, '__module__', '')}.{self.name}",
                        "space": self.space.to_dict(), "seed": self.seed})

    def describe(self) -> dict:
        return {"problem": "function", "name": self.name, "space": self.space.to_dict()}

    def evaluate(self, values: dict) -> dict:
        out = self.fun(values)
        if isinstance(out, dict):                      # {"objective": J, "summary": {...}}
            return {"objective": float(out.get("objective", math.nan)), "summary": dict(out.get("summary", {})),
                    "curve": dict(out.get("curve", {}))}
        return {"objective": float(out), "summary": {}, "curve": {}}
