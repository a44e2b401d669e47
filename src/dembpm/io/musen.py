"""MUSEN text scenes (MUSEN's IMPORT_FROM_TEXT / EXPORT_TO_TEXT format), read and written.

The format (docs/theory.md has no equations for it; this docstring is its summary): one object or
scene item per line, whitespace separated, SI units, each line led by an integer tag.

* Object lines ``0 ID 1 TYPE 5 GEOMETRY… 23 COMPOUND 24 T_ON T_OFF 2 T <time-dependent tags>``:
  TYPE 1 sphere (geometry ``R Rc``), 9 solid bond (``LEFT RIGHT DIAMETER L0``), 14 triangular wall
  (no geometry).  Time-dependent tags, by arity: 10 (3) acceleration, 11 (3) angular
  acceleration, 12 (3) coordinates, 15 (3) velocity, 16 (3) angular velocity, 17 (3) angles,
  18 (1) force magnitude, 20 (3) force, 31 (4) orientation quaternion, 36 (9) stress tensor,
  37 (1) temperature, 42 (3) principal stresses, 43 (3; 1 on a bond line, as MUSEN's exporter
  writes it) total torque, 44 (9) wall vertices, 45 (3) bond tangential overlap.
* Scene lines: 22 domain ``xmin ymin zmin xmax ymax zmax``; 25 geometry ``NAME KEY …`` followed by
  26 (its motion) and 27 ``N id…`` (its walls); 28/29/30 flags; 32 compound ``KEY NAME (prop
  value)…``; 33 interaction ``KEY1 KEY2 (prop value)…``; 34, 38–41 (mixtures, analysis volumes,
  generator settings).

What a scene keeps: every sphere, bond and wall with its id, geometry, compound, activity
interval and its state at the first time point (coordinates, velocity, angular velocity,
orientation when given; wall vertices and velocity); geometries with their motion and walls;
compounds and interactions with all their properties; the domain and the flags.  Lines it does
not interpret (34, 38–41 and unknown scene tags) are kept verbatim and written back; the
time-dependent values it does not keep (forces, stresses, accelerations, …) and later time
points are dropped — :attr:`Scene.skipped` says which, and :func:`read` warns once.  Numbers are
written with ``repr`` (the shortest text that reads back to the same double): a scene read,
written and read again is the same to the last bit.  A malformed line is a
:class:`~dembpm.errors.ParameterError` naming the file, the line number and the problem.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._validate import read_text
from ..errors import ParameterError
from .atomic import write_text

SPHERE, SOLID_BOND, TRIANGLE = 1, 9, 14
#: geometry (tag 5) values per object type
GEOMETRY_ARITY = {SPHERE: 2, SOLID_BOND: 4, TRIANGLE: 0}
#: time-dependent tag -> number of values
TIME_ARITY = {10: 3, 11: 3, 12: 3, 15: 3, 16: 3, 17: 3, 18: 1, 20: 3, 31: 4, 36: 9, 37: 1, 42: 3, 43: 3, 44: 9,
              45: 3}
TIME_NAMES = {10: "acceleration", 11: "angular acceleration", 12: "coordinates", 15: "velocity",
              16: "angular velocity", 17: "angles", 18: "force magnitude", 20: "force", 31: "orientation",
              36: "stress tensor", 37: "temperature", 42: "principal stresses", 43: "total torque",
              44: "wall vertices", 45: "bond tangential overlap"}
#: arities that differ by object type: MUSEN's exporter writes a bond's total torque (43) as one value
TYPE_ARITY = {SOLID_BOND: {43: 1}}
KEPT = {SPHERE: (12, 15, 16, 31), SOLID_BOND: (), TRIANGLE: (44, 15)}
FOREVER = 1e300
#: compound property ids (tag 32) and interaction property ids (tag 33)
COMPOUND_PROPERTIES = {0: "density_kg_m3", 1: "heat_capacity", 2: "dynamic_viscosity", 3: "thermal_conductivity",
                       7: "youngs_modulus_Pa", 8: "normal_strength_Pa", 9: "tangential_strength_Pa",
                       10: "poisson_ratio", 11: "surface_energy", 12: "atomic_volume", 13: "surface_tension",
                       14: "thermal_expansion", 15: "yield_strength_Pa"}
INTERACTION_PROPERTIES = {200: "restitution", 201: "sliding_friction", 202: "rolling_friction"}
FLAGS = {28, 29, 30}          # periodic boundaries, anisotropy, contact radius: kept as they are
VERBATIM = FLAGS | {34, 38, 39, 40, 41}


@dataclass
class Geometry:
    """A named rigid body of walls: ``header`` the tokens after name and key on its 25 line,
    ``motion`` the tokens of its 26 line, ``walls`` the ids of its 27 line."""
    name: str
    key: str
    header: list = field(default_factory=list)
    motion: list = field(default_factory=list)
    walls: list = field(default_factory=list)

    def velocity_intervals(self) -> list[tuple]:
        """``[(t0, t1, (vx, vy, vz), (wx, wy, wz), (cx, cy, cz)), …]`` from a ``26 1 N …`` motion."""
        m = self.motion
        if len(m) < 2 or m[0] == "0":
            return []
        try:
            n = int(m[1])
            vals = [float(x) for x in m[2:]]
        except ValueError:
            raise ParameterError(f"geometry {self.name!r}: its motion (26) line is '26 1 N' and 11 numbers per "
                                 f"interval, not {' '.join(m)[:80]!r}") from None
        if n < 0 or len(vals) != 11 * n:
            raise ParameterError(f"geometry {self.name!r}: motion has {len(vals)} values for {n} interval(s), "
                                 "expected 11 per interval")
        if not all(math.isfinite(v) or abs(v) == math.inf and k % 11 == 1 for k, v in enumerate(vals)):
            raise ParameterError(f"geometry {self.name!r}: its motion has values that are not finite numbers")
        out = []
        for k in range(n):
            v = vals[11 * k:11 * (k + 1)]
            if not v[0] <= v[1]:
                raise ParameterError(f"geometry {self.name!r}: motion interval {k + 1} ends ({v[1]!r} s) before it "
                                     f"begins ({v[0]!r} s)")
            out.append((v[0], v[1], tuple(v[2:5]), tuple(v[5:8]), tuple(v[8:11])))
        return out


@dataclass
class Scene:
    """A MUSEN text scene; arrays are in file order, ids as in the file."""
    sphere_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sphere_compound: list = field(default_factory=list)
    sphere_activity: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    orientation: np.ndarray | None = None              # N×4 quaternions when the file gives them
    bond_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    bond_left: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    bond_right: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    bond_diameter: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bond_length: np.ndarray = field(default_factory=lambda: np.zeros(0))
    bond_compound: list = field(default_factory=list)
    bond_activity: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    wall_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    wall_vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))
    wall_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    wall_compound: list = field(default_factory=list)
    wall_activity: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    time: float = 0.0                                  # the time point the states belong to
    geometries: list = field(default_factory=list)
    compounds: dict = field(default_factory=dict)      # key -> {"name": str, "properties": {id: value}}
    interactions: list = field(default_factory=list)   # (key1, key2, {id: value})
    domain: tuple | None = None
    verbatim: list = field(default_factory=list)       # scene lines kept as read (tokens)
    skipped: list = field(default_factory=list)        # what the reader dropped, in words
    sphere_line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # file line of each (read only)
    bond_line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_spheres(self) -> int:
        return len(self.sphere_id)

    @property
    def n_bonds(self) -> int:
        return len(self.bond_id)

    @property
    def n_walls(self) -> int:
        return len(self.wall_id)

    def wall_normals(self) -> np.ndarray:
        """Unit normals (v2 − v1) × (v3 − v1) of the triangles: they point to the particles' side."""
        v = self.wall_vertices
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def compound_property(self, key: str, prop: int | str) -> float | None:
        """A compound's property by id (7) or name ("youngs_modulus_Pa"); None if the file has none."""
        if isinstance(prop, str):
            ids = [k for k, v in COMPOUND_PROPERTIES.items() if v == prop]
            if not ids:
                raise ParameterError(f"unknown compound property {prop!r}; known: {', '.join(COMPOUND_PROPERTIES.values())}")
            prop = ids[0]
        return self.compounds.get(key, {}).get("properties", {}).get(prop)


