"""Multi-particle compression test, theory.md (48)."""
from __future__ import annotations

import math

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


class MPT:
    """A specimen of granules in a rigid cylinder (inner diameter [m], height [m]) on a base
    plate; a punch starting on the bed moves down at ``velocity`` [m/s] (study: 0.1) for
    ``displacement`` [m] (study: 11 mm).  Strain is counted from the punch force reaching
    ``threshold`` [N] (study: 1 kN), relative to the bed height then; stress = F / cross-section.
    A scaled-down cylinder makes CPU-sized MPTs possible (stress stays force per cross-section)."""

    def __init__(self, preset=D.PRESET, *, n_agglomerates: int | None = None, target_mass: float | None = None,
                 cylinder_diameter: float = D.MPT_CYLINDER_DIAMETER, height: float = D.MPT_HEIGHT,
                 velocity: float = D.MPT_VELOCITY, displacement: float = D.MPT_DISPLACEMENT,
                 threshold: float = D.MPT_THRESHOLD, seed: int = D.SEED, dt=None, outputs: int = D.OUTPUTS,
                 threads: int = D.THREADS, overlap_guard: float = D.OVERLAP_GUARD, snapshots: int = D.SNAPSHOTS):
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

    def build(self):
        g = generate(self.preset, seed=self.seed)
        spec = build_specimen(g, self.preset, n_agglomerates=self.n_agglomerates, target_mass=self.target_mass,
                              cylinder_diameter=self.cylinder_diameter, height=self.height, seed=self.seed)
        sim = simulation(spec, self.preset, walls=spec.walls(self.preset.wall.name,
                                                              punch_velocity=(0, 0, -self.velocity)),
                         dt=self.dt, seed=self.seed, threads=self.threads, overlap_guard=self.overlap_guard)
        return sim, spec

    def start(self) -> dict:
        sim, spec = self.build()
        steps = int(math.ceil(self.displacement / self.velocity / sim.dt))
        return {"scenario": self, "sim": sim, "steps": steps, "every": max(steps // self.outputs, 1),
                "specimen_report": spec.report,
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
