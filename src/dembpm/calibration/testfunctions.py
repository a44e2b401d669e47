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
