"""Granules from files: dembpm templates (.npz, :meth:`Agglomerate.save`), LAMMPS bpm/sphere data
files (.data, :mod:`dembpm.io.lammps`) and MUSEN text scenes (:mod:`dembpm.io.musen`) as :class:`~dembpm.granules.agglomerate.Agglomerate` templates for the
SPT and MPT scenarios.

A MUSEN scene gives the spheres (positions, radii), the solid bonds with their diameter and
initial length L0 *from the file*, and compound keys.  The materials and laws come from the
chosen preset: each sphere compound is matched to the preset's core or coating material by name
(case-insensitive: MUSEN "Poraver" ↔ preset "poraver"; with a single sphere compound and no match,
it is the core); a bond's type follows its ends (core–core, core–coating, coating–coating).  What
the file's compounds and interactions say (E, ν, strengths, friction) is reported by
:func:`musen_parameters`; :func:`preset_from_musen` applies it to the preset on request
(``--scene-materials``) and says what the file cannot provide.  The SPT places its own plates on
the granule's extremes, or — :func:`scene_plates`, ``--scene-plates`` — uses the scene's two
plane geometries where they are, with the punch's velocity from the scene's motion.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .. import _validate as V
from ..io import lammps, musen
from . import checks
from .agglomerate import Agglomerate
from .presets import Preset

TEMPLATE_SUFFIX = ".npz"
LAMMPS_SUFFIX = ".data"


def load_granule(path: str, preset: Preset) -> Agglomerate:
    """A granule template from ``path``: a dembpm ``.npz`` template, a LAMMPS ``.data`` file (either
    suffix in any case), else a MUSEN text scene; its values checked (:func:`checked`)."""
    if not os.path.isfile(path):
        raise V.ParameterError(f"--granule {path!r}: no such file (a dembpm .npz template or a MUSEN text scene)")
    if path.lower().endswith(TEMPLATE_SUFFIX):
        return Agglomerate.load(path)
    if path.lower().endswith(LAMMPS_SUFFIX):
        return from_lammps(lammps.read(path), preset, path)
    return from_musen(musen.read(path), preset, path)


def live_bonds(scene: musen.Scene) -> np.ndarray:
    """Mask of the scene's bonds still active at its time point (broken ones are left out)."""
    return scene.bond_activity[:, 1] > scene.time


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
    live = live_bonds(scene)
    bi = np.array([index[int(i)] for i in scene.bond_left[live]], np.int64)
    bj = np.array([index[int(i)] for i in scene.bond_right[live]], np.int64)
    btype = (material[bi] + material[bj]).astype(np.int64)   # 0 core-core, 1 core-coating, 2 coating-coating
    with np.errstate(all="ignore"):                 # non-finite values are refused by the checks, by line
        x = scene.position - scene.position.mean(axis=0)
    lines, blines, bid = scene.sphere_line, scene.bond_line[live], scene.bond_id[live]
    lined = len(lines) == len(x) and len(blines) == len(bi)
    checks.check(path, scene.position, scene.radius, material, bi, bj, btype, scene.bond_diameter[live],
                 scene.bond_length[live], (lambda k: f"line {lines[k]} (sphere {scene.sphere_id[k]})") if lined else None,
                 (lambda k: f"line {blines[k]} (bond {bid[k]})") if lined else None, scene.sphere_id)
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


def _key(name: str) -> str:
    return "".join(ch for ch in name.upper() if ch.isalnum()) or "MATERIAL"


