"""The engine simulation of a granule or a specimen with a preset: the one place where a
:class:`~dembpm.granules.presets.Preset` becomes engine objects (materials, bond models, mass
scaling) for every scenario (SPT, MPT, the release check)."""
from __future__ import annotations

from ..engine import Simulation
from ..granules.presets import Preset


def simulation(agg, preset: Preset, *, walls=(), dt=None, seed=None, threads=1, **kw) -> Simulation:
    """An engine simulation of a granule (:class:`~dembpm.granules.agglomerate.Agglomerate`) or a
    specimen with the preset's materials, bond models and mass scaling (material ids: 0 core,
    1 coating if any, last the wall).  ``seed`` defaults to the granule's; other keywords go to
    :class:`~dembpm.engine.Simulation` (gravity defaults to (0, 0, −9.81) m/s²)."""
    mats = preset.material_table()
    ids = (0, 1) if preset.coating is not None else (0, 0)
    kw.setdefault("gravity", (0.0, 0.0, -9.81))
    return Simulation(agg.particles(ids), mats, bond_models=preset.bond_models(), bonds=agg.bonds(), walls=walls,
                      dt=dt, mass_scaling=preset.mass_scaling, seed=getattr(agg, "seed", 0) if seed is None else seed,
                      threads=threads, **kw)
