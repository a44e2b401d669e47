"""Poured beds' parts: the settling criterion (44b) and the granules' stand-in spheres (44c)."""
import math

import numpy as np
import pytest

from dembpm.granules.agglomerate import generate
from dembpm.granules.presets import preset
from dembpm.scenarios.pour import centre_of_mass_kinetic_energy, pour_proxies, proxy_material_table


def test_centre_of_mass_kinetic_energy_ignores_motion_inside_a_granule():
    m = np.array([1.0, 3.0, 2.0, 2.0])
    group = np.array([0, 0, 1, 1])
    v = np.zeros((4, 3))
    v[0, 2], v[1, 2] = 3.0, -1.0          # granule 0: momentum 0, only internal motion
    v[2:, 0] = 2.0                        # granule 1 moves as a whole: ½ · 4 · 2²
    assert centre_of_mass_kinetic_energy(m, v, group, 2) == pytest.approx(8.0, rel=1e-15)
    v[1, 2] = 0.0                         # now granule 0's centre moves at 3/4 m/s: + ½ · 4 · (3/4)²
    assert centre_of_mass_kinetic_energy(m, v, group, 2) == pytest.approx(8.0 + 1.125, rel=1e-15)
    assert centre_of_mass_kinetic_energy(m, v, group, 3) == pytest.approx(9.125, rel=1e-15)   # empty group


@pytest.mark.parametrize("name", ["LF", "HF-A"])
def test_proxy_sphere_is_as_heavy_as_its_granule_and_of_its_outer_material(name):
    p = preset(name)
    table, mid = proxy_material_table(p, 2.0e-6, 1.2e-3)
    outer = p.coating if p.coating is not None else p.core
    assert table.materials[mid].name == outer.name
    assert table.materials[mid].density * 4 / 3 * math.pi * 1.2e-3 ** 3 == pytest.approx(2.0e-6, rel=1e-12)
    assert table.materials[mid].youngs_modulus == outer.youngs_modulus
    others = [m for m in table.materials if m.name != outer.name]
    assert others == [m for m in p.material_table().materials if m.name != outer.name]


def test_proxy_spheres_fall_into_the_cylinder_and_come_to_rest():
    """Stand-in spheres dropped from a loose column settle on the base inside the cylinder with
    their kinetic energy below the fraction asked, and fall as far as gravity takes them."""
    p = preset("LF", **{"structure.outer_diameter": 1.0e-3, "structure.packing": "free"})
    g = generate(p, seed=1)
    Ra, Dc = 0.5e-3, 3.2e-3
    c0 = np.array([[0.0, 0.0, 0.7e-3], [0.6e-3, 0.0, 2.0e-3], [-0.5e-3, 0.3e-3, 3.4e-3], [0.0, -0.6e-3, 4.8e-3]])
    c, rep = pour_proxies(c0, Ra, g.mass(p), p, cylinder_diameter=Dc, seed=0, fraction=1e-3, max_time=1.0)
    assert rep["kinetic_energy_J"] < 1e-3 * rep["potential_energy_released_J"]
    assert np.all(np.hypot(c[:, 0], c[:, 1]) <= 0.5 * Dc - Ra * (1 - 0.02))
    assert np.all(c[:, 2] >= Ra * (1 - 0.02)) and np.all(c[:, 2] < c0[:, 2])
    assert np.min(c[:, 2]) == pytest.approx(Ra, rel=0.02)          # the lowest rests on the base
    assert rep["bed_height_m"] < 4.8e-3 + Ra
    weight = g.mass(p) * p.mass_scaling * 9.81          # the pour falls at g: scaled masses, true g (44b)
    assert rep["potential_energy_released_J"] == pytest.approx(weight * np.sum(c0[:, 2] - c[:, 2]), rel=1e-9)