def to_musen(granule: Agglomerate, preset: Preset) -> musen.Scene:
    """A granule as a MUSEN text scene (spheres and solid bonds, no walls), with compounds for its
    materials and bond types and the preset's interactions, so that MUSEN can import it.  The
    particles' densities are written times the preset's mass scaling, as MUSEN applies it (the
    study's scene: 79 239.5 kg/m³ for Poraver; steel 7850); strengths the preset does not have are written as 1e12 Pa,
    as in MUSEN's own scenes.  Contact and bond *laws* are not part of the format."""
    mats = [preset.core] + ([preset.coating] if preset.coating is not None else [])
    n, m = len(granule), granule.n_bonds
    sc = musen.Scene()
    sc.sphere_id = np.arange(n, dtype=np.int64)
    sc.radius = granule.radius.astype(float).copy()
    sc.contact_radius = sc.radius.copy()
    sc.sphere_compound = [_key(mats[k].name) for k in granule.material]
    sc.sphere_activity = np.tile([0.0, musen.FOREVER], (n, 1))
    sc.position = granule.position.astype(float).copy()
    sc.velocity = np.zeros((n, 3))
    sc.angular_velocity = np.zeros((n, 3))
    types = list(preset.bonds)                      # core-core, core-coating, coating-coating
    ends = {"core-core": (0, 0), "core-coating": (0, -1), "coating-coating": (-1, -1)}
    bond_key = {t: (_key(mats[ends[t][0]].name) if ends[t][0] == ends[t][1] or len(mats) == 1
                    else _key(mats[ends[t][0]].name) + _key(mats[ends[t][1]].name)) + "BOND" for t in types}
    sc.bond_id = np.arange(n, n + m, dtype=np.int64)
    sc.bond_left, sc.bond_right = granule.bond_i.astype(np.int64), granule.bond_j.astype(np.int64)
    sc.bond_diameter = granule.bond_diameter.astype(float).copy()
    sc.bond_length = granule.bond_length.astype(float).copy()
    sc.bond_compound = [bond_key[types[t]] for t in granule.bond_type]
    sc.bond_activity = np.tile([0.0, musen.FOREVER], (m, 1))
    big = 1e12
    for mat in mats + [preset.wall]:
        scale = preset.mass_scaling if mat is not preset.wall else 1.0     # walls are not mass-scaled
        sc.compounds[_key(mat.name)] = {"name": mat.name.capitalize(), "properties": {
            0: mat.density * scale, 7: mat.youngs_modulus, 10: mat.poisson_ratio, 8: big, 9: big,
            15: big}}
    for t in types:
        if bond_key[t] not in set(sc.bond_compound):
            continue
        b = preset.bonds[t]
        fin = lambda v: float(v) if np.isfinite(v) else big      # noqa: E731
        sc.compounds[bond_key[t]] = {"name": bond_key[t].capitalize(), "properties": {
            0: preset.core.density * preset.mass_scaling, 7: b.youngs_modulus, 10: b.poisson_ratio,
            8: fin(b.normal_strength), 9: fin(b.shear_strength), 15: fin(b.yield_stress)}}
    for (a, b_), pp in preset.pairs.items():
        sc.interactions.append((_key(a), _key(b_), {200: pp.restitution, 201: pp.sliding_friction,
                                                     202: pp.rolling_friction}))
    return sc


def to_lammps(granule: Agglomerate, preset: Preset, molecule=None) -> lammps.Data:
    """A granule (or a specimen's spheres with ``molecule`` = granule index per sphere) as a LAMMPS
    bpm/sphere data file: atom types 1 core / 2 coating, bond types 1–3 as dembpm's, the true
    (unscaled) densities — the preset's mass scaling is said in the file's first line."""
    n, m = len(granule), granule.n_bonds
    mats = [preset.core] + ([preset.coating] if preset.coating is not None else [])
    r = granule.radius.astype(float)
    lo = (granule.position - r[:, None]).min(axis=0)
    hi = (granule.position + r[:, None]).max(axis=0)
    pad = float(hi.max() - lo.min())
    d = lammps.Data(
        atom_id=np.arange(1, n + 1, dtype=np.int64),
        molecule=(np.ones(n, np.int64) if molecule is None else np.asarray(molecule, np.int64) + 1),
        atom_type=granule.material.astype(np.int64) + 1, diameter=2.0 * r,
        density=np.array([mats[k].density for k in granule.material], float),
        position=granule.position.astype(float).copy(), velocity=np.zeros((n, 3)), angular_velocity=np.zeros((n, 3)),
        bond_id=np.arange(1, m + 1, dtype=np.int64), bond_type=granule.bond_type.astype(np.int64) + 1,
        bond_atoms=np.stack([granule.bond_i, granule.bond_j], axis=1).astype(np.int64) + 1,
        box=np.stack([lo - pad, hi + pad], axis=1), n_atom_types=len(mats), n_bond_types=len(preset.bonds),
        comment=f"dembpm granule, preset {preset.name} (atom_style bpm/sphere, units si; the study scales masses "
                f"x {preset.mass_scaling:g}, not applied here)")
    return d


