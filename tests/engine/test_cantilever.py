"""A bonded chain clamped at one end under a tip load, against beam theory with shear.

The bond model is a Timoshenko beam element with shear area A (shear coefficient κ = 1):
δ = P L³/(3 E I) + P L/(G A).  The load is ramped over three fundamental periods and the tip
deflection averaged over the next two, which removes the (undamped) oscillation about the
static shape.  Tolerance 5 % (the issue's); the discretisation error of a 20-bond chain is
about 1/(4·20²) ≈ 0.06 %.
"""
import math

import numpy as np
import pytest

from factories import chain, elastic_bond

N, R, GAP, E, NU = 21, 1e-3, 1e-5, 1e7, 0.3


def test_cantilever_tip_deflection():
    d = 2 * R
    A, I = math.pi * d ** 2 / 4, math.pi * d ** 4 / 64
    G = E / (2 * (1 + NU))
    L0 = 2 * R + GAP
    L = (N - 1) * L0
    expect_per_P = L ** 3 / (3 * E * I) + L / (G * A)
    P = 1e-3 * L / expect_per_P                          # deflection ≈ L/1000
    sim = chain(N, R, GAP, model=elastic_bond(E, NU, d), external_force=np.zeros((N, 3)))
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
    tip = []
    for _ in range(400):
        sim.run(max(int(2 * T1 / sim.dt) // 400, 1))
        tip.append(sim.position[-1, 2])
    delta = -np.mean(tip)
    assert delta == pytest.approx(P * expect_per_P, rel=0.05)
    # the clamp holds: no rotation, no displacement of particle 0
    assert np.array_equal(sim.position[0], [0.0, 0.0, 0.0])
