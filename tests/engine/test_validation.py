"""Bad input is rejected before any work, naming the parameter, its unit and range; unstable
runs stop with an error naming the step, the particles and the cause."""
import math
import warnings

import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.engine import (BondModel, Bonds, Material, PairProperties, Particles, Simulation, SimulationError,
                           TimeStepWarning, VelocitySchedule)
from factories import materials, one_bond, two_spheres


@pytest.mark.parametrize("make,words", [
    (lambda: Material("m", -1.0, 1e8, 0.3), ["density", "kg/m^3", "range"]),
    (lambda: Material("m", 1000.0, 1e8, 0.7), ["poisson_ratio", "(-1, 0.5)"]),
    (lambda: PairProperties(0.0, 0.5, 0.1), ["restitution", "(0, 1]"]),
    (lambda: PairProperties(0.5, -0.1, 0.1), ["sliding_friction"]),
    (lambda: BondModel("glue", 1e8, 0.3, 1e-3), ["law", "elastic"]),
    (lambda: BondModel("elasto-plastic", 1e8, 0.3, 1e-3), ["yield_stress", "Pa"]),
    (lambda: BondModel("elastic", 1e8, 0.3, -1e-3), ["diameter", " m"]),
    (lambda: VelocitySchedule((0.0, 0.0), ((0, 0, 0), (0, 0, 1))), ["times", "increase"]),
    (lambda: Particles([[0, 0, 0]], [-1.0], [0]), ["particles.radius", " m"]),
    (lambda: Particles([[0, 0]], [1.0], [0]), ["particles.position", "shape"]),
    (lambda: Particles([[0, 0, float("nan")]], [1.0], [0]), ["particles.position", "NaN"]),
    (lambda: two_spheres(dt=-1e-6), ["dt", " s", "range"]),
    (lambda: two_spheres(threads=0), ["threads"]),
    (lambda: two_spheres(mass_scaling=0.5), ["mass_scaling", "[1, inf)"]),
    (lambda: two_spheres(overlap_guard=2.0), ["overlap_guard"]),
    (lambda: Simulation(Particles([[0, 0, 0], [1, 0, 0]], [1.0, 1.0], [0, 5]), materials()), ["material", "id 5"]),
    (lambda: Simulation(Particles([[0, 0, 0], [3, 0, 0]], [1.0, 1.0], [0, 0]), materials(),
                        bond_models=[BondModel("elastic", 1e8, 0.3, 1.0)], bonds=Bonds([0], [7], 0)),
     ["bonds", "particle ids", "7"]),
    (lambda: Simulation(Particles([[0, 0, 0]], [1.0], [0]), materials(), walls=["floor"]), ["walls"]),
])
def test_bad_input_names_parameter(make, words):
    with pytest.raises(ParameterError) as ei:
        make()
    for w in words:
        assert w in str(ei.value), (w, str(ei.value))


def test_run_arguments_validated():
    sim = two_spheres()
    with pytest.raises(ParameterError, match="steps"):
        sim.run(-1)
    with pytest.raises(ParameterError, match="output_interval"):
        sim.run(10, output_interval=0)
    assert sim.step == 0


def test_timestep_advisor_and_warning():
    sim = two_spheres()
    R, rho, E, nu = 1e-3, 2500.0, 1e8, 0.3
    G = E / (2 * (1 + nu))
    tr = math.pi * R * math.sqrt(rho / G) / (0.1631 * nu + 0.8766)
    assert sim.advice.rayleigh_s == pytest.approx(tr, rel=1e-14)
    assert sim.dt == pytest.approx(0.1 * tr, rel=1e-14)
    b = one_bond(dt=1e-9)
    m = b.mass[0]
    A = math.pi * (1e-3) ** 2 / 4
    assert b.advice.bond_s == pytest.approx(2 * math.sqrt(m / (1e8 * A / 1e-3)), rel=1e-12)
    with pytest.warns(TimeStepWarning, match="exceeds"):
        two_spheres(dt=2 * sim.dt)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        two_spheres(dt=0.5 * sim.dt)


def test_mass_scaling_scales_mass_not_weight():
    a = two_spheres()
    b = two_spheres(mass_scaling=100.0)
    assert b.mass[0] == pytest.approx(100 * a.mass[0], rel=1e-15)
    assert b._fp[3] == 0.0 and b._fp[1] == 0.0
    c = two_spheres(mass_scaling=100.0, gravity=(0, 0, -9.81))
    assert c._fp[3] * c.mass[0] == pytest.approx(-9.81 * a.mass[0], rel=1e-14)


def test_overlap_guard_names_step_and_particles():
    seen = []
    sim = two_spheres(R=1e-3, gap=-0.6e-3, speed=0.0)
    with pytest.raises(SimulationError, match=r"step 0 .*overlap.*particle [01] and particle [01]") as ei:
        sim.run(100, output_interval=10, callback=lambda s, o: seen.append(o.step))
    assert ei.value.step == 0 and sorted(ei.value.particles) == [0, 1]
    assert seen == [1]                       # what was computed was still written out


def test_leaving_domain_names_particle_when_removal_is_off():
    p = Particles([[0, 0, 0], [5e-3, 0, 0]], [1e-3, 1e-3], [0, 0], velocity=[[0, 0, 0], [0, 50.0, 0]])
    sim = Simulation(p, materials(), gravity=(0, 0, 0), domain=((-0.01, -0.01, -0.01), (0.01, 0.01, 0.01)),
                     remove_escaped=False)
    sim.run(10, output_interval=10)
    with pytest.raises(SimulationError, match="left the domain: particle 1") as ei:
        sim.run(100000, output_interval=1000)
    assert ei.value.particles == [1] and ei.value.step > 10
    assert len(ei.value.outputs) >= 2


def test_nan_is_caught():
    p = Particles([[0, 0, 0]], [1e-3], [0], external_force=[[1.0, 0, 0]])
    sim = Simulation(p, materials(), gravity=(0, 0, 0))
    sim._fext[0, 0] = np.inf          # bypass validation: a load that overflows in the integrator
    with pytest.raises(SimulationError, match="NaN or Inf"):
        sim.run(5)
