"""Multi-particle compression test, theory.md (48)."""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from .. import _validate as V
from . import defaults as D
from ..engine.simulation import SimulationError, check_backend
from ..granules.agglomerate import generate
from ..granules.presets import Preset, preset as get_preset
from ..granules.specimen import BASE_WALL as BASE, PUNCH_WALL as PUNCH, build_specimen, deepest_interpenetration
from .analysis import energy_absorbed, overlap_warning, threshold_normalise, value_at
from .result import Result
from .runner import checkpointable, execute
from .series import energy_growth, energy_start, quasi_static_ratio, series_of, suspect_run
from .pour import MIN_DROP_DIAMETERS, POUR_MODES, pour_proxies, settle
from .release import at_rest
from .setup import output_interval, simulation, step_count

log = logging.getLogger(__name__)


@checkpointable
class MPT:
    """A specimen of granules in a rigid cylinder (inner diameter [m], height [m]) on a base
    plate; a punch starting on the bed moves down at ``velocity`` [m/s] (study: 0.1) for
    ``displacement`` [m] (study: 11 mm).  Strain is counted from the punch stress reaching
    ``threshold_stress`` [Pa] (default 0.509 MPa: the study's 1 kN on its 50 mm cylinder, theory.md
    (48a)), relative to the bed height then; give ``threshold`` [N] instead for a fixed force.
    Stress = F / cross-section.  A scaled-down cylinder makes CPU-sized MPTs possible: stress and
    strain origin stay those of the study's cylinder.  A run that never reaches the threshold, or
    ends before a requested strain, reports ``null`` for what it cannot give and says so in
    ``summary["warnings"]``.

    ``bed="packed"`` (default): granules placed in the cylinder of ``height`` (pushed apart, residual
    overlaps kept as pre-compression), the punch on the bed from the start.  ``bed="poured"``: a
    loose pile of non-touching granules (random orientations) falls and settles under gravity first
    (:meth:`pour`: until the kinetic energy of the granules' centres of mass is below ``settled_fraction`` of the
    potential energy released, within ``max_settle_time`` [s] per stage); then the punch starts on
    the bed's top.  ``pour="spheres"`` (default) lets each granule fall as one sphere first and
    places the granules where those came to rest; ``pour="granules"`` pours the bonded granules
    from the start (:mod:`dembpm.scenarios.pour`).  The bed report (height, packing fraction,
    settling time and cost of each stage) is in the summary.  ``granule``: the template to fill the
    cylinder with (an :class:`~dembpm.granules.agglomerate.Agglomerate`, e.g. from a MUSEN scene
    or a LAMMPS data file); default the preset's granule of ``seed``."""

    def __init__(self, preset=D.PRESET, *, n_agglomerates: int | None = None, target_mass: float | None = None,
                 cylinder_diameter: float = D.MPT_CYLINDER_DIAMETER, height: float = D.MPT_HEIGHT,
                 velocity: float = D.MPT_VELOCITY, displacement: float = D.MPT_DISPLACEMENT,
                 threshold: float | None = None, threshold_stress: float | None = None, seed: int = D.SEED, dt=None, outputs: int = D.OUTPUTS,
                 threads: int = D.THREADS, overlap_guard: float = D.OVERLAP_GUARD, snapshots: int = D.SNAPSHOTS,
                 bed: str = D.MPT_BED, settled_fraction: float = D.MPT_SETTLED_FRACTION,
                 max_settle_time: float = D.MPT_MAX_SETTLE_TIME, pour: str = D.MPT_POUR, granule=None,
                 backend: str = D.BACKEND, overlap_policy: str = D.MPT_OVERLAP_POLICY):
        self.backend = check_backend(backend)
        self.preset = preset if isinstance(preset, Preset) else get_preset(preset)
        if n_agglomerates is None and target_mass is None:
            target_mass = D.MPT_TARGET_MASS
        if n_agglomerates is not None and target_mass is not None:
            raise V.ParameterError("give n_agglomerates (count) or target_mass (kg), not both")
        if n_agglomerates is not None:
            n_agglomerates = V.integer("n_agglomerates", n_agglomerates, 1)
        else:
            target_mass = V.number("target_mass", target_mass, "kg", 0.0, math.inf, lo_open=True, hi_open=True)
        self.n_agglomerates, self.target_mass = n_agglomerates, target_mass
        self.cylinder_diameter = V.number("cylinder_diameter", cylinder_diameter, "m", 0.0, math.inf, lo_open=True)
        self.height = V.number("height", height, "m", 0.0, math.inf, lo_open=True)
        self.velocity = V.number("velocity", velocity, "m/s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.displacement = V.number("displacement", displacement, "m", 0.0, self.height, lo_open=True)
        area = math.pi * 0.25 * self.cylinder_diameter ** 2
        if threshold is not None and threshold_stress is not None:
            raise V.ParameterError("give the strain threshold as a force (threshold, N) or as a stress "
                                   "(threshold_stress, Pa), not both")
        if threshold is not None:
            self.threshold_rule = "force"
            self.threshold = V.number("threshold", threshold, "N", 0.0, math.inf, hi_open=True)
            self.threshold_stress = self.threshold / area
        else:
            self.threshold_rule = "stress"
            self.threshold_stress = V.number("threshold_stress", D.MPT_THRESHOLD_STRESS if threshold_stress is None
                                             else threshold_stress, "Pa", 0.0, math.inf, hi_open=True)
            self.threshold = self.threshold_stress * area       # N on this cylinder (48a)
        self.seed = V.integer("seed", seed, 0)
        self.outputs = V.integer("outputs", outputs, 2)
        self.dt, self.threads = dt, threads
        self.snapshots = V.integer("snapshots", snapshots, 0)
        # an over-filled cylinder (the study's 2306 LF granules in 14 mm) starts with granules
        # interpenetrating by up to ~8 % of their diameter: the guard must let that start
        self.overlap_guard = V.number("overlap_guard", overlap_guard, "fraction of the smaller radius", 0.0, 1.0,
                                      lo_open=True)
        self.overlap_policy = V.choice("overlap_policy", overlap_policy, D.OVERLAP_POLICIES)
        if bed not in ("packed", "poured"):
            raise V.ParameterError(f"bed must be 'packed' or 'poured', got {bed!r}")
        self.bed = bed
        if pour not in POUR_MODES:
            raise V.ParameterError(f"pour must be one of {', '.join(POUR_MODES)}, got {pour!r}")
        self.pour_mode = pour
        self.granule = granule                 # a template (e.g. granules.external.load_granule) or None
        self.settled_fraction = V.number("settled_fraction", settled_fraction, "-", 0.0, 1.0, lo_open=True)
        self.max_settle_time = V.number("max_settle_time", max_settle_time, "s", 0.0, math.inf, lo_open=True,
                                        hi_open=True)

    def _threshold_text(self) -> str:
        if self.threshold_rule == "force":
            return f"{self.threshold:g} N"
        return f"{self.threshold_stress / 1e6:.4g} MPa = {self.threshold:.4g} N on this cylinder"

    def build(self):
        """The engine simulation and the specimen, the punch at rest above a poured bed (it starts
        in :meth:`start`) or on a packed one.  ``pour="spheres"`` settles the granules' spheres
        here (:func:`~dembpm.scenarios.pour.pour_proxies`) and places the granules where they
        came to rest; its report is in ``spec.report["poured_spheres"]``."""
        g = self.granule if self.granule is not None else generate(self.preset, seed=self.seed)
        rest = None
        if self.bed == "poured":         # the template at rest after its release (44d)
            g, rest = at_rest(g, self.preset, dt=self.dt)
            log.info("template at rest after %.3g s of release: %d bonds broken, diameter %+.3f %%", rest["time_s"],
                     rest["broken_bonds"], 100 * rest["diameter_change_rel"])
        kw = dict(cylinder_diameter=self.cylinder_diameter, height=self.height, seed=self.seed)
        t0 = time.perf_counter()
        log.info("building the specimen: %s granules of %d spheres in a %.4g mm x %.4g mm cylinder (%s) ...",
                 self.n_agglomerates if self.n_agglomerates is not None else f"{self.target_mass * 1e3:g} g of",
                 len(g.radius), self.cylinder_diameter * 1e3, self.height * 1e3, self.bed)
        spec = build_specimen(g, self.preset, n_agglomerates=self.n_agglomerates, target_mass=self.target_mass,
                              placement=self.bed, **kw)
        log.info("specimen built in %.1f s: %d granules, %d spheres, %d bonds", time.perf_counter() - t0,
                 spec.report["n_agglomerates"], spec.report["n_particles"], spec.report["n_bonds"])
        if self.bed == "packed":           # an over-filled cylinder is bad input, refused before any work
            guard = self.overlap_guard
            n_pen, deepest = deepest_interpenetration(spec)
            spec.report["interpenetrating_sphere_pairs"] = n_pen
            spec.report["interpenetration_max_rel_radius"] = deepest
            if deepest > guard:
                raise V.ParameterError(
                    f"n_agglomerates = {spec.report['n_agglomerates']} granules do not fit the "
                    f"{self.cylinder_diameter * 1e3:.4g} mm x {self.height * 1e3:.4g} mm cylinder: spheres of different "
                    f"granules interpenetrate by up to {100 * deepest:.0f} % of their radius ({n_pen} pairs; the run "
                    f"stops beyond {100 * guard:.0f} %); use fewer granules or a taller or wider cylinder")
        stage1 = None
        if self.bed == "poured" and self.pour_mode == "spheres":
            Ra = 0.5 * spec.report["agglomerate_diameter_m"]
            c, stage1 = pour_proxies(spec.centers, Ra, g.mass(self.preset), self.preset,
                                     cylinder_diameter=self.cylinder_diameter, seed=self.seed,
                                     fraction=self.settled_fraction, max_time=self.max_settle_time,
                                     threads=self.threads)
            stage1["start_height_m"] = spec.report["height_m"]
            spec = build_specimen(g, self.preset, placement="given", centers=c, **kw)
            spec.report["poured_spheres"] = stage1
        if rest is not None:
            spec.report["template_at_rest"] = rest
        punch = (0, 0, 0) if self.bed == "poured" else (0, 0, -self.velocity)    # poured: waits for the bed
        t0 = time.perf_counter()
        sim = simulation(spec, self.preset, walls=spec.walls(self.preset.wall.name, punch_velocity=punch),
                         dt=self.dt, seed=self.seed, threads=self.threads, overlap_guard=self.overlap_guard,
                         overlap_policy=self.overlap_policy, backend=self.backend)
        log.info("engine set up in %.1f s", time.perf_counter() - t0)
        return sim, spec

    def pour(self, sim, spec) -> dict:
        """Let the granules settle under gravity in the cylinder (punch at rest above them) until
        the kinetic energy of their centres of mass is below ``settled_fraction`` of the potential
        energy released, stage by stage (theory.md (44b): with ``pour="spheres"`` the bonded
        granules must come to rest from their own sag on the spheres' bed too); then put the punch on the bed's top and start it.
        Returns the bed report: height, packing fraction, settling time, steps and wall time of
        each stage."""
        stage1 = spec.report.get("poured_spheres")
        g_run = sim.gravity.copy()
        sim.set_gravity(g_run * sim.mass_scaling)        # the pour falls at the true acceleration (44b)
        stage = settle(sim, spec.agglomerate, len(spec.centers), fraction=self.settled_fraction,
                       max_time=self.max_settle_time, min_drop=MIN_DROP_DIAMETERS * 2 * float(np.min(sim.radius)),
                       label="pouring (granules)")
        sim.set_gravity(g_run)
        x, r = sim.position, sim.radius
        top = float(np.max(x[:, 2] + r))
        sim.set_wall_motion(PUNCH, point=(0.0, 0.0, top), velocity=(0.0, 0.0, -self.velocity))
        sim.outputs.clear()                    # the series starts with the compression
        area = math.pi * 0.25 * self.cylinder_diameter ** 2
        stages = ([stage1] if stage1 else []) + [stage]
        report = {"pour": self.pour_mode, "bed_height_m": top,
                  "packing_fraction": float(np.sum(4 / 3 * math.pi * r ** 3)) / (area * top),
                  "mass_kg": spec.report["mass_kg"],
                  "settling_time_s": sum(st["time_s"] for st in stages),
                  "settling_steps": sum(st["steps"] for st in stages),
                  "settling_wall_time_s": sum(st["wall_time_s"] for st in stages),
                  "kinetic_energy_centres_of_mass_J": stage["kinetic_energy_J"],
                  "potential_energy_released_J": sum(st["potential_energy_released_J"] for st in stages),
                  "settled_fraction": self.settled_fraction, "granules_stage": stage,
                  "pour_acceleration_m_per_s2": float(np.linalg.norm(g_run))}
        if stage1:
            report["spheres_stage"] = stage1
        log.info("poured bed settled (%s) after %.4g s (%d steps, %.1f s wall): height %.4g m, packing fraction "
                 "%.3f", self.pour_mode, report["settling_time_s"], report["settling_steps"],
                 report["settling_wall_time_s"], top, report["packing_fraction"])
        return report

    def start(self) -> dict:
        sim, spec = self.build()
        report = {k: v for k, v in spec.report.items() if k != "poured_spheres"}
        if self.bed == "poured":
            report["poured"] = self.pour(sim, spec)
            report["bed_height_m"] = report["poured"]["bed_height_m"]
        steps = sim.step + step_count(self.displacement, self.velocity, sim.dt)
        return {"scenario": self, "sim": sim, "steps": steps, "every": output_interval(steps - sim.step, self.outputs),
                "specimen_report": report,
                "snapshot_every": max(self.outputs // self.snapshots, 1) if self.snapshots else 0}

    def watch(self, state, sim, out) -> None:
        """At each output: a run whose kinetic energy has outgrown all the energy put into it
        since the compression's first output (``state["energy_start"]``) stops as unstable
        (:func:`~dembpm.scenarios.series.energy_growth`).  With the overlap policy "continue"
        this, with NaN, is what ends a run that really blows up."""
        if state.get("energy_start") is None:
            state["energy_start"] = energy_start(out)
            return
        msg = energy_growth(sim, state["energy_start"], D.ENERGY_GROWTH_FACTOR)
        if msg is not None:
            msg = f"unstable at step {out.step} (t = {out.time:.6e} s): {msg}"
            log.error(msg)
            raise SimulationError(msg, out.step, [], "energy growth", list(sim.outputs))

    def run(self, callback=None, progress: bool = False, checkpoint: str | None = None,
            checkpoint_every: int = D.CHECKPOINT_EVERY, stop_after: int | None = None) -> Result:
        state = execute(self.start(), callback, progress, checkpoint, checkpoint_every, stop_after)
        return self.result(state)

    def analyse(self, u, force, height):
        """The MPT normalisation (48)/(48a) of a punch displacement [m], force [N] and bed height
        [m] series with this test's threshold and cylinder: the :class:`Normalised` series and
        the summary entries — threshold (rule, force, stress, reached, where), the strain reached,
        the stress at :data:`~dembpm.scenarios.defaults.MPT_REPORT_STRAINS`, the largest stress —
        with ``None`` for what the run could not give and a warning saying why."""
        area = math.pi * 0.25 * self.cylinder_diameter ** 2
        nz = threshold_normalise(u, force, height, area, self.threshold)
        reached = nz.index >= 0
        warnings = []
        e_end = float(np.nanmax(nz.strain)) if reached else None
        smax = float(np.max(nz.stress_Pa, initial=0.0))
        at = {}
        for level in D.MPT_REPORT_STRAINS:
            v = value_at(nz.strain, nz.stress_Pa, level) if reached else float("nan")
            at[level] = v if math.isfinite(v) else None
            if reached and at[level] is None:
                warnings.append(f"stress at {100 * level:g} % strain: not reached (the run ended at "
                                f"{100 * e_end:.3g} % strain from the threshold); run a longer --displacement")
        if not reached:
            warnings.append(
                f"the threshold ({self._threshold_text()}) was never reached: the largest punch stress was "
                f"{smax / 1e6:.4g} MPa ({smax * area:.4g} N), so no strain is counted and no stress at a strain "
                "is given; lower the threshold (--threshold-stress PA) or run a longer --displacement")
        found = {"threshold_rule": self.threshold_rule, "threshold_N": self.threshold,
                 "threshold_stress_Pa": self.threshold_stress, "threshold_reached": reached,
                 "threshold_displacement_m": nz.displacement_m if reached else None,
                 "threshold_bed_height_m": nz.bed_height_m if reached else None,
                 "strain_reached": e_end, "max_stress_Pa": smax, "warnings": warnings}
        for level in D.MPT_REPORT_STRAINS:
            found[f"stress_at_{100 * level:.0f}pct_Pa"] = at[level]
        return nz, found

    def result(self, state) -> Result:
        sim = state["sim"]
        wall = state.get("wall_time_s", 0.0)
        s = series_of(sim, punch=PUNCH, base=BASE)
        top0 = float(sim.wall_initial_position[PUNCH, 2])
        s["bed_height_m"] = np.array([o.wall_position[PUNCH, 2] for o in sim.outputs])
        nz, found = self.analyse(s["displacement_m"], s["punch_force_N"], s["bed_height_m"])
        w = overlap_warning(s["displacement_m"], s["overlap_mean_rel"])
        if w:
            found["warnings"].append(w)
        found["warnings"] += suspect_run(sim, self.velocity)
        s["stress_Pa"] = nz.stress_Pa
        s["strain"] = nz.strain
        through = np.flatnonzero(s["through_wall"] > 0)
        first = int(through[0]) if through.size else None
        strain_first = float(nz.strain[first]) if first is not None and math.isfinite(nz.strain[first]) else None
        if sim.n_through:
            found["warnings"].append(
                f"{sim.n_through} spheres were pushed through a wall and removed, the first at "
                f"{1e3 * s['displacement_m'][first]:.4g} mm of punch travel"
                + (f" ({100 * strain_first:.3g} % strain)" if strain_first is not None else " (before the threshold)"))
        summary = {
            **{k: v for k, v in found.items() if k != "warnings"},
            "energy_absorbed_J": energy_absorbed(s["displacement_m"], s["punch_force_N"]),
            "broken_bonds": sim.n_broken_bonds, "removed_particles": sim.n_removed,
            "overlap_policy": self.overlap_policy, "through_wall_particles": sim.n_through,
            "through_wall_first_displacement_m": float(s["displacement_m"][first]) if first is not None else None,
            "through_wall_first_strain": strain_first,
            "overlap_max_rel_largest": float(np.max(s["overlap_max_rel"], initial=0.0)),
            "n_particles": sim.n_particles,
            "n_bonds": sim.n_bonds, "n_agglomerates": state["specimen_report"]["n_agglomerates"],
            "steps": int(sim.step),
            "dt_s": sim.dt, "wall_time_s": wall, "initial_bed_height_m": top0,
            "quasi_static_ratio": quasi_static_ratio(s), "specimen": state["specimen_report"],
            "warnings": found["warnings"],
        }
        config = {"scenario": "MPT", "preset": self.preset.name, "seed": self.seed,
                  "velocity_m_per_s": self.velocity, "displacement_m": self.displacement,
                  "threshold_rule": self.threshold_rule, "threshold_N": self.threshold,
                  "threshold_stress_Pa": self.threshold_stress, "cylinder_diameter_m": self.cylinder_diameter,
                  "height_m": self.height, "dt_s": sim.dt, "threads": self.threads, "backend": self.backend,
                  "overlap_guard": self.overlap_guard, "overlap_policy": self.overlap_policy,
                  "preset_values": self.preset.to_dict()}
        return Result("MPT", s, sim.broken_bonds, summary, config, list(state.get("snapshots", [])))
