"""The calibration objective (theory.md (50), (51)): the simulated force at the experimental
displacements and J = Σᵢ [F_sim(xᵢ) − F_exp(xᵢ)]²."""
from __future__ import annotations

import numpy as np

from ..data.curves import Curve
from ..errors import ParameterError

OBJECTIVES = ("sse", "nrmse")


def simulated_at(u_sim, F_sim, x) -> np.ndarray:
    """The simulated force [N] at the experimental displacements ``x`` [m] (linear interpolation;
    a point beyond the simulated travel takes the last simulated force)."""
    u_sim = np.asarray(u_sim, float)
    F_sim = np.asarray(F_sim, float)
    # the punch moves monotonically; guard against equal consecutive displacements
    u_m = np.maximum.accumulate(u_sim)
    return np.interp(x, u_m, F_sim)


def objective(curve: Curve, u_sim, F_sim, kind: str = "sse") -> float:
    """``sse``: J = Σᵢ [F_sim(xᵢ) − F_exp(xᵢ)]² [N²];  ``nrmse``: √(J/n) / max F_exp [-]."""
    if kind not in OBJECTIVES:
        raise ParameterError(f"objective must be one of {OBJECTIVES}, got {kind!r}")
    if len(u_sim) < 2 or not np.all(np.isfinite(F_sim)):
        return float("inf")
    r = simulated_at(u_sim, F_sim, curve.displacement_m) - curve.force_N
    J = float(np.sum(r * r))
    if kind == "sse":
        return J
    return float(np.sqrt(J / len(r)) / max(float(np.max(np.abs(curve.force_N))), 1e-300))