class _Line:
    def __init__(self, path, number, tokens):
        self.path, self.number, self.tokens, self.k = path, number, tokens, 0

    def fail(self, what):
        raise ParameterError(f"{self.path}: line {self.number}: {what}")

    def take(self, n=1, kind=float):
        if self.k + n > len(self.tokens):
            self.fail(f"expected {n} more value(s) after {' '.join(self.tokens[:self.k])[-40:]!r}, the line ends")
        out = []
        for tok in self.tokens[self.k:self.k + n]:
            try:
                out.append(kind(tok))
            except ValueError:
                self.fail(f"{tok!r} is not {'an integer' if kind is int else 'a number'}")
            if kind is int and abs(out[-1]) > 2 ** 62:
                self.fail(f"{tok!r}: an id, tag or count beyond 2^62")
        self.k += n
        return out

    def more(self):
        return self.k < len(self.tokens)


def _number(tok, line):
    try:
        return float(tok)
    except ValueError:
        line.fail(f"{tok!r} is not a number")


def _pairs(line, start, what):
    props = {}
    toks = line.tokens[start:]
    if len(toks) % 2:
        line.fail(f"{what}: properties come as id value pairs, {len(toks)} tokens left")
    for k in range(0, len(toks), 2):
        try:
            pid = int(toks[k])
        except ValueError:
            line.fail(f"{what}: property id {toks[k]!r} is not an integer")
        props[pid] = _number(toks[k + 1], line)
    return props


