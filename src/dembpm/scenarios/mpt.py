"""Multi-particle compression test, theory.md (48)."""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from .. import _validate as V
from . import defaults as D
from ..granules.agglomerate import generate
from ..granules.presets import Preset, preset as get_preset
from ..granules.specimen import BASE_WALL as BASE, PUNCH_WALL as PUNCH, build_specimen
from .analysis import energy_absorbed, threshold_normalise, value_at
from .result import Result
from .runner import execute
from .series import quasi_static_ratio, series_of
from .setup import simulation

log = logging.getLogger(__name__)


class MPT:
    """A specimen of granules in a rigid cylinder (inner diameter [m], height [m]) on a base
    plate; a punch starting on the bed moves down at ``velocity`` [m/s] (study: 0.1) for
    ``displacement`` [m] (study: 11 mm).  Strain is counted from the punch force reaching
    ``threshold`` [N] (study: 1 kN), relative to the bed height then; stress = F / cross-section.
    A scaled-down cylinder makes CPU-sized MPTs possible (stress stays force per cross-section).

    ``bed="packed"`` (default): granules placed in the cylinder of ``height`` (pushed apart, residual
    overlaps kept as pre-compression), the punch on the bed from the start.  ``bed="poured"``: a
    loose pile of non-touching granules (random orientations) falls and settles under gravity first
    (:meth:`pour`: until the translational kinetic energy is below ``settled_fraction`` of the
    potential energy released, within ``max_settle_time`` [s]); then the punch starts on the bed's
    top.  The bed report (height, packing fraction, settling time and cost) is in the summary."""

    def __init__(self, preset=D.PRESET, *, n_agglomerates: int | None = None, target_mass: float | None = None,
                 cylinder_diameter: float = D.MPT_CYLINDER_DIAMETER, height: float = D.MPT_HEIGHT,
                 velocity: float = D.MPT_VELOCITY, displacement: float = D.MPT_DISPLACEMENT,
                 threshold: float = D.MPT_THRESHOLD, seed: int = D.SEED, dt=None, outputs: int = D.OUTPUTS,
                 threads: int = D.THREADS, overlap_guard: float = D.OVERLAP_GUARD, snapshots: int = D.SNAPSHOTS,
                 bed: str = D.MPT_BED, settled_fraction: float = D.MPT_SETTLED_FRACTION,
                 max_settle_time: float = D.MPT_MAX_SETTLE_TIME):
        self.preset = preset if isinstance(preset, Preset) else get_preset(preset)
        if n_agglomerates is None and target_mass is None:
            target_mass = D.MPT_TARGET_MASS
        self.n_agglomerates, self.target_mass = n_agglomerates, target_mass
        self.cylinder_diameter = V.number("cylinder_diameter", cylinder_diameter, "m", 0.0, math.inf, lo_open=True)
        self.height = V.number("height", height, "m", 0.0, math.inf, lo_open=True)
        self.velocity = V.number("velocity", velocity, "m/s", 0.0, math.inf, lo_open=True, hi_open=True)
        self.displacement = V.number("displacement", displacement, "m", 0.0, self.height, lo_open=True)
        self.threshold = V.number("threshold", threshold, "N", 0.0, math.inf, hi_open=True)
        self.seed = V.integer("seed", seed, 0)
        self.outputs = V.integer("outputs", outputs, 2)
        self.dt, self.threads = dt, threads
        self.snapshots = V.integer("snapshots", snapshots, 0)
        # an over-filled cylinder (the study's 2306 LF granules in 14 mm) starts with granules
        # interpenetrating by up to ~8 % of their diameter: the guard must let that start
        self.overlap_guard = overlap_guard
        if bed not in ("packed", "poured"):
            raise V.ParameterError(f"bed must be 'packed' or 'poured', got {bed!r}")
        self.bed = bed
        self.settled_fraction = V.number("settled_fraction", settled_fraction, "-", 0.0, 1.0, lo_open=True)
        self.max_settle_time = V.number("max_settle_time", max_settle_time, "s", 0.0, math.inf, lo_open=True,
                                        hi_open=True)

    def build(self):
        g = generate(self.preset, seed=self.seed)
        spec = build_specimen(g, self.preset, n_agglomerates=self.n_agglomerates, target_mass=self.target_mass,
                              cylinder_diameter=self.cylinder_diameter, height=self.height, seed=self.seed,
                              placement=self.bed)
        punch = (0, 0, 0) if self.bed == "poured" else (0, 0, -self.velocity)    # poured: waits for the bed
        sim = simulation(spec, self.preset, walls=spec.walls(self.preset.wall.name, punch_velocity=punch),
                         dt=self.dt, seed=self.seed, threads=self.threads, overlap_guard=self.overlap_guard)
        return sim, spec

    def pour(self, sim) -> dict:
        """Let a loose pile fall and settle under gravity in the cylinder (punch at rest above it)
        until its translational kinetic energy is below ``settled_fraction`` of the potential
        energy released (the simulation's own energies; the rotational part is left out: rolling
        friction applied in full keeps resting spheres' spins oscillating, theory.md (22)); then
        put the punch on the bed's top and start it.  Returns the bed report."""
        t0 = time.perf_counter()
        z0 = sim.position[:, 2].copy()
        weight = sim.mass * abs(float(sim.gravity[2])) / sim.mass_scaling        # true weights [N]
        chunk = max(int(round(1e-3 / sim.dt)), 1)                              # check every 1 ms
        released = ke = 0.0
        while True:
            out = sim.run(chunk, output_interval=chunk)[-1]
            released = float(np.sum(weight * (z0 - sim.position[:, 2])))
            ke = out.kinetic_energy - out.kinetic_energy_rotational
            if released > 0 and ke < self.settled_fraction * released:
                break
            if sim.step % (20 * chunk) == 0:
                log.info("pouring: t = %.4g s, kinetic / released energy %.3g (target %g), %.1f s wall", sim.time,
                         ke / released if released > 0 else float("inf"), self.settled_fraction,
                         time.perf_counter() - t0)
            if sim.time > self.max_settle_time:
                raise V.ParameterError(f"the poured bed did not settle within max_settle_time = "
                                       f"{self.max_settle_time:g} s (kinetic energy {ke:.3e} J, released "
                                       f"{released:.3e} J): raise max_settle_time (s) or settled_fraction (-)")
        x, r = sim.position, sim.radius
        top = float(np.max(x[:, 2] + r))
        sim.set_wall_motion(PUNCH, point=(0.0, 0.0, top), velocity=(0.0, 0.0, -self.velocity))
        sim.outputs.clear()                    # the series starts with the compression
        area = math.pi * 0.25 * self.cylinder_diameter ** 2
        report = {"bed_height_m": top, "packing_fraction": float(np.sum(4 / 3 * math.pi * r ** 3)) / (area * top),
                  "settling_time_s": sim.time, "settling_steps": sim.step,
                  "settling_wall_time_s": time.perf_counter() - t0, "kinetic_energy_translational_J": ke,
                  "potential_energy_released_J": released, "settled_fraction": self.settled_fraction}
        log.info("poured bed settled after %.4g s (%d steps, %.1f s wall): height %.4g m, packing fraction %.3f",
                 sim.time, sim.step, report["settling_wall_time_s"], top, report["packing_fraction"])
        return report

    def start(self) -> dict:
        sim, spec = self.build()
        report = dict(spec.report)
        if self.bed == "poured":
            report["poured"] = self.pour(sim)
            report["bed_height_m"] = report["poured"]["bed_height_m"]
        steps = sim.step + int(math.ceil(self.displacement / self.velocity / sim.dt))
        return {"scenario": self, "sim": sim, "steps": steps, "every": max((steps - sim.step) // self.outputs, 1),
                "specimen_report": report,
                "snapshot_every": max(self.outputs // self.snapshots, 1) if self.snapshots else 0}

    def run(self, callback=None, progress: bool = False, checkpoint: str | None = None,
            checkpoint_every: int = D.CHECKPOINT_EVERY, stop_after: int | None = None) -> Result:
        state = execute(self.start(), callback, progress, checkpoint, checkpoint_every, stop_after)
        return self.result(state)

    def result(self, state) -> Result:
        sim = state["sim"]
        wall = state.get("wall_time_s", 0.0)
        s = series_of(sim, punch=PUNCH, base=BASE)
        top0 = float(sim.wall_initial_position[PUNCH, 2])
        s["bed_height_m"] = np.array([o.wall_position[PUNCH, 2] for o in sim.outputs])
        area = math.pi * 0.25 * self.cylinder_diameter ** 2
        nz = threshold_normalise(s["displacement_m"], s["punch_force_N"], s["bed_height_m"], area, self.threshold)
        s["stress_Pa"] = nz.stress_Pa
        s["strain"] = nz.strain
        summary = {
            "threshold_displacement_m": nz.displacement_m, "threshold_bed_height_m": nz.bed_height_m,
            "stress_at_10pct_Pa": value_at(nz.strain, nz.stress_Pa, 0.10),
            "stress_at_20pct_Pa": value_at(nz.strain, nz.stress_Pa, 0.20),
            "energy_absorbed_J": energy_absorbed(s["displacement_m"], s["punch_force_N"]),
            "broken_bonds": sim.n_broken_bonds, "removed_particles": sim.n_removed, "n_particles": sim.n_particles,
            "n_bonds": sim.n_bonds, "n_agglomerates": state["specimen_report"]["n_agglomerates"],
            "steps": int(sim.step),
            "dt_s": sim.dt, "wall_time_s": wall, "initial_bed_height_m": top0,
            "quasi_static_ratio": quasi_static_ratio(s), "specimen": state["specimen_report"],
        }
        config = {"scenario": "MPT", "preset": self.preset.name, "seed": self.seed,
                  "velocity_m_per_s": self.velocity, "displacement_m": self.displacement,
                  "threshold_N": self.threshold, "cylinder_diameter_m": self.cylinder_diameter,
                  "height_m": self.height, "dt_s": sim.dt, "threads": self.threads,
                  "preset_values": self.preset.to_dict()}
        return Result("MPT", s, sim.broken_bonds, summary, config, list(state.get("snapshots", [])))
