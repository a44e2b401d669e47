"""Force-biased packing inside a sphere or a spherical shell, as MUSEN's package generator does it
(theory.md, section 7, "force-biased packing").

Particles start at uniform random positions, each sphere wholly inside the region, overlaps
allowed.  Each iteration is a pseudo-dynamics with unit masses and a unit time step, gravity
off: a normal-only linear repulsion F = k·ξ between overlapping particles and
F = ``WALL_STIFFNESS``·ξ against the region's boundary (pushing particles back inside), then

    v ← 0.4 v + F ;  x ← x + v · r_min/r_i

If the largest |v_i|/r_i exceeds 0.1 the move is undone, every velocity is zeroed and k ← k/1.2;
otherwise, when it is below 0.01 and k < 0.05, k ← 1.2 k.  k starts at 0.001.  The iteration
stops when the largest overlap (pairs and boundary) is below ``target`` [m] or after
``max_iter`` iterations — at porosity 0.36 the iteration limit ends it, leaving small overlaps
spread over many pairs (the study's granules were bonded on such a packing).

The loop is compiled (serial, deterministic); Python rebuilds the candidate pairs (cKDTree,
sorted) whenever a particle has moved more than half the skin since the last build.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .. import _validate as V
from .._jit import kernel

WALL_STIFFNESS = 0.9        # boundary repulsion per metre of overlap [m/iteration² per m]
DAMPING = 0.4               # velocity kept from one iteration to the next
K_START, K_MAX, K_STEP = 0.001, 0.05, 1.2
V_UNDO, V_GROW = 0.1, 0.01  # max |v|/r that undoes a move / lets k grow

# slots of the state vector
_K, _ITER, _MAXOV, _DONE = 0, 1, 2, 3


@dataclass(frozen=True)
class ForceBiasedResult:
    position: np.ndarray      # N×3 [m]
    iterations: int
    converged: bool           # the largest overlap fell below the target
    max_overlap_m: float      # largest overlap at the end (pairs and boundary) [m]
    stiffness: float          # final k


@kernel
def _iterate(x, v, r, scale, mobile, pi, pj, r_in, r_out, state, max_iter, target, xref, half_skin2, f):
    """Iterate until done, the iteration limit, or a particle moved more than half the skin
    from ``xref`` (then return so that Python rebuilds the pairs).  ``state`` = k, iterations,
    largest overlap, done flag."""
    n = x.shape[0]
    k = state[_K]
    it = int(state[_ITER])
    while it < max_iter:
        for i in range(n):
            f[i, 0] = 0.0
            f[i, 1] = 0.0
            f[i, 2] = 0.0
        maxov = 0.0
        for p in range(pi.shape[0]):
            i = pi[p]
            j = pj[p]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz)
            ov = r[i] + r[j] - d
            if ov > 0.0 and d > 0.0:
                if ov > maxov:
                    maxov = ov
                s = k * ov / d
                f[i, 0] -= s * dx
                f[i, 1] -= s * dy
                f[i, 2] -= s * dz
                f[j, 0] += s * dx
                f[j, 1] += s * dy
                f[j, 2] += s * dz
        for i in range(n):
            if mobile[i] == 0:
                continue
            q = np.sqrt(x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1] + x[i, 2] * x[i, 2])
            if q == 0.0:
                continue
            ov = q + r[i] - r_out                      # outer sphere, pushing inwards
            if ov > 0.0:
                if ov > maxov:
                    maxov = ov
                s = WALL_STIFFNESS * ov / q
                f[i, 0] -= s * x[i, 0]
                f[i, 1] -= s * x[i, 1]
                f[i, 2] -= s * x[i, 2]
            if r_in > 0.0:
                ov = r_in - (q - r[i])                 # inner sphere (a shell), pushing outwards
                if ov > 0.0:
                    if ov > maxov:
                        maxov = ov
                    s = WALL_STIFFNESS * ov / q
                    f[i, 0] += s * x[i, 0]
                    f[i, 1] += s * x[i, 1]
                    f[i, 2] += s * x[i, 2]
        state[_MAXOV] = maxov
        if maxov < target:
            state[_DONE] = 1.0
            break
        vmax = 0.0
        for i in range(n):
            if mobile[i] == 0:
                continue
            a = DAMPING * v[i, 0] + f[i, 0]
            b = DAMPING * v[i, 1] + f[i, 1]
            c = DAMPING * v[i, 2] + f[i, 2]
            v[i, 0] = a
            v[i, 1] = b
            v[i, 2] = c
            w = np.sqrt(a * a + b * b + c * c) / r[i]
            if w > vmax:
                vmax = w
        it += 1
        if vmax > V_UNDO:                              # too fast: undo (do not move), zero, soften
            for i in range(n):
                v[i, 0] = 0.0
                v[i, 1] = 0.0
                v[i, 2] = 0.0
            k /= K_STEP
            continue
        moved = False
        for i in range(n):
            if mobile[i] == 0:
                continue
            x[i, 0] += v[i, 0] * scale[i]
            x[i, 1] += v[i, 1] * scale[i]
            x[i, 2] += v[i, 2] * scale[i]
            ex = x[i, 0] - xref[i, 0]
            ey = x[i, 1] - xref[i, 1]
            ez = x[i, 2] - xref[i, 2]
            if ex * ex + ey * ey + ez * ez > half_skin2:
                moved = True
        if vmax < V_GROW and k < K_MAX:
            k *= K_STEP
        if moved:
            break
    state[_K] = k
    state[_ITER] = it
    return it


_REPORT: list = []                  # the active progress callbacks (reporting), innermost last


@contextlib.contextmanager
def reporting(callback):
    """While active, :func:`force_biased` calls ``callback(iterations, max_iter, largest_overlap_m)``
    each time its compiled iteration returns to Python (at every rebuild of the pairs): progress
    of a long granule build, without changing a bit of it."""
    _REPORT.append(callback)
    try:
        yield
    finally:
        _REPORT.pop()


def force_biased(x, radius, r_out: float, r_in: float = 0.0, mobile=None, max_iter: int = 100_000,
                 target: float = 1e-7) -> ForceBiasedResult:
    """Relax the spheres (centres ``x`` [m], radii [m]) inside the sphere of radius ``r_out`` [m]
    (outside ``r_in`` [m] too, for a shell) by the force-biased iteration; ``mobile`` (bool) marks
    the particles that move (default all: others are fixed obstacles).  Returns a new array."""
    x = np.array(x, dtype=float, copy=True)
    r = np.asarray(radius, dtype=float)
    n = len(r)
    r_out = V.number("r_out", r_out, "m", 0.0, np.inf, lo_open=True, hi_open=True)
    r_in = V.number("r_in", r_in, "m", 0.0, r_out, hi_open=True)
    max_iter = V.integer("max_iter", max_iter, 0)
    target = V.number("target", target, "m", 0.0, np.inf, lo_open=True, hi_open=True)
    mob = np.ones(n, dtype=np.int8) if mobile is None else np.asarray(mobile, dtype=bool).astype(np.int8)
    scale = float(r.min()) / r                          # displacement scaling of a size distribution
    skin = 0.5 * float(r.min())
    reach = 2.0 * float(r.max()) + skin
    v = np.zeros_like(x)
    f = np.zeros_like(x)
    state = np.array([K_START, 0.0, np.inf, 0.0])
    while state[_ITER] < max_iter and state[_DONE] == 0.0:
        pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
        if len(pairs):
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        pi = np.ascontiguousarray(pairs[:, 0], dtype=np.int64) if len(pairs) else np.zeros(0, np.int64)
        pj = np.ascontiguousarray(pairs[:, 1], dtype=np.int64) if len(pairs) else np.zeros(0, np.int64)
        xref = x.copy()
        _iterate(x, v, r, scale, mob, pi, pj, float(r_in), float(r_out), state, max_iter, float(target), xref,
                 0.25 * skin * skin, f)
        if _REPORT:
            _REPORT[-1](int(state[_ITER]), max_iter, float(state[_MAXOV]))
    return ForceBiasedResult(x, int(state[_ITER]), bool(state[_DONE]), float(state[_MAXOV]), float(state[_K]))


def overlap_statistics(x, radius, d_ref: float) -> dict:
    """Overlapping pairs of a packing: count, and mean / p90 / p99 / max overlap relative to the
    diameter ``d_ref`` [m]."""
    r = np.asarray(radius, float)
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    ov = (r[pairs[:, 0]] + r[pairs[:, 1]] - np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
          if len(pairs) else np.zeros(0))
    ov = ov[ov > 0] / d_ref
    if len(ov) == 0:
        return {"overlapping_pairs": 0, "overlap_mean_rel": 0.0, "overlap_p90_rel": 0.0, "overlap_p99_rel": 0.0,
                "overlap_max_rel": 0.0}
    return {"overlapping_pairs": int(len(ov)), "overlap_mean_rel": float(ov.mean()),
            "overlap_p90_rel": float(np.percentile(ov, 90)), "overlap_p99_rel": float(np.percentile(ov, 99)),
            "overlap_max_rel": float(ov.max())}
