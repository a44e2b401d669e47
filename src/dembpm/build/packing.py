"""Random packing of equal spheres inside a sphere (physics.md, agglomerate generation).

N = round((1 − φ)·(D/d)³) particles of diameter d are placed uniformly at random inside the
sphere of diameter D (centres within D/2 − d/2) and pushed apart by overlap relaxation, each
iteration moving both partners of an overlapping pair apart by half their overlap and
projecting centres back inside, until the largest overlap is below ``tol``·d or ``max_iter``
iterations are done.  At porosity 0.36 (random close packing) overlaps cannot vanish; the
residual overlaps are reported.  Seeded: the same seed gives the same packing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .. import _validate as V


@dataclass(frozen=True)
class Packing:
    position: np.ndarray      # N×3 [m], centred on the origin
    radius: np.ndarray        # N [m]
    diameter: float           # outer diameter D [m]
    overlap_mean_rel: float   # mean overlap of touching pairs / d
    overlap_max_rel: float
    iterations: int


def particle_count(outer_diameter: float, particle_diameter: float, porosity: float) -> int:
    """N = round((1 − φ) (D/d)³)."""
    return int(round((1.0 - porosity) * (outer_diameter / particle_diameter) ** 3))


def pack_sphere(outer_diameter: float, particle_diameter: float, porosity: float, seed: int = 0,
                tol: float = 1e-3, max_iter: int = 2000) -> Packing:
    D = V.number("outer_diameter", outer_diameter, "m", 0.0, np.inf, lo_open=True, hi_open=True)
    d = V.number("particle_diameter", particle_diameter, "m", 0.0, D, lo_open=True)
    phi = V.number("porosity", porosity, "-", 0.0, 1.0, lo_open=True, hi_open=True)
    seed = V.integer("seed", seed, 0)
    n = particle_count(D, d, phi)
    if n < 1:
        raise V.ParameterError(f"porosity {phi:g} leaves no particle of diameter {d:g} m in D = {D:g} m")
    rng = np.random.default_rng(seed)
    rmax = 0.5 * (D - d)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    x = u * (rmax * rng.random(n) ** (1.0 / 3.0))[:, None]
    it = 0
    for it in range(1, max_iter + 1):
        pairs = cKDTree(x).query_pairs(d, output_type="ndarray")
        if len(pairs) == 0:
            break
        dv = x[pairs[:, 1]] - x[pairs[:, 0]]
        dist = np.linalg.norm(dv, axis=1)
        ov = d - dist
        if ov.max() < tol * d:
            break
        dirn = dv / np.maximum(dist, 1e-300)[:, None]
        push = (0.5 * ov)[:, None] * dirn
        dx = np.zeros_like(x)
        np.add.at(dx, pairs[:, 0], -push)
        np.add.at(dx, pairs[:, 1], push)
        x += dx
        r = np.linalg.norm(x, axis=1)
        out = r > rmax
        x[out] *= (rmax / r[out])[:, None]
    pairs = cKDTree(x).query_pairs(d, output_type="ndarray")
    ov = d - np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1) if len(pairs) else np.zeros(1)
    return Packing(x, np.full(n, 0.5 * d), D, float(ov.mean() / d), float(ov.max() / d), it)