def from_lammps(data: lammps.Data, preset: Preset, path: str = "data file") -> Agglomerate:
    """The spheres and bonds of a bpm/sphere data file as a template: materials from the atom
    types (1 core, 2 coating), bond types 1–3, L0 = the bonded centres' distance in the file (as
    LAMMPS sets r0), bond diameters from the preset's bond types (the file has none)."""
    if len(data.atom_id) == 0:
        raise V.ParameterError(f"{path}: no atoms")
    material = data.atom_type - 1
    if np.any(material < 0) or np.any(material > (1 if preset.coating is not None else 0)):
        raise V.ParameterError(f"{path}: atom types must be 1 (core) or 2 (coating, coated presets only) for "
                               f"preset {preset.name}; found {sorted(set(data.atom_type.tolist()))}")
    index = {int(i): k for k, i in enumerate(data.atom_id)}
    bi = np.array([index[int(i)] for i in data.bond_atoms[:, 0]], np.int64)
    bj = np.array([index[int(i)] for i in data.bond_atoms[:, 1]], np.int64)
    types = list(preset.bonds)
    bt = data.bond_type - 1
    if np.any(bt < 0) or np.any(bt >= len(types)):
        raise V.ParameterError(f"{path}: bond types must be 1..{len(types)} ({', '.join(types)}) for preset "
                               f"{preset.name}")
    diam = np.array([preset.bonds[types[t]].diameter for t in bt], float)
    with np.errstate(all="ignore"):                 # non-finite values are refused by the checks, by element
        x = data.position - data.position.mean(axis=0)
        length = data.bond_lengths()
    lined = len(data.atom_line) == len(data.atom_id) and len(data.bond_line) == len(data.bond_id)
    checks.check(path, data.position, 0.5 * data.diameter, material, bi, bj, bt, diam, length,
                 (lambda k: f"line {int(data.atom_line[k])} (atom {int(data.atom_id[k])})") if lined else None,
                 (lambda k: f"line {int(data.bond_line[k])} (bond {int(data.bond_id[k])})") if lined else None,
                 data.atom_id)
    return Agglomerate(x, 0.5 * data.diameter, material.astype(np.int64), bi, bj, bt.astype(np.int64), diam,
                       length, preset=preset.name, seed=0, relax="lammps")


def save_granule(path: str, granule: Agglomerate, preset: Preset) -> str:
    """Write a granule: ``.npz`` (dembpm template), ``.data`` (LAMMPS bpm/sphere) or anything else
    as a MUSEN text scene."""
    if path.lower().endswith(TEMPLATE_SUFFIX):
        return granule.save(path)
    if path.lower().endswith(LAMMPS_SUFFIX):
        return lammps.write(path, to_lammps(granule, preset))
    return musen.write(path, to_musen(granule, preset))


#: MUSEN writes "no limit" strengths as huge numbers (1e12 Pa in its own scenes): read as no limit
NO_LIMIT_PA = 1e12


@dataclass(frozen=True)
class ScenePlates:
    """The base and punch planes of a MUSEN SPT scene, in the frame of :func:`from_musen` (the
    spheres' centroid at the origin): heights [m], the punch speed [m/s] towards the base, the
    geometries' names and their walls' compound."""
    base_z: float
    punch_z: float
    punch_speed: float
    base_name: str
    punch_name: str
    compound: str


