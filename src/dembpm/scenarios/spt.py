"""Single-particle compression test, theory.md (45), (46)."""
from __future__ import annotations

import math

import numpy as np

from .. import _validate as V
from . import defaults as D
from ..granules.agglomerate import Agglomerate, generate
from ..granules.presets import Preset, preset as get_preset
from ..engine import PlaneWall
from ..engine.simulation import check_backend
from .analysis import crush_decision, crushing_point, energy_absorbed, initial_stiffness
from .result import Result
from .runner import checkpointable, execute
from .series import punch_curve, quasi_static_ratio, series_of, suspect_run
from .setup import output_interval, simulation, step_count


LATERAL = 10.0      # half-width of the SPT domain in granule diameters
BASE, PUNCH = 0, 1  # wall indices


@checkpointable
class SPT:
    """One granule between a steel base plate and a punch that starts touching its top and
    moves down at ``velocity`` [m/s] (study: 10 mm/s) to ``max_strain`` (punch travel / granule
    height; study: 0.35).  ``dt`` [s]: None = the advisor's step.  ``outputs``: number of
    recorded points; ``max_dt`` [s]: with ``dt`` None, the advised step but no larger than this
    (what a calibration uses, theory.md (55)).  ``plates``: (base, punch) heights [m] in the granule's frame (a scene's own
    plates, :func:`dembpm.granules.external.scene_plates`); default: on the granule's extremes.
    Strain is punch travel / granule height either way.

    The crushing point is rule (46) with ``drop`` and a margin of ``crush_margin`` × the granule
    height.  ``stop_at_crush``: end the run at the output where that rule decides the crushing
    point (nothing later can change it; a run where it is never decided goes to ``max_strain``)
    — what a calibration needs when nothing after the crush counts; the summary says so
    (``stopped_at_crush``) and its energy and broken bonds are those up to the stop."""

    def __init__(self, preset=D.PRESET, *, seed: int = D.SEED, velocity: float = D.SPT_VELOCITY,
                 max_strain: float = D.SPT_MAX_STRAIN, dt=None, outputs: int = D.OUTPUTS, threads: int = D.THREADS,
                 granule: Agglomerate | None = None, overlap_guard: float = D.OVERLAP_GUARD, drop: float = D.SPT_DROP,
                 snapshots: int = D.SNAPSHOTS, plates=None, backend: str = D.BACKEND,
                 crush_margin: float = D.SPT_CRUSH_MARGIN, stop_at_crush: bool = D.SPT_STOP_AT_CRUSH,
                 max_dt: float | None = None, overlap_policy: str = D.SPT_OVERLAP_POLICY):
        self.backend = check_backend(backend)
        self.preset = preset if isinstance(preset, Preset) else get_preset(preset)
        self.seed = V.integer("seed", seed, 0)
        self.velocity = V.number("velocity", velocity, "m/s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.max_strain = V.number("max_strain", max_strain, "-", 0.0, 0.95, lo_open=True)
        self.outputs = V.integer("outputs", outputs, 2)
        self.threads = threads
        self.snapshots = V.integer("snapshots", snapshots, 0)
        self.dt = dt
        self.max_dt = None if max_dt is None else V.number("max_dt", max_dt, "s", 0.0, math.inf, lo_open=True,
                                                            hi_open=True)
        self.drop = V.number("drop", drop, "fraction of the peak force", 0.0, 1.0, lo_open=True, hi_open=True)
        self.crush_margin = V.number("crush_margin", crush_margin, "fraction of the granule height", 0.0, math.inf)
        if not isinstance(stop_at_crush, bool):
            raise V.ParameterError(f"stop_at_crush = {stop_at_crush!r} must be true or false")
        self.stop_at_crush = stop_at_crush
        self.overlap_guard = V.number("overlap_guard", overlap_guard, "fraction of the smaller radius", 0.0, 1.0,
                                      lo_open=True)
        self.overlap_policy = V.choice("overlap_policy", overlap_policy, D.OVERLAP_POLICIES)
        self.granule = granule
        if plates is not None:
            zb, zp = (V.number(f"plates[{k}]", z, "m") for k, z in enumerate(plates))
            if not zb < zp:
                raise V.ParameterError(f"plates = ({zb:g}, {zp:g}) m: the base must lie below the punch")
            plates = (zb, zp)
        self.plates = plates

    def build(self):
        g = self.granule if self.granule is not None else generate(self.preset, seed=self.seed)
        zlo = float(np.min(g.position[:, 2] - g.radius))
        zhi = float(np.max(g.position[:, 2] + g.radius))
        wall = self.preset.wall.name
        zb, zp = self.plates if self.plates is not None else (zlo, zhi)
        walls = [PlaneWall((0, 0, zb), (0, 0, 1), material=wall, name="base"),
                 PlaneWall((0, 0, zp), (0, 0, -1), material=wall, velocity=(0, 0, -self.velocity), name="punch")]
        # fragments pushed out sideways are a result, not an instability: the domain reaches
        # LATERAL granule diameters to each side (the default reaches ~10 particle diameters)
        c = g.position.mean(axis=0)
        D = float(np.max(np.ptp(g.position, axis=0))) + 2.0 * float(np.max(g.radius))
        L = LATERAL * D
        dz = max(0.5 * (zhi - zlo), 20.0 * float(np.max(g.radius)))
        domain = ((c[0] - L, c[1] - L, min(zlo, zb) - dz), (c[0] + L, c[1] + L, max(zhi, zp) + dz))
        sim = simulation(g, self.preset, walls=walls, dt=self.dt, seed=self.seed, threads=self.threads,
                         overlap_guard=self.overlap_guard, overlap_policy=self.overlap_policy, domain=domain,
                         backend=self.backend)
        if self.dt is None and self.max_dt is not None and sim.dt > self.max_dt:
            sim.set_time_step(self.max_dt)
        return sim, g, zhi - zlo

    def start(self) -> dict:
        """Build the run state (engine simulation, step targets)."""
        sim, g, height = self.build()
        return self._targets({"scenario": self, "sim": sim, "height": height,
                              "snapshot_every": max(self.outputs // self.snapshots, 1) if self.snapshots else 0})

    def _targets(self, state) -> dict:
        """The run's steps (to max_strain) and output interval at the simulation's time step."""
        steps = step_count(self.max_strain * state["height"], self.velocity, state["sim"].dt)
        state.update(steps=steps, every=output_interval(steps, self.outputs))
        return state

    def retime(self, state, dt) -> dict:
        """The run state of :meth:`start` (not yet run) at time step ``dt`` [s] instead: for a
        batch, whose members share one step (the smallest of theirs)."""
        state["sim"].set_time_step(dt)
        return self._targets(state)

    def crush_rule(self, height: float) -> dict:
        """The arguments of rule (46) for a granule of ``height`` [m]."""
        return {"drop": self.drop, "margin": self.crush_margin * height}

    @property
    def end_condition(self):
        """What :func:`~dembpm.scenarios.runner.execute` asks at each output whether the run
        ends there (:meth:`crush_decided`), or None (``stop_at_crush`` off: the run goes to
        ``max_strain``)."""
        return self.crush_decided if self.stop_at_crush else None

    def crush_decided(self, state) -> bool:
        """Has rule (46) decided the crushing point at the run's last output?"""
        u, F, b = punch_curve(state["sim"].outputs, PUNCH)
        if len(u) < 1 or crush_decision(u, F, b, len(u) - 1, initial_bonds=state["sim"].n_bonds,
                                        **self.crush_rule(state["height"])) is None:
            return False
        state["stopped_at_crush"] = True
        return True

    def result(self, state) -> Result:
        r = spt_result(state["sim"], state["height"], self, state.get("wall_time_s", 0.0),
                       bool(state.get("stopped_at_crush", False)))
        r.snapshots = list(state.get("snapshots", []))
        return r

    def run(self, callback=None, progress: bool = False, checkpoint: str | None = None,
            checkpoint_every: int = D.CHECKPOINT_EVERY, stop_after: int | None = None) -> Result:
        """Run to the end and return the result.  ``checkpoint``: a path written atomically every
        ``checkpoint_every`` outputs (resume with :func:`dembpm.scenarios.runner.resume`)."""
        state = execute(self.start(), callback, progress, checkpoint, checkpoint_every, stop_after)
        return self.result(state)


def spt_result(sim, height, scen: SPT, wall_time, stopped_at_crush: bool = False) -> Result:
    s = series_of(sim, punch=PUNCH, base=BASE)
    s["strain"] = s["displacement_m"] / height
    cp = crushing_point(s["displacement_m"], s["punch_force_N"], s["active_bonds"], initial_bonds=sim.n_bonds,
                        **scen.crush_rule(height))
    warnings = suspect_run(sim, scen.velocity)
    touched = cp.rule != "none" and float(np.max(s["punch_force_N"], initial=0.0)) > 0.0
    if not touched:
        warnings.append("no crushing point: the punch force never rose above 0 N (the punch did not load the "
                        "granule); crushing force, displacement and stiffness are null")
    elif cp.rule == "maximum":
        warnings.append(f"no crushing point found: no force drop of {100 * scen.drop:g} % and no bond collapse "
                        f"within the run; the largest force ({cp.force_N:.4g} N at {cp.displacement_m * 1e3:.4g} mm) "
                        "is reported instead (crushing_rule \"maximum\"); the granule may not have broken: run to "
                        "a larger --max-strain")
    k = initial_stiffness(s["displacement_m"], s["punch_force_N"], 0.5 * cp.force_N) if touched else None
    if touched and not np.isfinite(k):
        warnings.append("initial stiffness: too few points below half the crushing force to fit a line "
                        "(record more --outputs); stiffness is null")
    summary = {
        "crushing_force_N": cp.force_N if touched else None,
        "crushing_displacement_m": cp.displacement_m if touched else None,
        "crushing_rule": cp.rule if touched else "none", "crushing_point_found": touched and cp.rule != "maximum",
        "stiffness_N_per_m": k if k is not None and np.isfinite(k) else None,
        "energy_absorbed_J": energy_absorbed(s["displacement_m"], s["punch_force_N"]),
        "energy_to_crush_J": (energy_absorbed(s["displacement_m"][:cp.index + 1], s["punch_force_N"][:cp.index + 1])
                              if touched else None),
        "stopped_at_crush": stopped_at_crush,
        "travel_m": float(s["displacement_m"][-1]) if len(s["displacement_m"]) else 0.0,
        "broken_bonds": sim.n_broken_bonds, "removed_particles": sim.n_removed, "n_particles": sim.n_particles,
        "n_bonds": sim.n_bonds, "steps": int(sim.step), "dt_s": sim.dt, "wall_time_s": wall_time,
        "granule_height_m": height, "quasi_static_ratio": quasi_static_ratio(s), "warnings": warnings,
    }
    config = {"scenario": "SPT", "preset": scen.preset.name, "seed": scen.seed, "velocity_m_per_s": scen.velocity,
              "max_strain": scen.max_strain, "crush_margin": scen.crush_margin, "stop_at_crush": scen.stop_at_crush,
              "max_dt_s": scen.max_dt, "overlap_guard": scen.overlap_guard, "overlap_policy": scen.overlap_policy,
              "plates_m": list(scen.plates) if scen.plates is not None else "granule extremes", "dt_s": sim.dt, "dt_advised_s": sim.advice.advised_s,
              "mass_scaling": scen.preset.mass_scaling, "threads": scen.threads, "backend": scen.backend, "preset_values": scen.preset.to_dict()}
    return Result("SPT", s, sim.broken_bonds, summary, config)
