"""Mechanical state after generation: let a granule settle free (no walls, no gravity, bonds and
contacts on) and report what breaks and the overlap left (issue: a granule must not break up
or pre-crack by itself at the study's parameters)."""
from __future__ import annotations

import numpy as np

from ..engine.simulation import Simulation
from .agglomerate import Agglomerate
from .presets import Preset


def simulation(agg, preset: Preset, *, walls=(), dt=None, seed=None, threads=1, **kw) -> Simulation:
    """An engine simulation of a granule (:class:`Agglomerate`) or a specimen with the preset's
    materials, bond models and mass scaling (materials: 0 core, 1 coating if any, last the wall)."""
    mats = preset.material_table()
    ids = (0, 1) if preset.coating is not None else (0, 0)
    kw.setdefault("gravity", (0.0, 0.0, -9.81))
    return Simulation(agg.particles(ids), mats, bond_models=preset.bond_models(), bonds=agg.bonds(), walls=walls,
                      dt=dt, mass_scaling=preset.mass_scaling, seed=getattr(agg, "seed", 0) if seed is None else seed,
                      threads=threads, **kw)


def settle(agg: Agglomerate, preset: Preset, steps: int = 20000, dt=None, threads=1) -> dict:
    """Run the granule free for ``steps`` steps; return broken bonds, overlaps and energies."""
    sim = simulation(agg, preset, dt=dt, threads=threads, gravity=(0.0, 0.0, 0.0))
    out = sim.run(steps, output_interval=max(steps // 10, 1))
    last = out[-1]
    x = sim.position
    return {
        "steps": steps, "dt_s": sim.dt, "time_s": sim.time,
        "broken_bonds": int(len(sim.broken_bonds["step"])), "n_bonds": int(agg.n_bonds),
        "broken_fraction": len(sim.broken_bonds["step"]) / max(agg.n_bonds, 1),
        "overlap_mean_rel_start": out[0].overlap_mean_rel, "overlap_mean_rel": last.overlap_mean_rel,
        "overlap_max_rel": last.overlap_max_rel,
        "kinetic_energy_J": last.kinetic_energy, "bond_energy_J": last.bond_energy,
        "diameter_change_rel": (2 * float(np.max(np.linalg.norm(x - x.mean(0), axis=1) + agg.radius))
                                / agg.diameter - 1.0),
        "micro_crack_events": int(sim.bond_state()["events"].sum()),
    }
