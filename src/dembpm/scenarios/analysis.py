"""Analysis of force–displacement curves, theory.md (45)–(49). SI units."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as V


@dataclass(frozen=True)
class CrushingPoint:
    index: int
    force_N: float
    displacement_m: float
    rule: str          # "force-drop", "bond-collapse" or "maximum" ("none" for an empty curve)


def crushing_point(u, force, bonds=None, drop: float = 0.3, min_peak: float = 0.1,
                   min_collapse: float = 0.05) -> CrushingPoint:
    """The crushing point of a compression curve.

    Rule "force-drop": the first force maximum that is followed by a major drop — the force
    falls to (1 − ``drop``) of that maximum before it is exceeded again.  Rule "bond-collapse"
    (used when no such drop exists, e.g. when fragments stay between the plates and the force
    keeps rising): the onset of the bond collapse, the point of steepest loss of bonds per
    displacement (``bonds`` = active bonds at each point) — provided the curve loses at least
    ``min_collapse`` of its initial bonds in all (a few bonds breaking while the granule stays
    whole is no crush).  Peaks below ``min_peak`` × the largest force (contact chatter at first
    touch) are not candidates.  Otherwise rule "maximum": the largest force."""
    u = np.asarray(u, float)
    F = np.asarray(force, float)
    drop = V.number("drop", drop, "fraction of the peak force", 0.0, 1.0, lo_open=True, hi_open=True)
    min_peak = V.number("min_peak", min_peak, "fraction of the largest force", 0.0, 1.0)
    min_collapse = V.number("min_collapse", min_collapse, "fraction of the initial bonds", 0.0, 1.0)
    if len(F) == 0:
        return CrushingPoint(-1, 0.0, 0.0, "none")
    floor = min_peak * float(np.max(F))
    peak = 0
    for k in range(1, len(F)):
        if F[k] > F[peak]:
            peak = k
        elif F[k] <= (1.0 - drop) * F[peak] and F[peak] > 0 and F[peak] >= floor:
            return CrushingPoint(peak, float(F[peak]), float(u[peak]), "force-drop")
    b = None if bonds is None else np.asarray(bonds, float)
    if b is not None and len(b) > 2 and b[0] > 0 and (b[0] - b[-1]) >= min_collapse * b[0]:
        du = np.diff(u)
        rate = np.where(du > 0, -np.diff(b) / np.where(du > 0, du, 1.0), 0.0)
        if np.any(rate > 0):
            k = int(np.argmax(rate))         # steepest loss between k and k+1: onset at k
            return CrushingPoint(k, float(F[k]), float(u[k]), "bond-collapse")
    k = int(np.argmax(F))
    return CrushingPoint(k, float(F[k]), float(u[k]), "maximum")


def energy_absorbed(u, force) -> float:
    """∫ F du [J] by the trapezoidal rule."""
    u = np.asarray(u, float)
    F = np.asarray(force, float)
    return float(np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(u))) if len(u) > 1 else 0.0


def initial_stiffness(u, force, upto_force: float) -> float:
    """Initial slope [N/m]: least-squares line through the points from first contact (F > 0)
    up to ``upto_force`` [N] (e.g. half the crushing force)."""
    u = np.asarray(u, float)
    F = np.asarray(force, float)
    if not np.any(F > 0):
        return float("nan")
    start = int(np.argmax(F > 0))
    above = np.nonzero(F[start:] > upto_force)[0]
    stop = start + int(above[0]) if len(above) else len(F)
    idx = np.arange(max(start - 1, 0), stop)       # include the last point before contact
    if len(idx) < 2:
        return float("nan")
    return float(np.polyfit(u[idx], F[idx], 1)[0])


@dataclass(frozen=True)
class Normalised:
    index: int                # first point at or above the threshold (-1: never reached)
    displacement_m: float     # punch displacement at the threshold
    bed_height_m: float       # bed height at the threshold
    strain: np.ndarray        # (u − u_th)/H_th, NaN before the threshold
    stress_Pa: np.ndarray     # F / cross-section


def threshold_normalise(u, force, height, area: float, threshold: float = 1e3) -> Normalised:
    """MPT normalisation: strain counted from the first point where the punch force reaches
    ``threshold`` [N], relative to the bed height ``height`` [m] at that moment; stress = F/area."""
    u = np.asarray(u, float)
    F = np.asarray(force, float)
    H = np.asarray(height, float)
    area = V.number("area", area, "m^2", 0.0, np.inf, lo_open=True, hi_open=True)
    stress = F / area
    hit = np.nonzero(F >= threshold)[0]
    if len(hit) == 0:
        return Normalised(-1, float("nan"), float("nan"), np.full(len(u), np.nan), stress)
    k = int(hit[0])
    strain = np.where(np.arange(len(u)) >= k, (u - u[k]) / H[k], np.nan)
    return Normalised(k, float(u[k]), float(H[k]), strain, stress)


def value_at(x, y, x0) -> float:
    """Linear interpolation of y at x0 on the increasing part of x (NaN outside)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x)
    if not np.any(ok) or x0 < np.nanmin(x) or x0 > np.nanmax(x):
        return float("nan")
    return float(np.interp(x0, x[ok], y[ok]))


#: mean contact overlap / largest particle diameter beyond which Hertz–Mindlin is outside its
#: validity (the study's guideline: 2–4 %)
HERTZ_VALIDITY_OVERLAP = 0.04


def overlap_warning(u, overlap_mean_rel, limit: float = HERTZ_VALIDITY_OVERLAP) -> str | None:
    """A warning (or None) when the mean contact overlap [fraction of the largest diameter]
    exceeds ``limit``: from which punch displacement [m] on, and how far it went."""
    u = np.asarray(u, float)
    o = np.asarray(overlap_mean_rel, float)
    over = np.nonzero(o > limit)[0]
    if len(over) == 0:
        return None
    k = int(over[0])
    return (f"the mean contact overlap exceeds {100 * limit:g} % of the largest particle diameter from "
            f"{u[k] * 1e3:.3g} mm of punch travel on (up to {100 * float(np.max(o)):.3g} %): beyond the Hertz–Mindlin "
            "validity guideline (2–4 %), so the stresses from there on are less reliable")