def scene_plates(scene: musen.Scene, path: str = "scene") -> ScenePlates:
    """The scene's two geometries as SPT plates: each a plane of triangles normal to z (the
    base's normal up, the punch's down, towards the spheres), the base at rest, the punch moving
    along −z at one velocity (its motion's single interval, else its walls' velocity)."""
    if len(scene.geometries) != 2:
        raise V.ParameterError(f"{path}: --scene-plates needs two geometries (base and punch); the scene has "
                               f"{len(scene.geometries)}")
    index = {int(w): k for k, w in enumerate(scene.wall_id)}
    normals = scene.wall_normals() if scene.n_walls else np.zeros((0, 3))
    planes = []
    for g in scene.geometries:
        rows = [index[int(w)] for w in g.walls]
        if not rows:
            raise V.ParameterError(f"{path}: geometry {g.name!r} has no walls")
        z = scene.wall_vertices[rows][:, :, 2]
        nz = normals[rows][:, 2]
        if np.ptp(z) > 1e-9 * max(1.0, float(np.max(np.abs(z)))) or not (np.all(nz > 1 - 1e-9)
                                                                         or np.all(nz < -1 + 1e-9)):
            raise V.ParameterError(f"{path}: geometry {g.name!r} is not one plane normal to z (an SPT plate)")
        iv = g.velocity_intervals()
        if len(iv) > 1 and len({tuple(i[2]) for i in iv}) > 1:
            raise V.ParameterError(f"{path}: geometry {g.name!r} changes velocity over {len(iv)} intervals; the "
                                   "SPT moves its punch at one velocity")
        if any(np.any(np.asarray(i[3]) != 0.0) for i in iv):
            raise V.ParameterError(f"{path}: geometry {g.name!r} rotates; SPT plates only translate")
        v = np.asarray(iv[0][2], float) if iv else scene.wall_velocity[rows[0]]
        compounds = {scene.wall_compound[r] for r in rows}
        planes.append((g.name, float(z.flat[0]), float(np.sign(nz[0])), v, compounds))
    moving = [p for p in planes if np.any(p[3] != 0.0)]
    if len(moving) != 1:
        raise V.ParameterError(f"{path}: --scene-plates needs one moving geometry (the punch) and one at rest; "
                               f"{len(moving)} move")
    punch = moving[0]
    base = planes[1] if punch is planes[0] else planes[0]
    if base[2] < 0 or punch[2] > 0 or not base[1] < punch[1]:
        raise V.ParameterError(f"{path}: the plates must face each other: a base below the spheres (normal +z) and "
                               "a punch above them (normal −z)")
    if punch[3][0] != 0.0 or punch[3][1] != 0.0 or punch[3][2] >= 0.0:
        raise V.ParameterError(f"{path}: the punch {punch[0]!r} must move straight down (velocity "
                               f"{tuple(float(x) for x in punch[3])} m/s)")
    if len(base[4] | punch[4]) != 1:
        raise V.ParameterError(f"{path}: the plates' walls have several compounds {sorted(base[4] | punch[4])}")
    zc = float(scene.position.mean(axis=0)[2])          # the centring of from_musen
    return ScenePlates(base[1] - zc, punch[1] - zc, float(-punch[3][2]), base[0], punch[0],
                       next(iter(base[4])))


def _limit(v: float) -> float:
    return math.inf if v >= NO_LIMIT_PA else float(v)