def read(path: str, warn: bool = True) -> Scene:
    """The scene in a MUSEN text file (see the module docstring).  ``warn``: one warning listing
    what was skipped (also in ``Scene.skipped``)."""
    raw = read_text(path, "a MUSEN text scene")
    lines = raw.splitlines()
    if lines and not raw.endswith(("\n", "\r")) and lines[-1].strip():
        raise ParameterError(f"{path}: line {len(lines)}: the last line has no line break: the file seems cut short "
                             "(MUSEN ends every line with one; add it if the line is complete)")
    sph, bnd, wal = [], [], []
    sc = Scene()
    dropped_tags, dropped_types, later_times, times = set(), set(), 0, set()
    for number, text in enumerate(lines, 1):
        tokens = text.split()
        if not tokens:
            continue
        line = _Line(path, number, tokens)
        try:
            tag = int(tokens[0])
        except ValueError:
            line.fail(f"a line starts with an integer tag, not {tokens[0]!r}")
        if tag == 0:
            line.k = 1
            obj = {"id": line.take(1, int)[0], "type": None, "geometry": None, "compound": "", "activity": (0.0, FOREVER),
                   "state": {}}
            state_time = None
            while line.more():
                t = line.take(1, int)[0]
                if t == 1:
                    obj["type"] = line.take(1, int)[0]
                elif t == 5:
                    if obj["type"] is None:
                        line.fail("geometry (tag 5) before the object type (tag 1)")
                    if obj["type"] not in GEOMETRY_ARITY:
                        break                                  # an unsupported object type: skipped below
                    obj["geometry"] = line.take(GEOMETRY_ARITY[obj["type"]])
                elif t == 23:
                    if not line.more():
                        line.fail("compound key (tag 23) missing")
                    obj["compound"] = line.tokens[line.k]
                    line.k += 1
                elif t == 24:
                    obj["activity"] = tuple(line.take(2))
                elif t == 2:
                    tp = line.take(1)[0]
                    if state_time is None:
                        state_time = tp
                    else:
                        later_times += 1
                        break                                  # later time points are not kept
                elif t in TIME_ARITY:
                    if state_time is None:
                        line.fail(f"time-dependent tag {t} before the time tag 2")
                    vals = line.take(TYPE_ARITY.get(obj["type"], {}).get(t, TIME_ARITY[t]))
                    obj["state"][t] = vals
                else:
                    line.fail(f"unknown object tag {t} (its number of values is unknown, so the line cannot be read)")
            typ = obj["type"]
            if typ is None:
                line.fail("object without a type (tag 1)")
            if typ not in GEOMETRY_ARITY:
                dropped_types.add(typ)
                continue
            if obj["geometry"] is None:
                line.fail(f"object {obj['id']} of type {typ} without its geometry (tag 5)")
            if state_time is not None:
                times.add(state_time)
            for t in obj["state"]:
                if t not in KEPT[typ]:
                    dropped_tags.add((typ, t))
            (sph if typ == SPHERE else bnd if typ == SOLID_BOND else wal).append((number, obj))
        elif tag == 22:
            line.k = 1
            sc.domain = tuple(line.take(6))
        elif tag == 25:
            if len(tokens) < 3:
                line.fail("a geometry line is '25 NAME KEY …'")
            sc.geometries.append(Geometry(tokens[1], tokens[2], tokens[3:]))
        elif tag == 26:
            if not sc.geometries:
                line.fail("a motion line (26) before any geometry (25)")
            sc.geometries[-1].motion = tokens[1:]
            try:
                sc.geometries[-1].velocity_intervals()
            except ParameterError as e:
                line.fail(str(e))
        elif tag == 27:
            if not sc.geometries:
                line.fail("a wall list (27) before any geometry (25)")
            line.k = 1
            n = line.take(1, int)[0]
            if n < 0:
                line.fail(f"a wall list of {n} walls")
            sc.geometries[-1].walls = line.take(n, int)
        elif tag == 32:
            if len(tokens) < 3:
                line.fail("a compound line is '32 KEY NAME (property value)…'")
            sc.compounds[tokens[1]] = {"name": tokens[2], "properties": _pairs(line, 3,
                                                                                f"compound {tokens[1]}")}
        elif tag == 33:
            if len(tokens) < 3:
                line.fail("an interaction line is '33 KEY1 KEY2 (property value)…'")
            sc.interactions.append((tokens[1], tokens[2], _pairs(line, 3,
                                                                 f"interaction {tokens[1]}-{tokens[2]}")))
        else:
            sc.verbatim.append(tokens)
            if tag not in VERBATIM:
                sc.skipped.append(f"line {number}: unknown scene tag {tag} (kept as it is, not interpreted)")
    ids = [o["id"] for _, o in sph + bnd + wal]
    if len(set(ids)) != len(ids):
        seen, dup = set(), None
        for n_, o in sph + bnd + wal:
            if o["id"] in seen:
                dup = (n_, o["id"])
                break
            seen.add(o["id"])
        raise ParameterError(f"{path}: line {dup[0]}: object id {dup[1]} is used twice (ids are unique over spheres, "
                             "bonds and walls)")
    if len(times) > 1:
        raise ParameterError(f"{path}: objects at different time points {sorted(times)[:3]}: a scene is one time point")
    sc.time = times.pop() if times else 0.0
    for number, o in sph + bnd + wal:
        if o["compound"] and o["compound"] not in sc.compounds:
            raise ParameterError(f"{path}: line {number}: compound {o['compound']!r} is not defined: a scene has a "
                                 "'32 KEY NAME …' line for each compound its objects use (MUSEN writes them after "
                                 "the objects: is the file cut short?)")
    _fill(sc, sph, bnd, wal, path)
    kinds = {SPHERE: "spheres", SOLID_BOND: "bonds", TRIANGLE: "walls"}
    for typ in (SPHERE, SOLID_BOND, TRIANGLE):
        tags = sorted(t for ty, t in dropped_tags if ty == typ)
        if tags:
            sc.skipped.append(f"time-dependent values of {kinds[typ]} not kept: "
                              + ", ".join(f"{t} ({TIME_NAMES[t]})" for t in tags))
    if later_times:
        sc.skipped.append(f"{later_times} object line(s) had later time points: only the first is kept")
    if dropped_types:
        sc.skipped.append("objects of unsupported type(s) skipped: " + ", ".join(str(t) for t in sorted(dropped_types)))
    tags = sorted({int(t[0]) for t in sc.verbatim} - FLAGS)
    if tags:
        sc.skipped.append("scene lines kept verbatim, not interpreted: tags " + ", ".join(map(str, tags)))
    if warn and sc.skipped:
        warnings.warn(f"{path}: " + "; ".join(sc.skipped), stacklevel=2)
    return sc


