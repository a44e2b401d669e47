"""ParaView output: particles (spheres as points with radius, velocity, angular velocity, force,
material), bonds (lines with strain and state) and walls (planes as discs, cylinders as their
surface, at their position of the moment) as VTK XML PolyData (.vtp, base64 binary), and .pvd
time collections.  Every file is written atomically."""
from __future__ import annotations

import base64
import os
import re

import numpy as np

from ..layout import CYLINDER, PLANE
from .atomic import atomic_write

_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.float32): "Float32", np.dtype(np.int32): "Int32",
          np.dtype(np.int64): "Int64", np.dtype(np.int8): "Int8", np.dtype(np.uint8): "UInt8"}


def _b64(a: np.ndarray) -> str:
    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode("ascii")


def _array(name, a, ncomp=1):
    a = np.asarray(a)
    return (f'<DataArray type="{_TYPES[a.dtype]}" Name="{name}" NumberOfComponents="{ncomp}" format="binary">'
            f"{_b64(a)}</DataArray>")


def _polydata(points, point_data=None, lines=None, cell_data=None, polys=None) -> str:
    """PolyData of points as vertices, or with ``lines`` (pairs of point ids), or with ``polys``
    (list of point-id lists); ``cell_data`` belongs to the lines or polygons."""
    n = len(points)
    nl = 0 if lines is None else len(lines)
    npoly = 0 if polys is None else len(polys)
    verts = n if lines is None and polys is None else 0
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt32">',
             "<PolyData>", f'<Piece NumberOfPoints="{n}" NumberOfVerts="{verts}" '
             f'NumberOfLines="{nl}" NumberOfStrips="0" NumberOfPolys="{npoly}">',
             "<Points>" + _array("Points", np.asarray(points, np.float64).reshape(-1, 3), 3) + "</Points>"]
    if point_data:
        parts.append("<PointData>" + "".join(_array(k, v, 3 if np.ndim(v) == 2 else 1)
                                             for k, v in point_data.items()) + "</PointData>")
    if cell_data:
        parts.append("<CellData>" + "".join(_array(k, v, 3 if np.ndim(v) == 2 else 1)
                                            for k, v in cell_data.items()) + "</CellData>")
    if polys is not None:
        conn = np.concatenate([np.asarray(q, np.int64) for q in polys]) if npoly else np.zeros(0, np.int64)
        offs = np.cumsum([len(q) for q in polys]).astype(np.int64)
        parts.append("<Polys>" + _array("connectivity", conn) + _array("offsets", offs) + "</Polys>")
    elif lines is None:
        parts.append("<Verts>" + _array("connectivity", np.arange(n, dtype=np.int64))
                     + _array("offsets", np.arange(1, n + 1, dtype=np.int64)) + "</Verts>")
    else:
        parts.append("<Lines>" + _array("connectivity", np.asarray(lines, np.int64).ravel())
                     + _array("offsets", np.arange(2, 2 * nl + 1, 2, dtype=np.int64)) + "</Lines>")
    parts += ["</Piece>", "</PolyData>", "</VTKFile>"]
    return "\n".join(parts)


def _text(path, text):
    def write(tmp):
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write(text)
    return atomic_write(path, write)


def write_snapshot(folder: str, index: int, snap: dict) -> tuple:
    """Write particles_NNNNN.vtp, bonds_NNNNN.vtp and walls_NNNNN.vtp for one snapshot (see
    :func:`snapshot`)."""
    os.makedirs(folder, exist_ok=True)
    p = _text(os.path.join(folder, f"particles_{index:05d}.vtp"), _polydata(
        snap["position"], {"radius": snap["radius"], "velocity": snap["velocity"],
                           "angular_velocity": snap["angular_velocity"], "force": snap["force"],
                           "material": snap["material"].astype(np.int32)}))
    b = _text(os.path.join(folder, f"bonds_{index:05d}.vtp"), _polydata(
        snap["position"], None, np.stack([snap["bond_i"], snap["bond_j"]], axis=1),
        {"strain": snap["bond_strain"], "active": snap["bond_active"].astype(np.int8)}))
    pts, polys, wall_id = wall_surfaces(snap)
    w = _text(os.path.join(folder, f"walls_{index:05d}.vtp"), _polydata(
        pts, None, None, {"wall": np.asarray(wall_id, np.int32)}, polys=polys))
    return p, b, w


SEGMENTS = 48          # polygon sides of a wall disc or cylinder


