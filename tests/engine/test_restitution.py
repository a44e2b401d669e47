"""Head-on impacts: measured restitution against the pair's coefficient e.

Justification of the tolerance: integrating the contact law of theory.md (14)–(15) exactly (an ODE
solve with rtol 1e-11, below) gives a restitution equal to e to 1e-8 — the √(5/6) damping of
Hertz contacts is exact.  The engine's leapfrog evaluates damping with the half-step velocity,
a first-order lag: the error is ≤ 0.01 at the advised step (0.1 × Rayleigh) and falls ten-fold
when dt does (checked at dt/10: ≤ 0.001).
"""
import math

import pytest
from scipy.integrate import solve_ivp

from dembpm.physics.contact import damping_beta, effective_moduli
from factories import GRAIN, STEEL, sphere_on_wall, two_spheres

CASES = [0.1, 0.5, 0.9]


def model_restitution(e, Es, Rs, ms, v0):
    b = damping_beta(e)

    def rhs(t, y):
        xi, xd = y
        if xi <= 0:
            return [xd, 0.0]
        Sn = 2 * Es * math.sqrt(Rs * xi)
        F = -(4 / 3) * Es * math.sqrt(Rs) * xi ** 1.5 + 2 * math.sqrt(5 / 6) * b * math.sqrt(Sn * ms) * xd
        return [xd, F / ms]

    def sep(t, y):
        return y[0] if t > 0 else 1.0
    sep.terminal, sep.direction = True, -1
    s = solve_ivp(rhs, (0, 1), [0.0, v0], events=sep, rtol=1e-11, atol=1e-16, max_step=1e-7)
    return -s.y_events[0][0][1] / v0


@pytest.mark.parametrize("e", CASES)
def test_contact_law_restitution_is_e(e):
    Es, _ = effective_moduli(GRAIN.youngs_modulus, GRAIN.poisson_ratio, STEEL.youngs_modulus, STEEL.poisson_ratio)
    assert model_restitution(e, Es, 1e-3, 1e-5, 0.1) == pytest.approx(e, abs=1e-7)


def sphere_sphere(e, dt_factor):
    sim = two_spheres(restitution=e)
    sim = two_spheres(restitution=e, dt=sim.dt * dt_factor)
    sim.run(int(4000 / dt_factor))
    v = sim.velocity
    assert sim.outputs[-1].contacts == 0
    return (v[1, 0] - v[0, 0]) / 0.2


def sphere_wall(e, dt_factor):
    sim = sphere_on_wall(restitution=e)
    sim = sphere_on_wall(restitution=e, dt=sim.dt * dt_factor)
    sim.run(int(4000 / dt_factor))
    return sim.velocity[0, 2] / 0.1


@pytest.mark.parametrize("e", CASES)
@pytest.mark.parametrize("impact", [sphere_sphere, sphere_wall])
def test_restitution_at_advised_dt(impact, e):
    assert impact(e, 1.0) == pytest.approx(e, abs=0.01)


@pytest.mark.parametrize("e", CASES)
@pytest.mark.parametrize("impact", [sphere_sphere, sphere_wall])
def test_restitution_converges_with_dt(impact, e):
    assert impact(e, 0.1) == pytest.approx(e, abs=0.001)