def _fill(sc, sph, bnd, wal, path):
    n = len(sph)
    sc.sphere_id = np.array([o["id"] for _, o in sph], np.int64)
    sc.sphere_line = np.array([num for num, _ in sph], np.int64)
    sc.bond_line = np.array([num for num, _ in bnd], np.int64)
    geo = np.array([o["geometry"] for _, o in sph], float).reshape(n, 2)
    sc.radius, sc.contact_radius = geo[:, 0].copy(), geo[:, 1].copy()
    sc.sphere_compound = [o["compound"] for _, o in sph]
    sc.sphere_activity = np.array([o["activity"] for _, o in sph], float).reshape(n, 2)

    def state(objs, tag, width, default=0.0):
        return np.array([o["state"].get(tag, [default] * width) for _, o in objs], float).reshape(len(objs), width)
    missing = [num for num, o in sph if 12 not in o["state"]]
    if missing:
        raise ParameterError(f"{path}: line {missing[0]}: a sphere without coordinates (tag 12)")
    sc.position = state(sph, 12, 3)
    sc.velocity = state(sph, 15, 3)
    sc.angular_velocity = state(sph, 16, 3)
    has_q = [31 in o["state"] for _, o in sph]
    if any(has_q):
        if not all(has_q):
            raise ParameterError(f"{path}: some spheres give an orientation (tag 31) and others do not")
        sc.orientation = state(sph, 31, 4)
    m = len(bnd)
    sc.bond_id = np.array([o["id"] for _, o in bnd], np.int64)
    g = np.array([o["geometry"] for _, o in bnd], float).reshape(m, 4)
    for num, o in bnd:
        if any(not math.isfinite(v) or v != math.floor(v) or abs(v) > 2.0 ** 62 for v in o["geometry"][:2]):
            raise ParameterError(f"{path}: line {num}: bond ends {o['geometry'][:2]} are not particle ids (integers)")
    sc.bond_left, sc.bond_right = g[:, 0].astype(np.int64), g[:, 1].astype(np.int64)
    sc.bond_diameter, sc.bond_length = g[:, 2].copy(), g[:, 3].copy()
    sc.bond_compound = [o["compound"] for _, o in bnd]
    sc.bond_activity = np.array([o["activity"] for _, o in bnd], float).reshape(m, 2)
    known = set(sc.sphere_id.tolist())
    for num, o in bnd:
        for end in o["geometry"][:2]:
            if int(end) not in known:
                raise ParameterError(f"{path}: line {num}: bond {o['id']} joins particle {int(end)}, which is not a "
                                     "sphere of the scene")
    w = len(wal)
    sc.wall_id = np.array([o["id"] for _, o in wal], np.int64)
    missing = [num for num, o in wal if 44 not in o["state"]]
    if missing:
        raise ParameterError(f"{path}: line {missing[0]}: a wall without its vertices (tag 44)")
    sc.wall_vertices = state(wal, 44, 9).reshape(w, 3, 3)
    sc.wall_velocity = state(wal, 15, 3)
    sc.wall_compound = [o["compound"] for _, o in wal]
    sc.wall_activity = np.array([o["activity"] for _, o in wal], float).reshape(w, 2)
    walls = set(sc.wall_id.tolist())
    for geo_ in sc.geometries:
        bad = [i for i in geo_.walls if i not in walls]
        if bad:
            raise ParameterError(f"{path}: geometry {geo_.name!r} lists wall id(s) {bad[:3]} that are not walls")


