"""Release check: a granule left alone right after generation (no walls, no gravity, bonds and
contacts on) — what breaks, how much it swells and what overlap is left.  At the study's
parameters a granule must not break up or pre-crack by itself."""
from __future__ import annotations

import numpy as np

from ..granules.agglomerate import Agglomerate
from ..granules.presets import Preset
from .setup import simulation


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
        "diameter_m": float(agg.diameter), "nominal_diameter_m": float(preset.structure.outer_diameter),
    }


def at_rest(agg: Agglomerate, preset: Preset, time_s: float = 2e-3, dt=None) -> tuple[Agglomerate, dict]:
    """The granule after its release (theory.md (44d)): left free (no walls, no gravity) for
    ``time_s`` [s] at the advised (or given) step, so that its pre-stressed overlaps push apart
    until the bonds hold them, then taken at rest: the returned copy has the relaxed positions
    (centred), the same bonds with their L0 as generated (so they keep the tension that balances
    the overlaps), and no velocities.  Used as the template of poured MPT beds, whose settling
    criterion (44b) must not read the release's own motion as motion of the bed.  Returns the
    granule and a report (steps, broken bonds, diameter change, kinetic energy left)."""
    import dataclasses
    sim = simulation(agg, preset, dt=dt, gravity=(0.0, 0.0, 0.0))
    steps = max(int(round(time_s / sim.dt)), 1)
    last = sim.run(steps, output_interval=steps)[-1]
    x = sim.position
    x = x - x.mean(axis=0)
    broken = int(sim.n_broken_bonds)
    if broken:
        keep = sim.bond_state()["active"]
        rest = dataclasses.replace(agg, position=x, bond_i=agg.bond_i[keep], bond_j=agg.bond_j[keep],
                                   bond_type=agg.bond_type[keep], bond_diameter=agg.bond_diameter[keep],
                                   bond_length=agg.bond_length[keep])
    else:
        rest = dataclasses.replace(agg, position=x)
    return rest, {"time_s": sim.time, "steps": steps, "dt_s": sim.dt, "broken_bonds": broken,
                  "diameter_change_rel": rest.diameter / agg.diameter - 1.0,
                  "kinetic_energy_J": last.kinetic_energy}
