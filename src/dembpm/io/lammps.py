"""LAMMPS data files for BPM users (``atom_style bpm/sphere``, ``units si``), written and read.

Layout (LAMMPS's ``read_data``): a header (``N atoms``, ``N bonds``, ``N atom types``, ``N bond
types``, the box ``xlo xhi`` …), then sections ``Atoms # bpm/sphere`` with the columns
``id molecule type diameter density x y z``, ``Velocities`` (``id vx vy vz wx wy wz``) and
``Bonds`` (``id type atom1 atom2``).  dembpm writes atom type 1 for core and 2 for coating
spheres, the molecule id of each granule (1 for a single granule), bond types 1–3 for
core–core, core–coating and coating–coating, and SI units throughout.  LAMMPS takes a bond's
rest length from the positions when the bonds are created and its diameter from ``bond_coeff``,
so neither is in the file: :func:`read` gives L0 as the centre distance of the file's positions
(dembpm's granules are written at rest, so this is their L0 to rounding) and leaves the
diameters to the caller.  Numbers are written with ``repr``: a file read and written again is the
same to the last bit.  Sections other than those three are skipped with a warning naming them;
a malformed line is a :class:`~dembpm.errors.ParameterError` naming the line.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .._validate import read_text
from ..errors import ParameterError
from .atomic import write_text

HEADER_KEYS = ("atoms", "bonds", "atom types", "bond types")


@dataclass
class Data:
    """The contents of a bpm/sphere data file, in file order (ids as in the file)."""
    atom_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    molecule: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    atom_type: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    diameter: np.ndarray = field(default_factory=lambda: np.zeros(0))
    density: np.ndarray = field(default_factory=lambda: np.zeros(0))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    bond_id: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    bond_type: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    bond_atoms: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    box: np.ndarray = field(default_factory=lambda: np.zeros((3, 2)))
    n_atom_types: int = 1
    n_bond_types: int = 1
    comment: str = ""
    skipped: list = field(default_factory=list)
    atom_line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # file line of each (read only)
    bond_line: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    def bond_lengths(self) -> np.ndarray:
        """Centre distances of the bonded atoms at the file's positions [m] (LAMMPS's r0)."""
        index = {int(i): k for k, i in enumerate(self.atom_id)}
        a = np.array([index[int(i)] for i in self.bond_atoms[:, 0]], np.int64)
        b = np.array([index[int(i)] for i in self.bond_atoms[:, 1]], np.int64)
        return np.linalg.norm(self.position[a] - self.position[b], axis=1)


def _f(x) -> str:
    return repr(float(x))


def text(d: Data) -> str:
    n, m = len(d.atom_id), len(d.bond_id)
    out = [d.comment.replace("\n", " ") or "dembpm data file (atom_style bpm/sphere, units si)", "",
           f"{n} atoms", f"{m} bonds", f"{d.n_atom_types} atom types", f"{d.n_bond_types} bond types", ""]
    for k, ax in enumerate("xyz"):
        out.append(f"{_f(d.box[k, 0])} {_f(d.box[k, 1])} {ax}lo {ax}hi")
    out += ["", "Atoms # bpm/sphere", ""]
    for k in range(n):
        out.append(f"{int(d.atom_id[k])} {int(d.molecule[k])} {int(d.atom_type[k])} {_f(d.diameter[k])} "
                   f"{_f(d.density[k])} " + " ".join(_f(v) for v in d.position[k]))
    out += ["", "Velocities", ""]
    for k in range(n):
        out.append(f"{int(d.atom_id[k])} " + " ".join(_f(v) for v in d.velocity[k]) + " "
                   + " ".join(_f(v) for v in d.angular_velocity[k]))
    if m:
        out += ["", "Bonds", ""]
        for k in range(m):
            out.append(f"{int(d.bond_id[k])} {int(d.bond_type[k])} {int(d.bond_atoms[k, 0])} {int(d.bond_atoms[k, 1])}")
    return "\n".join(out) + "\n"


def write(path: str, d: Data) -> str:
    """Write the data file atomically; returns the path."""
    return write_text(path, text(d))


def read(path: str, warn: bool = True) -> Data:
    """A bpm/sphere data file (see the module docstring)."""
    lines = read_text(path, "a LAMMPS data file").splitlines()
    if not lines:
        raise ParameterError(f"{path}: empty file")

    def fail(k, what):
        raise ParameterError(f"{path}: line {k + 1}: {what}")

    def nums(k, toks, n, kinds):
        if len(toks) < n:
            fail(k, f"expected {n} columns, found {len(toks)}")
        out = []
        for tok, kind in zip(toks[:n], kinds):
            try:
                out.append(kind(tok))
            except ValueError:
                fail(k, f"{tok!r} is not {'an integer' if kind is int else 'a number'}")
            if kind is int and abs(out[-1]) > 2 ** 62:
                fail(k, f"{tok!r}: an id or count beyond 2^62")
        return out

    d = Data(comment=lines[0])
    counts, box = {}, {}
    k = 1
    section = None
    rows = {"Atoms": [], "Velocities": [], "Bonds": []}
    while k < len(lines):
        raw = lines[k].split("#")[0].strip()
        if not raw:
            k += 1
            continue
        head = lines[k].strip()
        word = head.split("#")[0].strip()
        if word[:1].isalpha():
            section = word
            if section == "Atoms" and "#" in head and head.split("#", 1)[1].strip() not in ("bpm/sphere", ""):
                fail(k, f"atom style {head.split('#', 1)[1].strip()!r}: only bpm/sphere data files are read")
            if section not in rows:
                d.skipped.append(f"section {section!r} (line {k + 1})")
            k += 1
            continue
        toks = raw.split()
        if section is None:                                  # header
            for key in HEADER_KEYS:
                if raw.endswith(key) and len(toks) == len(key.split()) + 1:
                    counts[key] = nums(k, toks, 1, (int,))[0]
                    break
            else:
                for ax in "xyz":
                    if raw.endswith(f"{ax}lo {ax}hi"):
                        box[ax] = nums(k, toks, 2, (float, float))
                        break
                else:
                    d.skipped.append(f"header line {k + 1} {raw!r}")
        elif section in rows:
            rows[section].append((k, toks))
        k += 1
    if "atoms" not in counts:
        raise ParameterError(f"{path}: the header does not give the number of atoms")
    atoms = [nums(k, t, 8, (int, int, int, float, float, float, float, float)) for k, t in rows["Atoms"]]
    if len(atoms) != counts["atoms"]:
        raise ParameterError(f"{path}: the header says {counts['atoms']} atoms, the Atoms section has {len(atoms)}")
    a = np.array(atoms, dtype=object).reshape(len(atoms), 8)
    d.atom_id = a[:, 0].astype(np.int64)
    d.molecule = a[:, 1].astype(np.int64)
    d.atom_type = a[:, 2].astype(np.int64)
    d.diameter = a[:, 3].astype(float)
    d.density = a[:, 4].astype(float)
    d.position = a[:, 5:8].astype(float)
    d.atom_line = np.array([k + 1 for k, _ in rows["Atoms"]], np.int64)
    if len(set(d.atom_id.tolist())) != len(d.atom_id):
        raise ParameterError(f"{path}: atom ids are not unique")
    index = {int(i): j for j, i in enumerate(d.atom_id)}
    d.velocity = np.zeros((len(atoms), 3))
    d.angular_velocity = np.zeros((len(atoms), 3))
    for k, t in rows["Velocities"]:
        v = nums(k, t, 7, (int,) + (float,) * 6)
        if v[0] not in index:
            fail(k, f"velocity of atom {v[0]}, which is not in the Atoms section")
        d.velocity[index[v[0]]] = v[1:4]
        d.angular_velocity[index[v[0]]] = v[4:7]
    bonds = [nums(k, t, 4, (int, int, int, int)) for k, t in rows["Bonds"]]
    if len(bonds) != counts.get("bonds", 0):
        raise ParameterError(f"{path}: the header says {counts.get('bonds', 0)} bonds, the Bonds section has "
                             f"{len(bonds)}")
    b = np.array(bonds, np.int64).reshape(len(bonds), 4)
    d.bond_id, d.bond_type, d.bond_atoms = b[:, 0].copy(), b[:, 1].copy(), b[:, 2:4].copy()
    d.bond_line = np.array([k + 1 for k, _ in rows["Bonds"]], np.int64)
    for (k, _), ends in zip(rows["Bonds"], d.bond_atoms):
        for e in ends:
            if int(e) not in index:
                fail(k, f"bond to atom {int(e)}, which is not in the Atoms section")
    d.n_atom_types = counts.get("atom types", int(d.atom_type.max(initial=1)))
    d.n_bond_types = counts.get("bond types", int(d.bond_type.max(initial=1)))
    d.box = np.array([box.get(ax, [0.0, 0.0]) for ax in "xyz"], float)
    if warn and d.skipped:
        warnings.warn(f"{path}: skipped " + "; ".join(d.skipped), stacklevel=2)
    return d