def preset_from_musen(scene: musen.Scene, preset: Preset, path: str = "scene", wall_compound: str | None = None,
                      granule: Agglomerate | None = None):
    """``preset`` with the scene's compounds and interactions applied, and notes in words.

    Applied: each sphere compound's E, ν and density (MUSEN has no mass scaling: the file's
    density is read as the preset's mass scaling × the true density, as the study's scene and
    :func:`to_musen` write it); each bond type's compound: E, ν, yield strength (→ yield stress),
    normal and tangential strengths (≥ 1e12 Pa: no limit); the wall compound (the plates';
    default: the only non-sphere, non-bond compound) E, ν, density; each interaction's
    restitution, sliding and rolling friction.  Not in the file, kept from the preset: the bond
    law, breakage strains, the damage scale, the contact model, the mass scaling."""
    if scene.n_spheres == 0:
        raise V.ParameterError(f"{path}: the scene has no spheres")
    granule = from_musen(scene, preset, path) if granule is None else granule     # its materials and bond types
    mats = [preset.core] + ([preset.coating] if preset.coating is not None else [])
    comp = scene.compounds
    changes, notes = {}, []

    def props(key):
        if key not in comp:
            raise V.ParameterError(f"{path}: compound {key!r} is used but not defined (no line 32 for it)")
        return comp[key]["properties"]

    mat_key = {}
    for key, m in zip(scene.sphere_compound, granule.material):
        mat_key.setdefault(int(m), key)
    for m, key in sorted(mat_key.items()):
        pr, name = props(key), mats[m].name
        for pid, field_ in ((7, "youngs_modulus"), (10, "poisson_ratio")):
            if pid in pr:
                changes[f"{'core' if m == 0 else 'coating'}.{field_}"] = float(pr[pid])
        if 0 in pr:
            changes[f"{'core' if m == 0 else 'coating'}.density"] = float(pr[0]) / preset.mass_scaling
            notes.append(f"{name}: density {pr[0]:g} kg/m³ in the file read as {pr[0] / preset.mass_scaling:g} kg/m³ "
                         f"× the preset's mass scaling {preset.mass_scaling:g}")
    types = list(preset.bonds)
    bkeys = [k for k, a in zip(scene.bond_compound, live_bonds(scene)) if a]
    for t in range(len(types)):
        keys = {k for k, bt in zip(bkeys, granule.bond_type) if bt == t}
        if not keys:
            continue
        if len(keys) > 1:
            raise V.ParameterError(f"{path}: {types[t]} bonds have several compounds {sorted(keys)}; one per bond type")
        pr = props(next(iter(keys)))
        for pid, field_ in ((7, "youngs_modulus"), (10, "poisson_ratio")):
            if pid in pr:
                changes[f"bond.{types[t]}.{field_}"] = float(pr[pid])
        for pid, field_ in ((15, "yield_stress"), (8, "normal_strength"), (9, "shear_strength")):
            if pid in pr:
                changes[f"bond.{types[t]}.{field_}"] = _limit(pr[pid])
    if wall_compound is None:
        used = set(scene.sphere_compound) | set(scene.bond_compound)
        rest = sorted(set(scene.wall_compound) or (set(comp) - used))
        wall_compound = rest[0] if len(rest) == 1 else None
    if wall_compound is not None:
        pr = props(wall_compound)
        for pid, field_ in ((7, "youngs_modulus"), (10, "poisson_ratio"), (0, "density")):
            if pid in pr:
                changes[f"wall.{field_}"] = float(pr[pid])
    else:
        notes.append(f"no single wall compound in the file: the plates keep the preset's {preset.wall.name}")
    name_of = {key: mats[m].name for m, key in mat_key.items()}
    if wall_compound is not None:
        name_of[wall_compound] = preset.wall.name
    for a, b, pr in scene.interactions:
        if a not in name_of or b not in name_of:
            continue                                          # a pair of compounds not in this SPT
        pair = f"{name_of[a]}-{name_of[b]}"
        for pid, field_ in ((200, "restitution"), (201, "sliding_friction"), (202, "rolling_friction")):
            if pid in pr:
                changes[f"pair.{pair}.{field_}"] = float(pr[pid])
    try:
        out = preset.override(**changes)
    except V.ParameterError as e:
        raise V.ParameterError(f"{path}: its compounds give a value the preset refuses: {e}") from None
    notes.append("not in a MUSEN scene, kept from preset " + preset.name + ": the bond law ("
                 + ", ".join(f"{k} {b.law}" for k, b in out.bonds.items()) + "), breakage strains, damage scale, the "
                 "contact model (Hertz–Mindlin), the mass scaling")
    return out, changes, notes


#: where an external granule's plates and materials come from
SOURCES = ("preset", "scene")


@dataclass
class External:
    """An external granule with what a scene adds: the preset to run it with (the scene's
    materials applied, or the chosen preset), the scene's plates (or None), notes in words."""
    granule: Agglomerate
    preset: Preset
    plates: ScenePlates | None
    changes: dict
    notes: list


def load_external(path: str, preset: Preset, *, plates: str = "preset", materials: str = "preset") -> External:
    """:func:`load_granule`, and for a MUSEN scene on request its plates (``plates="scene"``) and
    its compounds and interactions as materials (``materials="scene"``)."""
    for what, v in (("plates", plates), ("materials", materials)):
        if v not in SOURCES:
            raise V.ParameterError(f"{what} = {v!r} must be one of {SOURCES}")
    if "scene" in (plates, materials):
        if path.lower().endswith((TEMPLATE_SUFFIX, LAMMPS_SUFFIX)):
            raise V.ParameterError(f"--scene-{'plates' if plates == 'scene' else 'materials'}: {path} is not a "
                                   "MUSEN text scene (a .npz template or a LAMMPS data file has neither plates nor "
                                   "compounds)")
        if not os.path.isfile(path):
            raise V.ParameterError(f"--granule {path!r}: no such file")
        scene = musen.read(path)
        pl = scene_plates(scene, path) if plates == "scene" else None
        granule = from_musen(scene, preset, path)    # materials matched by name: the same for the new preset
        changes, notes = {}, []
        if materials == "scene":
            preset, changes, notes = preset_from_musen(scene, preset, path,
                                                       wall_compound=pl.compound if pl is not None else None,
                                                       granule=granule)
        return External(granule, preset, pl, changes, notes)
    return External(load_granule(path, preset), preset, None, {}, [])
