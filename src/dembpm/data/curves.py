"""Experimental force–displacement curves: reading, averaging, and the study's averaged curves
shipped with the package (theory.md, section 10).  Used by the scenarios' plots and by the
calibration's objective alike.

CSV format: ``#`` comment lines, then a header naming the columns with their units —
``displacement_mm`` or ``displacement_m``, and ``force_N`` (several force columns = several
samples, averaged by :func:`average`).  The study's averaged curves ship with the package:
``curve("coated")`` (11.18 N at 0.294 mm) and ``curve("uncoated")`` (14.81 N at 0.356 mm).
"""
from __future__ import annotations

import csv
import io
import hashlib
import os
from dataclasses import dataclass
from importlib import resources

import numpy as np

from .._validate import read_text
from ..errors import ParameterError

SHIPPED = {"coated": "spt_coated_average.csv", "uncoated": "spt_uncoated_average.csv"}
_LENGTH = {"displacement_m": 1.0, "displacement_mm": 1e-3, "displacement_um": 1e-6}


@dataclass(frozen=True)
class Curve:
    """A force–displacement curve: ``displacement_m`` strictly increasing, ``force_N``."""
    displacement_m: np.ndarray
    force_N: np.ndarray
    name: str = ""

    def __post_init__(self):
        u = np.asarray(self.displacement_m, float).reshape(-1)
        f = np.asarray(self.force_N, float).reshape(-1)
        if len(u) != len(f) or len(u) < 2:
            raise ParameterError(f"curve {self.name}: needs ≥ 2 points with one force (N) per displacement (m); "
                                 f"got {len(u)} displacements and {len(f)} forces")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(f))):
            raise ParameterError(f"curve {self.name}: displacements (m) and forces (N) must be finite")
        if np.any(np.diff(u) <= 0):
            raise ParameterError(f"curve {self.name}: displacements (m) must be strictly increasing")
        if u[0] < 0:
            raise ParameterError(f"curve {self.name}: displacements must be ≥ 0 m, got {u[0]:g}")
        object.__setattr__(self, "displacement_m", u)
        object.__setattr__(self, "force_N", f)

    @property
    def peak(self) -> tuple:
        k = int(np.argmax(self.force_N))
        return float(self.force_N[k]), float(self.displacement_m[k])

    def truncated(self, max_displacement: float) -> "Curve":
        keep = self.displacement_m <= max_displacement * (1 + 1e-12)
        return Curve(self.displacement_m[keep], self.force_N[keep], self.name)

    def digest(self) -> str:
        h = hashlib.sha256(self.displacement_m.tobytes() + self.force_N.tobytes())
        return h.hexdigest()[:16]

    def to_dict(self) -> dict:
        return {"name": self.name, "displacement_m": self.displacement_m.tolist(), "force_N": self.force_N.tolist()}


def read_csv(path: str, name: str | None = None) -> list:
    """All samples of a CSV file as a list of :class:`Curve` (one per force column)."""
    text = read_text(path, "a curve (CSV)")
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r and not r[0].lstrip().startswith("#")]
    except csv.Error as e:
        raise ParameterError(f"{path}: not a readable CSV file: {e}") from None
    if len(rows) < 3:
        raise ParameterError(f"{path}: needs a header and ≥ 2 rows")
    head = [h.strip() for h in rows[0]]
    ucol = [h for h in head if h in _LENGTH]
    fcols = [k for k, h in enumerate(head) if h.startswith("force_N")]
    if len(ucol) != 1 or not fcols:
        raise ParameterError(f"{path}: header {head} must name one displacement column (displacement_m or "
                             "displacement_mm) and ≥ 1 force column (force_N…)")
    ui = head.index(ucol[0])
    try:
        data = np.array([[float(r[k]) for k in [ui] + fcols] for r in rows[1:]])
    except (ValueError, IndexError) as e:
        raise ParameterError(f"{path}: every row needs a number in each column ({e})") from None
    u = data[:, 0] * _LENGTH[ucol[0]]
    base = name or os.path.splitext(os.path.basename(path))[0]
    return [Curve(u, data[:, 1 + j], base if len(fcols) == 1 else f"{base}:{head[k]}")
            for j, k in enumerate(fcols)]


def curve(name_or_path: str) -> Curve:
    """A shipped curve (``coated``, ``uncoated``) or the averaged samples of a CSV file."""
    if name_or_path in SHIPPED:
        ref = resources.files("dembpm.data").joinpath(SHIPPED[name_or_path])
        with resources.as_file(ref) as p:
            return read_csv(str(p), name=name_or_path)[0]
    samples = read_csv(name_or_path)
    return samples[0] if len(samples) == 1 else average(samples)


def average(curves, points=None, beyond: str = "zero", name: str = "average") -> Curve:
    """The mean of several sample curves on common displacement points [m].

    ``points``: default the union of all samples' points up to the longest sample.  A sample
    that ends before a point (its test stopped after crushing) counts as ``beyond`` there:
    ``"zero"`` (0 N, the particle is broken) or ``"exclude"`` (left out of that point's mean)."""
    if beyond not in ("zero", "exclude"):
        raise ParameterError(f"beyond must be 'zero' or 'exclude', got {beyond!r}")
    curves = list(curves)
    if not curves:
        raise ParameterError("average: no curves given")
    x = (np.unique(np.concatenate([c.displacement_m for c in curves])) if points is None
         else np.asarray(points, float))
    F = np.full((len(curves), len(x)), np.nan)
    for k, c in enumerate(curves):
        inside = x <= c.displacement_m[-1]
        F[k, inside] = np.interp(x[inside], c.displacement_m, c.force_N)
        if beyond == "zero":
            F[k, ~inside] = 0.0
    n = np.sum(np.isfinite(F), axis=0)
    keep = n > 0
    return Curve(x[keep], np.nanmean(F[:, keep], axis=0), name)
