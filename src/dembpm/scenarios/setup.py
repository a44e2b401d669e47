"""The engine simulation of a granule or a specimen with a preset: the one place where a
:class:`~dembpm.granules.presets.Preset` becomes engine objects (materials, bond models, mass
scaling) for every scenario (SPT, MPT, the release check)."""
from __future__ import annotations

import math

from .._validate import ParameterError
from ..engine import Simulation
from ..granules.presets import Preset

#: the most time steps a scenario may ask for (at 1 µs a step, about three hours; far beyond any
#: study's runs): more is a mistyped --dt or --velocity, refused before the run
MAX_STEPS = 10 ** 10


def step_count(travel_m: float, velocity: float, dt: float) -> int:
    """The steps [count] a punch at ``velocity`` [m/s] takes for ``travel_m`` [m] at time step
    ``dt`` [s]; ParameterError (naming --velocity and --dt) if that is less than one step — the
    first step alone would carry the punch past its travel — or more than MAX_STEPS."""
    n = travel_m / velocity / dt
    if not n >= 1.0:
        raise ParameterError(f"--velocity {velocity:g} m/s with dt = {dt:.3g} s moves the punch {velocity * dt:.3g} m "
                             f"in one step, more than its whole travel of {travel_m:.3g} m: give a lower --velocity "
                             "(or a smaller --dt)")
    if not n <= MAX_STEPS:
        raise ParameterError(f"--dt {dt:.3g} s with --velocity {velocity:g} m/s makes {n:.3g} steps for a travel of "
                             f"{travel_m:.3g} m, more than the {MAX_STEPS:.0e} accepted: give a larger --dt (or "
                             "'advised') or a higher --velocity")
    return int(math.ceil(n))


def output_interval(steps: int, outputs: int) -> int:
    """Steps between outputs for ``outputs`` output points over ``steps`` steps; ParameterError
    (naming --outputs) if there are more outputs than steps: at most one output per step."""
    if outputs > steps:
        raise ParameterError(f"--outputs {outputs} is more than the run's {steps} steps: at most one output per step "
                             f"(accepted: 2 … {steps}; or a smaller --dt)")
    return max(steps // outputs, 1)


def simulation(agg, preset: Preset, *, walls=(), dt=None, seed=None, threads=1, **kw) -> Simulation:
    """An engine simulation of a granule (:class:`~dembpm.granules.agglomerate.Agglomerate`) or a
    specimen with the preset's materials, bond models and mass scaling (material ids: 0 core,
    1 coating if any, last the wall).  ``seed`` defaults to the granule's; other keywords go to
    :class:`~dembpm.engine.Simulation` (gravity defaults to (0, 0, −9.81) m/s², contacts between
    bonded spheres to the preset's setting)."""
    mats = preset.material_table()
    ids = (0, 1) if preset.coating is not None else (0, 0)
    kw.setdefault("gravity", (0.0, 0.0, -9.81))
    kw.setdefault("contacts_between_bonded", preset.contacts_between_bonded)
    return Simulation(agg.particles(ids), mats, bond_models=preset.bond_models(), bonds=agg.bonds(), walls=walls,
                      dt=dt, mass_scaling=preset.mass_scaling, seed=getattr(agg, "seed", 0) if seed is None else seed,
                      threads=threads, **kw)
