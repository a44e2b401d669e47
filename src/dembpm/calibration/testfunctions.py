"""Standard optimisation test functions on {name: value} points (picklable, for executors):
sphere (minimum 0 at 0), Rosenbrock (0 at 1), Rastrigin (0 at 0)."""
from __future__ import annotations

import math

import numpy as np


def _vec(values: dict) -> np.ndarray:
    return np.array([values[k] for k in sorted(values, key=lambda s: int(s[1:]) if s[1:].isdigit() else s)])


def sphere(values: dict) -> float:
    x = _vec(values)
    return float(np.sum(x * x))


def rosenbrock(values: dict) -> float:
    x = _vec(values)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def rastrigin(values: dict) -> float:
    x = _vec(values)
    return float(10.0 * len(x) + np.sum(x * x - 10.0 * np.cos(2.0 * math.pi * x)))


BOUNDS = {"sphere": 100.0, "rosenbrock": 30.0, "rastrigin": 5.12}
FUNCTIONS = {"sphere": sphere, "rosenbrock": rosenbrock, "rastrigin": rastrigin}


def space(name: str, dim: int):
    from .space import Parameter, ParameterSpace
    b = BOUNDS[name]
    return ParameterSpace([Parameter(f"x{k}", f"x{k}", -b, b) for k in range(dim)], f"{name}-{dim}d")


def separable_response(values: dict) -> dict:
    """For sensitivity tests: crushing force ∝ E·(1 + 0.02·log10 w), crushing displacement ∝ eb,
    ``dummy`` inert."""
    E, eb, w = values["E"], values["eb"], values["w"]
    return {"objective": E * eb, "summary": {"crushing_force_N": 1e-8 * E * (1 + 0.02 * math.log10(w)),
                                             "crushing_displacement_m": 0.1 * eb}}


def linear_response(values: dict) -> dict:
    """For Morris tests: outputs linear in log10(E) and in eb, independent of ``dummy``."""
    return {"objective": 0.0, "summary": {"crushing_force_N": 3.0 * math.log10(values["E"]),
                                          "crushing_displacement_m": -2.0 * values["eb"]}}


# the same functions on an (m, n) array of points, for ParticleSwarm.minimize directly
def sphere_batch(X):
    return np.sum(X ** 2, axis=1)


def rosenbrock_batch(X):
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def rastrigin_batch(X):
    return 10.0 * X.shape[1] + np.sum(X ** 2 - 10.0 * np.cos(2.0 * math.pi * X), axis=1)


BATCH = {"sphere": sphere_batch, "rosenbrock": rosenbrock_batch, "rastrigin": rastrigin_batch}


# --------------------------------------------------------------------------- a synthetic calibration
#: the known optimum of :func:`synthetic_lf` and the shape of its landscape
SYNTHETIC_TRUTH = {"E": 3e8, "eb": 4.5e-3}
SYNTHETIC_PLATEAU = 18530.0       # N²: J where the bonds break at once (the coated target's own Σ F²)
SYNTHETIC_FLOOR = 50.0            # N²: J at the optimum
SYNTHETIC_NOISE = 0.25            # scatter of one granule's J, relative to J (none on the plateau)
SYNTHETIC_GRANULES = 4


def synthetic_lf_true(E: float, eb: float) -> float:
    """The noise-free J [N²] of :func:`synthetic_lf`: a curved valley around the truth in
    (log10 E, log10 eb), a plateau where eb < 2.5e-3 (bonds that break at once), as the LF
    SPT objective on the study's domains looks."""
    if eb < 2.5e-3:
        return SYNTHETIC_PLATEAU
    a = (math.log10(E) - math.log10(SYNTHETIC_TRUTH["E"])) / 0.35
    b = (math.log10(eb) - math.log10(SYNTHETIC_TRUTH["eb"])) / 0.15 + 0.6 * a
    return SYNTHETIC_FLOOR + (SYNTHETIC_PLATEAU - SYNTHETIC_FLOOR) * (1.0 - math.exp(-(a * a + b * b)))


def synthetic_lf(values: dict) -> dict:
    """A noisy ensemble objective with a known optimum (:data:`SYNTHETIC_TRUTH`): the mean of
    :data:`SYNTHETIC_GRANULES` "granules", each J + σ z with σ = 0.25 J √(1 − J/plateau) (no
    scatter on the plateau, where every granule carries nothing), z standard normal drawn from
    the point's exact bits (so a point always scores the same: the store and resume work as
    for SPTs); the summary carries the members' sd, as an SPT ensemble point does."""
    E, eb = float(values["E"]), float(values["eb"])
    J = synthetic_lf_true(E, eb)
    key = int.from_bytes(np.array([E, eb]).tobytes()[:16], "little")
    z = np.random.default_rng([key & (2 ** 64 - 1), key >> 64]).standard_normal(SYNTHETIC_GRANULES)
    sigma = SYNTHETIC_NOISE * J * math.sqrt(max(1.0 - J / SYNTHETIC_PLATEAU, 0.0))
    members = np.maximum(J + sigma * z, 0.0)
    return {"objective": float(np.mean(members)),
            "summary": {"granules": SYNTHETIC_GRANULES, "objective_sd": float(np.std(members, ddof=1)),
                        "objective_members": members.tolist(), "true_objective": J}}


def synthetic_lf_space():
    from .space import Parameter, ParameterSpace
    return ParameterSpace([Parameter("E", "E", 1e8, 1e10, "Pa", log=True),
                           Parameter("eb", "eb", 1e-5, 1e-2, "-", log=True)], "synthetic-LF")
