"""ParaView output: particles (spheres as points with radius, velocity, force, material) and
bonds (lines with strain and state) as VTK XML PolyData (.vtp, base64 binary), and a .pvd
time collection.  Every file is written atomically."""
from __future__ import annotations

import base64
import os

import numpy as np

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


def _polydata(points, point_data=None, lines=None, cell_data=None) -> str:
    n = len(points)
    nl = 0 if lines is None else len(lines)
    parts = ['<?xml version="1.0"?>',
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt32">',
             "<PolyData>", f'<Piece NumberOfPoints="{n}" NumberOfVerts="{0 if lines is not None else n}" '
             f'NumberOfLines="{nl}" NumberOfStrips="0" NumberOfPolys="0">',
             "<Points>" + _array("Points", np.asarray(points, np.float64), 3) + "</Points>"]
    if point_data:
        parts.append("<PointData>" + "".join(_array(k, v, 3 if np.ndim(v) == 2 else 1)
                                             for k, v in point_data.items()) + "</PointData>")
    if lines is None:
        parts.append("<Verts>" + _array("connectivity", np.arange(n, dtype=np.int64))
                     + _array("offsets", np.arange(1, n + 1, dtype=np.int64)) + "</Verts>")
    else:
        parts.append("<Lines>" + _array("connectivity", np.asarray(lines, np.int64).ravel())
                     + _array("offsets", np.arange(2, 2 * nl + 1, 2, dtype=np.int64)) + "</Lines>")
        if cell_data:
            parts.append("<CellData>" + "".join(_array(k, v, 3 if np.ndim(v) == 2 else 1)
                                                for k, v in cell_data.items()) + "</CellData>")
    parts += ["</Piece>", "</PolyData>", "</VTKFile>"]
    return "\n".join(parts)


def _text(path, text):
    def write(tmp):
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write(text)
    return atomic_write(path, write)


def write_snapshot(folder: str, index: int, snap: dict) -> tuple:
    """Write particles_NNNNN.vtp and bonds_NNNNN.vtp for one snapshot (see :func:`snapshot`)."""
    os.makedirs(folder, exist_ok=True)
    p = _text(os.path.join(folder, f"particles_{index:05d}.vtp"), _polydata(
        snap["position"], {"radius": snap["radius"], "velocity": snap["velocity"], "force": snap["force"],
                           "material": snap["material"].astype(np.int32)}))
    b = _text(os.path.join(folder, f"bonds_{index:05d}.vtp"), _polydata(
        snap["position"], None, np.stack([snap["bond_i"], snap["bond_j"]], axis=1),
        {"strain": snap["bond_strain"], "active": snap["bond_active"].astype(np.int8)}))
    return p, b


def write_collection(folder: str, times, name: str) -> str:
    """``name``.pvd listing ``name``_NNNNN.vtp at the given times [s]."""
    rows = "\n".join(f'<DataSet timestep="{t!r}" group="" part="0" file="{name}_{k:05d}.vtp"/>'
                     for k, t in enumerate(times))
    return _text(os.path.join(folder, f"{name}.pvd"),
                 f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="1.0">\n<Collection>\n{rows}\n'
                 "</Collection>\n</VTKFile>\n")


def snapshot(sim) -> dict:
    """The particle and bond state of a simulation, in user order (SI units)."""
    b = sim.bond_state()
    x = sim.position
    length = np.linalg.norm(x[b["i"]] - x[b["j"]], axis=1) if len(b["i"]) else np.zeros(0)
    return {"time_s": sim.time, "step": sim.step, "position": x, "velocity": sim.velocity, "force": sim.force,
            "radius": sim.radius, "material": sim.material.astype(np.int32), "bond_i": b["i"].astype(np.int64),
            "bond_j": b["j"].astype(np.int64), "bond_strain": (length - b["L0"]) / b["L0"] if len(length)
            else np.zeros(0), "bond_active": b["active"]}
