"""Poured MPT beds: granules that fall and settle under gravity in the cylinder, theory.md (44b),
(44c).

Two ways to pour (``MPT(pour=...)``):

* ``"granules"``: the bonded granules themselves fall from a loose pile and settle — every
  sphere, bond and contact from the first step;
* ``"spheres"`` (default): each granule first falls as one sphere of its bounding diameter and
  its own mass (theory.md (44c)) — a few thousand spheres instead of a million — then the
  bonded granules, at random orientations, replace the spheres where those came to rest and the
  bed settles once more with the full physics.  The second stage starts at rest with the
  granules already touching, so it is short.

A bed counts as settled when the kinetic energy of the granules' centres of mass is below a
fraction of the potential energy released (44b): the vibration inside a granule (its
pre-stressed bonds ring on after release, bonds are undamped) is not motion of the bed.
"""
from __future__ import annotations

import logging
import math
import time

import numpy as np

from .. import _validate as V
from ..engine import Simulation
from ..engine.materials import MaterialTable
from ..engine.simulation import Particles
from ..granules.presets import Preset
from ..granules.specimen import cylinder_walls

log = logging.getLogger(__name__)

POUR_MODES = ("spheres", "granules")
MIN_DROP_DIAMETERS = 0.05    # granules' stage: energy floor of (44b), a sinking of 5 % of the smallest sphere
LOG_EVERY_S = 10.0
G = 9.81                      # m/s²: a pour falls at the true acceleration (44b)            # wall seconds between progress lines while settling


def centre_of_mass_kinetic_energy(mass: np.ndarray, velocity: np.ndarray, group: np.ndarray,
                                  n_groups: int) -> float:
    """Σ_k ½ M_k |V_k|² [J] over the groups (granules) k, V_k the mass-weighted mean velocity
    of group k (theory.md (44b))."""
    M = np.bincount(group, weights=mass, minlength=n_groups)
    P = np.stack([np.bincount(group, weights=mass * velocity[:, a], minlength=n_groups) for a in range(3)], axis=1)
    live = M > 0
    return float(0.5 * np.sum(np.sum(P[live] ** 2, axis=1) / M[live]))


def settle(sim: Simulation, group: np.ndarray, n_groups: int, *, fraction: float, max_time: float,
           min_drop: float = 0.0, label: str = "pouring") -> dict:
    """Run ``sim`` (under gravity) until the granules' centre-of-mass kinetic energy is below
    ``fraction`` of the potential energy released since the call (in this stage: a stage that
    starts on an already settled bed must still come to rest from its own sag), or of the
    potential energy of the whole load sinking by ``min_drop`` [m] if that is larger (a bed that
    barely sags); checked every millisecond of simulated time.  A bed still moving after
    ``max_time`` [s] of this stage is a :class:`ParameterError`."""
    t0, step0, time0 = time.perf_counter(), sim.step, sim.time
    z0 = sim.position[:, 2].copy()
    weight = sim.mass * abs(float(sim.gravity[2])) / sim.mass_scaling        # true weights [N]
    floor = float(np.sum(weight)) * min_drop
    between = max(int(round(1e-3 / sim.dt)), 1)          # steps between two checks (1 ms)
    last = t0
    while True:
        sim.run(between, output_interval=between)
        released = float(np.sum(weight * (z0 - sim.position[:, 2])))
        ke = centre_of_mass_kinetic_energy(sim.mass, sim.velocity, group, n_groups)
        if ke < fraction * max(released, floor) and max(released, floor) > 0:
            break
        if time.perf_counter() - last > LOG_EVERY_S:
            last = time.perf_counter()
            log.info("%s: t = %.4g s, kinetic / released energy %.3g (target %g), %.1f s wall", label,
                     sim.time - time0, ke / released if released > 0 else float("inf"), fraction,
                     time.perf_counter() - t0)
        if sim.time - time0 > max_time:
            raise V.ParameterError(f"the poured bed did not settle within max_settle_time = {max_time:g} s "
                                   f"({label}: centre-of-mass kinetic energy {ke:.3e} J, released {released:.3e} J): "
                                   f"raise max_settle_time (s) or settled_fraction (-)")
    log.info("%s: settled after %.4g s (%d steps, %.1f s wall), kinetic / released energy %.3g", label,
             sim.time - time0, sim.step - step0, time.perf_counter() - t0, ke / released)
    return {"time_s": sim.time - time0, "steps": sim.step - step0, "dt_s": sim.dt,
            "wall_time_s": time.perf_counter() - t0, "kinetic_energy_J": ke, "potential_energy_released_J": released,
            "n_particles": sim.n_particles, "min_drop_m": min_drop}


def proxy_material_table(preset: Preset, granule_mass: float, bounding_radius: float):
    """The preset's materials with the granule's outer material (coating if any, else core) given
    the density that makes a sphere of the bounding radius as heavy as the granule (unscaled)
    — theory.md (44c).  Returns (table, material id of the proxies)."""
    outer = preset.coating if preset.coating is not None else preset.core
    rho = granule_mass / (4.0 / 3.0 * math.pi * bounding_radius ** 3)
    table = preset.material_table()
    mats = tuple(m.replace(density=rho) if m.name == outer.name else m for m in table.materials)
    return MaterialTable(mats, dict(table.pairs)), 1 if preset.coating is not None else 0


def pour_proxies(centres: np.ndarray, bounding_radius: float, granule_mass: float, preset: Preset, *,
                 cylinder_diameter: float, seed: int, fraction: float, max_time: float,
                 threads: int = 1) -> tuple[np.ndarray, dict]:
    """Stage 1 of ``pour="spheres"``: one sphere per granule (bounding radius [m], the granule's
    mass [kg, unscaled]) falls from ``centres`` (K×3 [m]) in the cylinder on the base plate and
    settles (44b).  Returns the settled centres and the stage's report."""
    table, mid = proxy_material_table(preset, granule_mass, bounding_radius)
    K = len(centres)
    top = float(np.max(centres[:, 2])) + 2.0 * bounding_radius
    walls = cylinder_walls(cylinder_diameter, top, preset.wall.name)      # the punch at rest as a lid
    sim = Simulation(Particles(centres, np.full(K, bounding_radius), np.full(K, mid)), table, walls=walls,
                     mass_scaling=preset.mass_scaling, seed=seed, threads=threads,
                     gravity=(0.0, 0.0, -G * preset.mass_scaling))                  # falls at g (44b)
    rep = settle(sim, np.arange(K), K, fraction=fraction, max_time=max_time, label="pouring (spheres)")
    c = sim.position
    rep["bed_height_m"] = float(np.max(c[:, 2]) + bounding_radius)
    return c, rep
