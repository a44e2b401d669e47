"""Time series of a compression run shared by the SPT and the MPT: wall displacement and force
(the punch force as the mean over each output interval, and at the interval's last step as
MUSEN saves it),
bond and contact counts, overlaps and energies at each output (SI units in the column names)."""
from __future__ import annotations

import numpy as np


def punch_curve(outputs, punch: int) -> tuple:
    """(displacement [m], punch force [N] (mean over each output interval), active bonds) of
    the outputs: the columns the crushing rule reads (the same arrays :func:`series_of` gives)."""
    return (np.array([-x.wall_displacement[punch, 2] for x in outputs]),
            np.array([x.wall_force_mean[punch, 2] for x in outputs]),
            np.array([x.active_bonds for x in outputs], dtype=np.int64))


def series_of(sim, punch: int, base: int) -> dict:
    """Series of the recorded outputs; ``punch`` and ``base`` are wall indices."""
    o = sim.outputs
    b0 = sim.n_bonds
    u, F, bonds = punch_curve(o, punch)
    return {
        "time_s": np.array([x.time for x in o]),
        "displacement_m": u,
        "punch_force_N": F,                                                            # mean over the interval
        "punch_force_last_step_N": np.array([x.wall_force[punch, 2] for x in o]),     # as MUSEN saves it
        "base_force_N": np.array([-x.wall_force_mean[base, 2] for x in o]),
        "active_bonds": bonds,
        "bonds_change_rel": np.array([(x.active_bonds - b0) / max(b0, 1) for x in o]),
        "contacts": np.array([x.contacts for x in o], dtype=np.int64),
        "overlap_mean_rel": np.array([x.overlap_mean_rel for x in o]),
        "overlap_max_rel": np.array([x.overlap_max_rel for x in o]),
        "kinetic_energy_J": np.array([x.kinetic_energy for x in o]),
        "bond_energy_J": np.array([x.bond_energy for x in o]),
        "contact_energy_J": np.array([x.contact_energy for x in o]),
        "removed_particles": np.array([x.removed_particles for x in o], dtype=np.int64),
        "through_wall": np.array([x.through_wall for x in o], dtype=np.int64),
    }


def energy_start(out) -> dict:
    """The record :func:`energy_budget` counts from and keeps up to date [J, m], taken from an
    output (an engine ``Output``) — the first of a run: kinetic plus stored elastic energy
    (bonds, contacts), the kinetic energy removed particles carried off so far, the walls'
    positions, the walls' work since (0) and the last output counted.  (Not the state before
    the first step: the contacts, and so the energy stored in a pre-compressed bed's overlaps,
    exist only once the first step has built the neighbour list.)"""
    return {"step": int(out.step), "energy_J": out.kinetic_energy + out.bond_energy + out.contact_energy,
            "removed_kinetic_energy_J": out.removed_kinetic_energy, "wall_position_m": out.wall_position.tolist(),
            "work_J": 0.0, "counted_step": int(out.step)}


def energy_budget(sim, start: dict) -> tuple[float, float]:
    """(kinetic energy given to the particles, the most it can be) [J] at the last output, for a
    run whose only energy sources are its walls and gravity (theory.md (48c)), counted from
    ``start`` (:func:`energy_start`, which this brings up to date: the walls' work of the outputs
    since it was last called is added, so each output is counted once).  The kinetic energy
    includes what removed particles carried off since (a run that blows up throws its particles
    out of the domain).  Nothing can give the particles more than was there — kinetic plus
    stored elastic energy (bonds, contacts) — plus the walls' work since (per output interval:
    −(mean reaction on the wall) · (its displacement), exact for a wall at constant velocity),
    plus the most gravity can do (the particles' weight times the domain's diagonal).
    Dissipation only lowers it."""
    o = sim.outputs
    if not o or o[-1].step <= start["step"]:
        return 0.0, float("inf")
    k = len(o)
    while k > 0 and o[k - 1].step > start["counted_step"]:      # the outputs not counted yet
        k -= 1
    before = np.asarray(start["wall_position_m"], float).reshape(-1, 3)
    for b in o[k:]:
        start["work_J"] -= float(np.sum(b.wall_force_mean * (b.wall_position - before)))
        before = b.wall_position
    start["wall_position_m"], start["counted_step"] = before.tolist(), int(o[-1].step)
    ke = o[-1].kinetic_energy + o[-1].removed_kinetic_energy - start["removed_kinetic_energy_J"]
    lo, hi = (np.asarray(c, float) for c in sim.domain)
    weight = float(np.sum(sim.mass)) * float(np.linalg.norm(sim.gravity)) / sim.mass_scaling
    return ke, start["energy_J"] + max(start["work_J"], 0.0) + weight * float(np.linalg.norm(hi - lo))


def energy_growth(sim, start: dict, factor: float) -> str | None:
    """A diagnostic if the kinetic energy exceeds ``factor`` × :func:`energy_budget`'s bound (the
    run has blown up: energy made from nothing, as an unstable time step makes it), else None."""
    ke, most = energy_budget(sim, start)
    if ke > factor * most:
        return (f"energy growth: the kinetic energy given to the particles, {ke:.4g} J (removed ones' included), "
                f"exceeds {factor:g} x the {most:.4g} J that the walls, gravity and the initial stored energy can "
                "have given the particles")
    return None


def quasi_static_ratio(s) -> float:
    """Median kinetic / elastic energy over the loaded part of the run (small = quasi-static)."""
    el = s["bond_energy_J"] + s["contact_energy_J"]
    sel = s["punch_force_N"] > 0.05 * max(float(np.max(s["punch_force_N"])), 1e-300)
    if not np.any(sel):
        return float("nan")
    return float(np.median(s["kinetic_energy_J"][sel] / np.maximum(el[sel], 1e-300)))


#: a punch that moves more than this fraction of the smallest sphere radius in one step is suspect
#: (contact overlaps are ~1 % of a radius: the contacts cannot follow such a punch)
PUNCH_STEP_WARN_REL = 0.01


def suspect_run(sim, punch_speed: float) -> list[str]:
    """Warnings for a run whose result can be computed but is suspect: no bonds at all (nothing to
    break), or a punch that moves more than :data:`PUNCH_STEP_WARN_REL` of the smallest sphere
    radius per time step."""
    out = []
    if sim.n_bonds == 0:
        out.append("the granule has no bonds: its spheres are loose and nothing can break (a template or scene "
                   "without bonds?); the curve is that of loose spheres")
    r = sim.radius
    if len(r):
        rel = abs(punch_speed) * sim.dt / float(np.min(r))
        if rel > PUNCH_STEP_WARN_REL:
            out.append(f"the punch moves {100 * rel:.3g} % of the smallest sphere radius per time step (more than "
                       f"{100 * PUNCH_STEP_WARN_REL:g} %): the contacts cannot follow it; lower the punch velocity "
                       "(--velocity) or the time step (--dt)")
    return out
