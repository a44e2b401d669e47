"""Analysis of force–displacement curves, theory.md (45)–(49). SI units."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as V


@dataclass(frozen=True)
class CrushingPoint:
    index: int
    force_N: float
    displacement_m: float
    rule: str          # "force-drop", "bond-collapse" or "maximum" ("none" for an empty curve)


def _crush_arguments(drop, min_peak, min_collapse, margin):
    drop = V.number("drop", drop, "fraction of the peak force", 0.0, 1.0, lo_open=True, hi_open=True)
    min_peak = V.number("min_peak", min_peak, "fraction of the largest force", 0.0, 1.0)
    min_collapse = V.number("min_collapse", min_collapse, "fraction of the initial bonds", 0.0, 1.0)
    if not (isinstance(margin, (int, float)) and not isinstance(margin, bool) and margin >= 0.0):
        raise V.ParameterError(f"margin = {margin!r} m must be a travel ≥ 0 m (math.inf: decided at the end)")
    return drop, min_peak, min_collapse, float(margin)


def crush_decision(u, force, bonds, k: int, drop: float = 0.3, min_peak: float = 0.1, min_collapse: float = 0.05,
                   margin: float = math.inf, initial_bonds: int | None = None) -> CrushingPoint | None:
    """The crushing point that rule (46) decides at point ``k`` of a curve with a bond series,
    from the points ``0 … k`` alone (None: nothing decided there).  Because it reads no later
    point, a run may stop at the first ``k`` that decides: the curve it has is all that
    :func:`crushing_point` of the whole run would use.  ``margin`` [m]: how far past its onset a
    steepest bond loss must stand before it is decided (theory.md (46)); ``initial_bonds``: the
    bonds before the first point (the curve then starts from u = 0, F = 0 with them, so that
    bonds lost before the first output count)."""
    drop, min_peak, min_collapse, margin = _crush_arguments(drop, min_peak, min_collapse, margin)
    u, F, b, shift = _with_start(u, force, bonds, initial_bonds)
    k = k + shift
    return _real(_decide(u[:k + 1], F[:k + 1], b[:k + 1], drop, min_peak, min_collapse, margin), u, F, shift)


def _with_start(u, force, bonds, initial_bonds):
    """The arrays (float), with the state before the first point prepended when
    ``initial_bonds`` is given: (u, F, b, 1); else (u, F, b, 0)."""
    u = np.asarray(u, float)
    F = np.asarray(force, float)
    b = None if bonds is None else np.asarray(bonds, float)
    if initial_bonds is None or b is None:
        return u, F, b, 0
    return (np.concatenate([[0.0], u]), np.concatenate([[0.0], F]),
            np.concatenate([[float(initial_bonds)], b]), 1)


def _real(cp, u, F, shift):
    """A crushing point found on the arrays of :func:`_with_start`, indexed in the given curve
    (an onset at the prepended start becomes the first recorded point)."""
    if cp is None or shift == 0:
        return cp
    i = max(cp.index, shift)
    return CrushingPoint(i - shift, float(F[i]), float(u[i]), cp.rule)


def _decide(u, F, b, drop, min_peak, min_collapse, margin):
    """Rule (46) at the last point of the arrays (all of the same length ≥ 1)."""
    k = len(F) - 1
    if k < 1 or b[0] <= 0:
        return None
    # a major force drop below the running peak, with bonds broken in it
    p = int(np.argmax(F[:k]))
    if F[p] > 0.0 and F[k] <= (1.0 - drop) * F[p] and b[p] - b[k] >= 1.0:
        return CrushingPoint(p, float(F[p]), float(u[p]), "force-drop")
    # bond collapse: the steepest loss of bonds per displacement (interval j between j−1 and j)
    loss = b[:-1] - b[1:]
    du = np.diff(u)
    rate = np.where((du > 0) & (loss > 0), loss / np.where(du > 0, du, 1.0), 0.0)
    if b[k] <= min_collapse * b[0]:                # disintegrated: (1 − min_collapse) of the bonds gone
        if np.any(rate > 0) or np.any(loss > 0):   # (a loss without travel: the largest such)
            j = int(np.argmax(rate)) if np.any(rate > 0) else int(np.argmax(loss))
            return CrushingPoint(j, float(F[j]), float(u[j]), "bond-collapse")
        return None
    c = _steepest_loaded_loss(F, loss, rate, min_peak, min_collapse * b[0])
    if c is not None and u[k] - u[c] >= margin:
        return CrushingPoint(c, float(F[c]), float(u[c]), "bond-collapse")
    return None


def _steepest_loaded_loss(F, loss, rate, min_peak, min_bonds):
    """The onset index of the steepest bond loss among the intervals that start under load
    (force ≥ ``min_peak`` × the largest force so far), when those intervals lose ≥ ``min_bonds``
    bonds in all; else None."""
    loaded = (F[:-1] >= min_peak * float(np.max(F))) & (rate > 0)
    if not np.any(loaded) or float(np.sum(loss[loaded])) < min_bonds:
        return None
    return int(np.argmax(np.where(loaded, rate, -1.0)))


def crushing_point(u, force, bonds=None, drop: float = 0.3, min_peak: float = 0.1,
                   min_collapse: float = 0.05, margin: float = math.inf,
                   initial_bonds: int | None = None) -> CrushingPoint:
    """The crushing point of a compression curve, theory.md (46).

    With a bond series (``bonds``: active bonds at each point) the rule reads the curve in
    order and the first point that decides it gives the crushing point — no later point
    changes it (:func:`crush_decision`), so an SPT may stop there:

    * "force-drop": the force falls to (1 − ``drop``) of the running peak, and bonds broke
      between the peak and that point (chatter at first touch breaks none): the peak;
    * "bond-collapse": the onset of the steepest loss of bonds per displacement among the
      intervals that start under load (force ≥ ``min_peak`` × the largest force so far), once
      those intervals have lost ≥ ``min_collapse`` of the initial bonds and that onset has stood
      ``margin`` [m] of travel without a steeper loss (``math.inf``: at the end of the curve);
      or, as soon as all but ``min_collapse`` of the bonds are gone (a granule that falls apart,
      under load or not), the onset of the steepest loss of all;
    * at the end of the curve, undecided: the steepest loaded loss if the loaded intervals lost
      ≥ ``min_collapse`` of the bonds, else "maximum": the largest force.

    Without a bond series (a force curve alone) only the drop rule applies, with the whole
    curve's largest force for its floor (peaks below ``min_peak`` × it — contact chatter — are
    not candidates), else "maximum".  ``initial_bonds``: the bonds before the first point (a
    simulation's bonds at its start: then bonds lost before the first output count)."""
    drop, min_peak, min_collapse, margin = _crush_arguments(drop, min_peak, min_collapse, margin)
    if len(np.asarray(force)) == 0:
        return CrushingPoint(-1, 0.0, 0.0, "none")
    u, F = np.asarray(u, float), np.asarray(force, float)
    us, Fs, b, shift = _with_start(u, F, bonds, initial_bonds)        # the bond rule reads from the start
    if b is not None and len(b) == len(Fs) and b[0] > 0:
        for k in range(1, len(Fs)):
            cp = _decide(us[:k + 1], Fs[:k + 1], b[:k + 1], drop, min_peak, min_collapse, margin)
            if cp is not None:
                return _real(cp, us, Fs, shift)
        loss = b[:-1] - b[1:]
        du = np.diff(us)
        rate = np.where((du > 0) & (loss > 0), loss / np.where(du > 0, du, 1.0), 0.0)
        c = _steepest_loaded_loss(Fs, loss, rate, min_peak, min_collapse * b[0])
        if c is not None:
            return _real(CrushingPoint(c, float(Fs[c]), float(us[c]), "bond-collapse"), us, Fs, shift)
    else:
        floor = min_peak * float(np.max(F))
        peak = 0
        for k in range(1, len(F)):
            if F[k] > F[peak]:
                peak = k
            elif F[k] <= (1.0 - drop) * F[peak] and F[peak] > 0 and F[peak] >= floor:
                return CrushingPoint(peak, float(F[peak]), float(u[peak]), "force-drop")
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



#: the zones of :func:`break_locations`: a bond is "near a plate" where its height from the
#: granule's centre passes this fraction of the radius (two caps, 12 % of a uniform sphere's
#: volume), "near the axis" where its distance from the loading axis is below this fraction
#: (35 % of the volume)
PLATE_ZONE, AXIS_ZONE = 0.7, 0.5
#: a bond type "breaks" in a zone where its share of the broken bonds there is at least this
#: many times its share of all its bonds there (theory.md (52a))
ZONE_SHARE = 1.5


def break_locations(broken_position, broken_type, bond_position, bond_type, centre, radius: float,
                    type_names) -> dict:
    """Where the bonds of each type broke in an SPT (study Fig. 8), against where bonds of that
    type are: per type, the bonds and the broken ones, and for the zones "near a plate"
    (|z − z_c| > :data:`PLATE_ZONE` R) and "near the axis" (distance to the loading axis <
    :data:`AXIS_ZONE` R) the fraction of the broken bonds there beside the fraction of all
    bonds of that type there (a zone where bonds break more often than they sit is where that
    type fails; theory.md (52a)).  Positions [m]: the broken bonds' at their break, the bonds' at the start;
    ``centre`` the granule's centre [m], ``radius`` its radius [m]."""
    c = np.asarray(centre, float)

    def zones(pos):
        pos = np.asarray(pos, float).reshape(-1, 3) - c
        return (np.abs(pos[:, 2]) > PLATE_ZONE * radius, np.hypot(pos[:, 0], pos[:, 1]) < AXIS_ZONE * radius)

    bp, ba = zones(broken_position)
    ap, aa = zones(bond_position)
    broken_type, bond_type = np.asarray(broken_type), np.asarray(bond_type)
    out = {}
    for t, name in enumerate(type_names):
        sel, all_ = broken_type == t, bond_type == t
        n, m = int(np.sum(sel)), int(np.sum(all_))
        if m == 0:
            continue

        def frac(z, s, k):
            return float(np.mean(z[s])) if k else None
        out[name] = {"bonds": m, "broken": n, "broken_fraction": n / m,
                     "near_plate_broken": frac(bp, sel, n), "near_plate_all": frac(ap, all_, m),
                     "near_axis_broken": frac(ba, sel, n), "near_axis_all": frac(aa, all_, m)}
    return out
