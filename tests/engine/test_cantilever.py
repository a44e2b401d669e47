"""A bonded chain clamped at one end under a tip load, against beam theory with shear.

The bond model is a Timoshenko beam element with shear area A (shear coefficient κ = 1):
δ(x) = P x²(3L − x)/(6 E I) + P x/(G A).  The load is ramped over three fundamental periods and
the deflection averaged over the next two, which removes the (undamped) oscillation about the
static shape.

Tolerances, from measurements (2026-12, this chain): the tip deflection is 0.27 % below beam
theory and the whole deflected shape within 0.28 % of the tip deflection, so both are checked at
0.5 %.  The shear term is only 0.09–0.14 % of the deflection here — too small for an absolute
check to see — so it is checked on its own: two chains that differ only in Poisson's ratio (same
E I, other G) differ in deflection by P L (1/G₂ − 1/G₁)/A; measured 0.958 of that, checked at
10 % (a chain without shear compliance gives 0, one with twice the shear gives 2).
"""
import math

import numpy as np
import pytest

from factories import chain, elastic_bond

N, R, GAP, E = 21, 1e-3, 1e-5, 1e7
D = 2 * R
A, I = math.pi * D ** 2 / 4, math.pi * D ** 4 / 64
L0 = 2 * R + GAP
L = (N - 1) * L0
P = 1e-3 * L / (L ** 3 / (3 * E * I))                     # bending deflection L/1000


def beam(x, nu):
    G = E / (2 * (1 + nu))
    return P * x ** 2 * (3 * L - x) / (6 * E * I) + P * x / (G * A)


def deflected_shape(nu):
    """Mean deflection [m] (downwards positive) of each particle under the tip load P."""
    sim = chain(N, R, GAP, model=elastic_bond(E, nu, D), external_force=np.zeros((N, 3)))
    m = sim.mass[1]
    omega1 = 1.875 ** 2 * math.sqrt(E * I / (m / L0 * L ** 4))
    T1 = 2 * math.pi / omega1
    ramp = int(3 * T1 / sim.dt)
    chunk = max(ramp // 200, 1)
    f = np.zeros((N, 3))
    for k in range(0, ramp, chunk):
        f[-1, 2] = -P * min(1.0, (k + chunk) / ramp)
        sim.set_external_force(f)
        sim.run(chunk)
    shape = np.zeros(N)
    for _ in range(400):
        sim.run(max(int(2 * T1 / sim.dt) // 400, 1))
        shape -= sim.position[:, 2] / 400
    return shape


@pytest.fixture(scope="module")
def shapes():
    return {nu: deflected_shape(nu) for nu in (0.0, 0.49)}


def test_cantilever_tip_deflection_and_shape(shapes):
    x = np.arange(N) * L0
    w = shapes[0.0]
    assert w[-1] == pytest.approx(beam(L, 0.0), rel=0.005)
    # the clamp holds the root's position and slope: the whole shape follows the clamped beam
    # (a root free to turn would give a rigid rotation, far off this)
    assert np.max(np.abs(w - beam(x, 0.0))) < 0.005 * beam(L, 0.0)


def test_cantilever_shear_compliance(shapes):
    measured = shapes[0.49][-1] - shapes[0.0][-1]
    expected = beam(L, 0.49) - beam(L, 0.0)                 # = P L (1/G(0.49) − 1/G(0)) / A
    assert expected > 0 and measured == pytest.approx(expected, rel=0.10)
