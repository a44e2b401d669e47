"""Random packing of equal spheres inside a sphere (theory.md (43) and section 7).

N = round((1 − φ)·(D/d)³) particles of diameter d are placed uniformly at random inside the
sphere of diameter D (centres within D/2 − d/2) and pushed apart by overlap relaxation: each
iteration moves both partners of an overlapping pair apart by half their overlap.

1. *Confined* relaxation: centres are projected back inside the sphere after every iteration,
   for ``confined_iter`` iterations.  At porosity 0.36 (random close packing) the overlaps
   cannot vanish inside the sphere: they plateau at a mean of ~3 % and a maximum of ~15 % of d.
2. *Free* relaxation (``free=True``, the default): the projection is dropped and the packing
   relaxes until the largest overlap is below ``tol``·d; the granule grows slightly (2.28 mm →
   ~2.40 mm for the LF set) and its bonds can then be created at rest.  With ``free=False``
   the confined packing is returned with its residual overlaps (pre-stressed bonds).

Seeded: the same seed gives the same packing, bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .. import _validate as V


@dataclass(frozen=True)
class Packing:
    position: np.ndarray      # N×3 [m]: centred on the origin (free: on its centroid)
    radius: np.ndarray        # N [m]
    diameter: float           # outer diameter of the packing [m] (max centre distance·2 + d)
    nominal_diameter: float   # the requested D [m]
    overlap_mean_rel: float   # mean overlap of touching pairs / d
    overlap_max_rel: float
    iterations: int


def particle_count(outer_diameter: float, particle_diameter: float, porosity: float) -> int:
    """N = round((1 − φ) (D/d)³)."""
    return int(round((1.0 - porosity) * (outer_diameter / particle_diameter) ** 3))


def _relax_step(x, pairs, d, radius=None, mobile=None):
    """One Jacobi iteration of overlap relaxation; ``d`` is the contact distance (equal spheres)
    or ``radius`` gives per-particle radii; particles with ``mobile == False`` do not move (their
    partner then takes the whole overlap).  Returns the largest overlap before the move."""
    dv = x[pairs[:, 1]] - x[pairs[:, 0]]
    dist = np.linalg.norm(dv, axis=1)
    reach = d if radius is None else radius[pairs[:, 0]] + radius[pairs[:, 1]]
    ov = np.maximum(reach - dist, 0.0)
    if mobile is None:
        wa = wb = np.full(len(ov), 0.5)
    else:
        ma, mb = mobile[pairs[:, 0]], mobile[pairs[:, 1]]
        tot = np.maximum(ma.astype(float) + mb, 1.0)
        wa, wb = ma / tot, mb / tot
    unit = dv / np.maximum(dist, 1e-300)[:, None]
    dx = np.zeros_like(x)
    np.add.at(dx, pairs[:, 0], -(wa * ov)[:, None] * unit)
    np.add.at(dx, pairs[:, 1], (wb * ov)[:, None] * unit)
    x += dx
    return ov.max() if len(ov) else 0.0


def relax(x, radius, iterations, tol, mobile=None, confine=None):
    """Overlap relaxation of spheres of any sizes, in place: at most ``iterations`` iterations,
    until the largest overlap is below ``tol`` (m); ``confine(x, mobile)`` projects positions
    after each iteration.  Returns the iterations done."""
    reach = 2.4 * float(radius.max())
    pairs = np.zeros((0, 2), dtype=np.int64)
    for k in range(iterations):
        if k % 10 == 0:
            pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
            if mobile is not None:
                pairs = pairs[mobile[pairs[:, 0]] | mobile[pairs[:, 1]]]
        worst = _relax_step(x, pairs, None, radius, mobile)
        if confine is not None:
            confine(x, mobile)
        if worst < tol:
            return k + 1
    return iterations


def pack_sphere(outer_diameter: float, particle_diameter: float, porosity: float, seed: int = 0,
                free: bool = True, tol: float = 1e-3, confined_iter: int = 2000,
                max_free_iter: int = 20000, diameter_std: float = 0.0, method: str = "overlap",
                max_iter: int = 100_000, target: float = 1e-7) -> Packing:
    """Pack spheres of diameter ``particle_diameter`` [m] (or, with ``diameter_std`` > 0 [m], a
    normal size distribution truncated to ±50 % of the mean) in a sphere of ``outer_diameter`` [m]
    at ``porosity``.  Equal spheres: N by the porosity rule; a distribution: diameters are drawn
    until the solid volume (1 − φ)·πD³/6 is reached.

    ``method="overlap"``: confined then (``free``) free overlap relaxation, as described above;
    ``method="force-biased"``: MUSEN's force-biased generator (:mod:`.force_biased`), stopped by
    ``max_iter`` iterations or the largest overlap falling below ``target`` [m]; ``free``,
    ``tol`` and the relaxation limits do not apply."""
    if method not in ("overlap", "force-biased"):
        raise V.ParameterError(f"method must be 'overlap' or 'force-biased', got {method!r}")
    D = V.number("outer_diameter", outer_diameter, "m", 0.0, np.inf, lo_open=True, hi_open=True)
    d = V.number("particle_diameter", particle_diameter, "m", 0.0, D, lo_open=True)
    phi = V.number("porosity", porosity, "-", 0.0, 1.0, lo_open=True, hi_open=True)
    seed = V.integer("seed", seed, 0)
    tol = V.number("tol", tol, "fraction of d", 0.0, 1.0, lo_open=True)
    sd = V.number("diameter_std", diameter_std, "m", 0.0, 0.5 * d)
    rng = np.random.default_rng(seed)
    if sd == 0.0:
        n = particle_count(D, d, phi)
        dia_p = np.full(n, d)
    else:
        target = (1.0 - phi) * D ** 3
        draws = np.clip(rng.normal(d, sd, size=4 * particle_count(D, d, phi) + 16), 0.5 * d, 1.5 * d)
        n = int(np.searchsorted(np.cumsum(draws ** 3), target)) + 1
        dia_p = np.sort(draws[:n])[::-1].copy()
    if n < 1:
        raise V.ParameterError(f"porosity {phi:g} leaves no particle of diameter {d:g} m in D = {D:g} m")
    radius = 0.5 * dia_p
    rmax = 0.5 * D - radius
    x = random_in_ball(rng, rmax)
    if method == "force-biased":
        from .force_biased import force_biased
        fb = force_biased(x, radius, 0.5 * D, max_iter=max_iter, target=target)
        x = fb.position
        st = _overlaps(x, radius, d)
        dia = 2.0 * float(np.max(np.linalg.norm(x, axis=1) + radius))
        return Packing(x, radius, dia, D, st[0], st[1], fb.iterations)

    def inside(pos, mobile):
        q = np.linalg.norm(pos, axis=1)
        out = q > rmax
        pos[out] *= (rmax[out] / q[out])[:, None]

    it = relax(x, radius, confined_iter, tol * d, confine=inside)
    if free:
        it += relax(x, radius, max_free_iter, tol * d)
        x -= x.mean(axis=0)
    st = _overlaps(x, radius, d)
    dia = 2.0 * float(np.max(np.linalg.norm(x, axis=1) + radius))
    return Packing(x, radius, dia, D, st[0], st[1], it)


def random_in_ball(rng, rmax) -> np.ndarray:
    """Centres uniform in the balls of radii ``rmax`` [m] about the origin (one per particle)."""
    n = len(rmax)
    u = rng.normal(size=(n, 3))
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    return u * (rmax * rng.random(n) ** (1.0 / 3.0))[:, None]


def _overlaps(x, radius, d) -> tuple:
    """(mean, max) overlap of the overlapping pairs relative to d."""
    pairs = cKDTree(x).query_pairs(2.0 * float(radius.max()), output_type="ndarray")
    ov = (radius[pairs[:, 0]] + radius[pairs[:, 1]] - np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
          if len(pairs) else np.zeros(1))
    ov = ov[ov > 0] if np.any(ov > 0) else np.zeros(1)
    return float(ov.mean() / d), float(ov.max() / d)
