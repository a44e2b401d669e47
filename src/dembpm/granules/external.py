"""Granules from files: dembpm templates (.npz, :meth:`Agglomerate.save`) and MUSEN text scenes
(:mod:`dembpm.io.musen`) as :class:`~dembpm.granules.agglomerate.Agglomerate` templates for the
SPT and MPT scenarios.

A MUSEN scene gives the spheres (positions, radii), the solid bonds with their diameter and
initial length L0 *from the file*, and compound keys.  The materials and laws come from the
chosen preset: each sphere compound is matched to the preset's core or coating material by name
(case-insensitive: MUSEN "Poraver" ↔ preset "poraver"; with a single sphere compound and no match,
it is the core); a bond's type follows its ends (core–core, core–coating, coating–coating).  What
the file's compounds and interactions say (E, ν, strengths, friction) is reported by
:func:`musen_parameters`, not applied.  Walls of the scene are not used: the SPT places its own
plates on the granule's extremes, as MUSEN's scene has them.
"""
from __future__ import annotations

import os

import numpy as np

from .. import _validate as V
from ..io import musen
from .agglomerate import Agglomerate
from .presets import Preset

TEMPLATE_SUFFIX = ".npz"


def load_granule(path: str, preset: Preset) -> Agglomerate:
    """A granule template from ``path``: a dembpm ``.npz`` template, else a MUSEN text scene."""
    if not os.path.isfile(path):
        raise V.ParameterError(f"--granule {path!r}: no such file (a dembpm .npz template or a MUSEN text scene)")
    if path.endswith(TEMPLATE_SUFFIX):
        try:
            return Agglomerate.load(path)
        except (OSError, ValueError, KeyError) as e:
            raise V.ParameterError(f"{path}: not a readable dembpm template: {e}") from None
    return from_musen(musen.read(path), preset, path)


def from_musen(scene: musen.Scene, preset: Preset, path: str = "scene") -> Agglomerate:
    """The spheres and solid bonds of a MUSEN scene as a template, centred on its centroid."""
    if scene.n_spheres == 0:
        raise V.ParameterError(f"{path}: the scene has no spheres")
    names = {preset.core.name.lower(): 0}
    if preset.coating is not None:
        names[preset.coating.name.lower()] = 1
    compounds = sorted(set(scene.sphere_compound))
    mat_of = {}
    for key in compounds:
        name = scene.compounds.get(key, {}).get("name", key).lower()
        if name in names or key.lower() in names:
            mat_of[key] = names.get(name, names.get(key.lower()))
        elif len(compounds) == 1:
            mat_of[key] = 0
        else:
            raise V.ParameterError(f"{path}: sphere compound {key!r} matches none of preset {preset.name}'s "
                                   f"materials ({', '.join(names)}); name the compounds after them")
    material = np.array([mat_of[k] for k in scene.sphere_compound], np.int64)
    if np.any(material == 1) and preset.coating is None:
        raise V.ParameterError(f"{path}: coating spheres, but preset {preset.name} has no coating material")
    index = {int(i): k for k, i in enumerate(scene.sphere_id)}
    live = scene.bond_activity[:, 1] > scene.time          # bonds already broken in the scene are left out
    bi = np.array([index[int(i)] for i in scene.bond_left[live]], np.int64)
    bj = np.array([index[int(i)] for i in scene.bond_right[live]], np.int64)
    btype = (material[bi] + material[bj]).astype(np.int64)   # 0 core-core, 1 core-coating, 2 coating-coating
    x = scene.position - scene.position.mean(axis=0)
    return Agglomerate(x, scene.radius.copy(), material, bi, bj, btype, scene.bond_diameter[live].copy(),
                       scene.bond_length[live].copy(), preset=preset.name, seed=0, relax="musen")


def musen_parameters(scene: musen.Scene) -> dict:
    """What the scene's compounds and interactions say, by name and SI unit (for comparing with a
    preset): {compound key: {property: value}}, {"KEY1-KEY2": {property: value}}."""
    comp = {k: {musen.COMPOUND_PROPERTIES.get(p, str(p)): v for p, v in c["properties"].items()}
            for k, c in scene.compounds.items()}
    inter = {f"{a}-{b}": {musen.INTERACTION_PROPERTIES.get(p, str(p)): v for p, v in props.items()}
             for a, b, props in scene.interactions}
    return {"compounds": comp, "interactions": inter}