def wall_surfaces(snap: dict) -> tuple:
    """Wall geometry as polygons (points [m], point-id lists, wall index of each polygon): a plane as
    a disc in its plane — of the cylinder's radius when the scene has a cylinder, else reaching
    past the particles — and a cylinder as SEGMENTS quads spanning the particles and the planes
    along its axis."""
    x = np.asarray(snap["position"], float).reshape(-1, 3)
    rmax = float(np.max(snap["radius"])) if len(snap["radius"]) else 0.0
    kinds, pos, axes, radii = (np.asarray(snap[k]) for k in ("wall_kind", "wall_position", "wall_axis",
                                                           "wall_radius"))
    cyl = [k for k in range(len(kinds)) if kinds[k] == CYLINDER]
    ang = 2 * np.pi * np.arange(SEGMENTS) / SEGMENTS
    pts, polys, ids = [], [], []

    def frame(a):
        a = a / np.linalg.norm(a)
        t = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        t /= np.linalg.norm(t)
        return a, t, np.cross(a, t)

    for k in range(len(kinds)):
        a, t, u = frame(axes[k])
        if kinds[k] == PLANE:
            if cyl:
                R = float(radii[cyl[0]])
                pc, ac = pos[cyl[0]], axes[cyl[0]] / np.linalg.norm(axes[cyl[0]])
                cos = float(np.dot(ac, a))
                c = (pc + np.dot(pos[k] - pc, a) / cos * ac if abs(cos) > 1e-9      # the axis meets the plane
                     else pc - np.dot(pc - pos[k], a) * a)
            else:
                d = x - pos[k]
                inplane = d - np.outer(d @ a, a)
                c = pos[k] + inplane.mean(axis=0) if len(x) else pos[k]
                R = 1.5 * (float(np.max(np.linalg.norm(inplane - inplane.mean(axis=0), axis=1))) + rmax) \
                    if len(x) else 1e-3
            ring = c + R * (np.outer(np.cos(ang), t) + np.outer(np.sin(ang), u))
            polys.append(list(range(len(pts), len(pts) + SEGMENTS)))
            pts.extend(ring)
            ids.append(k)
        else:
            h = list((x - pos[k]) @ a) if len(x) else [0.0]
            h += [float(np.dot(pos[q] - pos[k], a)) for q in range(len(kinds)) if kinds[q] == PLANE]
            lo, hi = min(h) - rmax, max(h) + rmax
            R = float(radii[k])
            base = len(pts)
            for z in (lo, hi):
                pts.extend(pos[k] + z * a + R * (np.outer(np.cos(ang), t) + np.outer(np.sin(ang), u)))
            for q in range(SEGMENTS):
                q1 = (q + 1) % SEGMENTS
                polys.append([base + q, base + q1, base + SEGMENTS + q1, base + SEGMENTS + q])
                ids.append(k)
    return np.asarray(pts, float).reshape(-1, 3), polys, ids


def write_collection(folder: str, times, name: str) -> str:
    """``name``.pvd listing ``name``_NNNNN.vtp at the given times [s]."""
    rows = "\n".join(f'<DataSet timestep="{t!r}" group="" part="0" file="{name}_{k:05d}.vtp"/>'
                     for k, t in enumerate(times))
    return _text(os.path.join(folder, f"{name}.pvd"),
                 f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="1.0">\n<Collection>\n{rows}\n'
                 "</Collection>\n</VTKFile>\n")


def snapshot(sim) -> dict:
    """The particle, bond and wall state of a simulation, in user order (SI units)."""
    b = sim.bond_state()
    x = sim.position
    length = np.linalg.norm(x[b["i"]] - x[b["j"]], axis=1) if len(b["i"]) else np.zeros(0)
    nw = len(sim.walls)
    return {"time_s": sim.time, "step": sim.step, "position": x, "velocity": sim.velocity, "force": sim.force,
            "angular_velocity": sim.angular_velocity,
            "wall_kind": np.array([w.kind for w in sim.walls], dtype=np.int32),
            "wall_position": sim.wall_position, "wall_axis": np.array([w.axis for w in sim.walls], float).reshape(nw, 3),
            "wall_radius": np.array([w.radius for w in sim.walls], float),
            "radius": sim.radius, "material": sim.material.astype(np.int32), "bond_i": b["i"].astype(np.int64),
            "bond_j": b["j"].astype(np.int64), "bond_strain": (length - b["L0"]) / b["L0"] if len(length)
            else np.zeros(0), "bond_active": b["active"]}


#: the files of a collection that :func:`write_snapshot` and :func:`write_collection` write
COLLECTIONS = ("particles", "bonds", "walls")
_FRAME = re.compile(r"^(particles|bonds|walls)_(\d{5})\.vtp$")


def remove_stale(folder: str, frames: int) -> list:
    """Remove the frames an earlier run left in ``folder`` beyond the first ``frames`` (and the
    collections themselves when ``frames`` is 0; then the folder if it is empty), so that a
    results folder holds only the new run's ParaView files.  Only dembpm's own file names are
    touched.  Returns the removed paths."""
    if not os.path.isdir(folder):
        return []
    gone = []
    for name in sorted(os.listdir(folder)):
        m = _FRAME.match(name)
        if (m and int(m.group(2)) >= frames) or (frames == 0 and name in {f"{c}.pvd" for c in COLLECTIONS}):
            os.unlink(os.path.join(folder, name))
            gone.append(os.path.join(folder, name))
    if frames == 0 and not os.listdir(folder):
        os.rmdir(folder)
    return gone