def _f(x) -> str:
    """A double as the shortest text that reads back to it (``repr``)."""
    return repr(float(x))


def _vals(a) -> str:
    return " ".join(_f(v) for v in np.ravel(a))


def text(sc: Scene) -> str:
    """The scene as MUSEN text."""
    out = []
    t = _f(sc.time)
    for k in range(sc.n_spheres):
        parts = [f"0 {int(sc.sphere_id[k])} 1 {SPHERE} 5 {_f(sc.radius[k])} {_f(sc.contact_radius[k])}",
                 f"23 {sc.sphere_compound[k]}", f"24 {_vals(sc.sphere_activity[k])}", f"2 {t}",
                 f"12 {_vals(sc.position[k])}", f"15 {_vals(sc.velocity[k])}", f"16 {_vals(sc.angular_velocity[k])}"]
        if sc.orientation is not None:
            parts.append(f"31 {_vals(sc.orientation[k])}")
        out.append(" ".join(parts))
    for k in range(sc.n_bonds):
        out.append(f"0 {int(sc.bond_id[k])} 1 {SOLID_BOND} 5 {int(sc.bond_left[k])} {int(sc.bond_right[k])} "
                   f"{_f(sc.bond_diameter[k])} {_f(sc.bond_length[k])} 23 {sc.bond_compound[k]} "
                   f"24 {_vals(sc.bond_activity[k])} 2 {t}")
    for k in range(sc.n_walls):
        out.append(f"0 {int(sc.wall_id[k])} 1 {TRIANGLE} 5 23 {sc.wall_compound[k]} 24 {_vals(sc.wall_activity[k])} "
                   f"2 {t} 44 {_vals(sc.wall_vertices[k])} 15 {_vals(sc.wall_velocity[k])}")
    if sc.domain is not None:
        out.append("22 " + _vals(sc.domain))
    for g in sc.geometries:
        out.append(" ".join(["25", g.name, g.key, *g.header]))
        out.append(" ".join(["26", *(g.motion or ["0", "0"])]))
        out.append(" ".join(["27", str(len(g.walls)), *map(str, g.walls)]))
    for tokens in sc.verbatim:
        out.append(" ".join(tokens))
    for key, c in sc.compounds.items():
        out.append(" ".join(["32", key, c["name"], *(f"{p} {_f(v)}" for p, v in c["properties"].items())]))
    for k1, k2, props in sc.interactions:
        out.append(" ".join(["33", k1, k2, *(f"{p} {_f(v)}" for p, v in props.items())]))
    return "\n".join(out) + "\n"


def write(path: str, sc: Scene) -> str:
    """Write the scene as MUSEN text, atomically; returns the path."""
    return write_text(path, text(sc))
