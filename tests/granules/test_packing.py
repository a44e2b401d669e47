"""Packing in a sphere and gap-window bonds."""
import numpy as np
import pytest

from dembpm import ParameterError
from dembpm.granules.bonds import gap_window_pairs
from dembpm.granules.packing import pack_sphere, particle_count


def test_particle_count_rule():
    assert particle_count(2.28e-3, 0.25e-3, 0.36) == round(0.64 * (2.28 / 0.25) ** 3) == 485


def test_same_seed_same_packing_other_seed_other():
    a = pack_sphere(1.5e-3, 0.25e-3, 0.36, seed=4)
    b = pack_sphere(1.5e-3, 0.25e-3, 0.36, seed=4)
    c = pack_sphere(1.5e-3, 0.25e-3, 0.36, seed=5)
    assert np.array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)


def test_confined_packing_stays_inside_and_free_packing_relaxes():
    D, d = 1.5e-3, 0.25e-3
    conf = pack_sphere(D, d, 0.36, seed=1, free=False)
    r = np.linalg.norm(conf.position, axis=1)
    assert r.max() <= 0.5 * (D - d) * (1 + 1e-12)          # no centre outside the sphere
    assert conf.overlap_max_rel > 0.01                   # porosity 0.36: overlaps cannot vanish inside
    free = pack_sphere(D, d, 0.36, seed=1)
    assert free.overlap_max_rel < 2e-3
    assert free.diameter > D
    assert len(r) == particle_count(D, d, 0.36)


def test_gap_window_bonds_equal_brute_force():
    p = pack_sphere(1.5e-3, 0.25e-3, 0.36, seed=2, free=False)
    lo, hi = -0.125e-3, 0.125e-3
    i, j = gap_window_pairs(p.position, p.radius, lo, hi)
    x, r = p.position, p.radius
    gap = np.linalg.norm(x[:, None] - x[None], axis=2) - r[:, None] - r[None]
    bi, bj = np.nonzero(np.triu((gap >= lo) & (gap <= hi), 1))
    assert list(zip(i, j)) == list(zip(bi, bj))


def test_bad_packing_input():
    with pytest.raises(ParameterError, match="porosity"):
        pack_sphere(1e-3, 0.25e-3, 1.5)
    with pytest.raises(ParameterError, match="particle_diameter"):
        pack_sphere(1e-3, 2e-3, 0.36)


def test_size_distribution_packing():
    D, d, sd, phi = 1.8e-3, 0.25e-3, 0.04e-3, 0.36
    p = pack_sphere(D, d, phi, seed=3, diameter_std=sd)
    dia = 2 * p.radius
    assert dia.std() > 0.5 * sd and dia.min() >= 0.5 * d and dia.max() <= 1.5 * d
    solid = np.sum(dia ** 3)                                     # ∝ volume (π/6 cancels)
    assert solid >= (1 - phi) * D ** 3 and solid - dia.max() ** 3 < (1 - phi) * D ** 3
    assert p.overlap_max_rel < 2e-3
    q = pack_sphere(D, d, phi, seed=3, diameter_std=sd)
    assert np.array_equal(p.position, q.position) and np.array_equal(p.radius, q.radius)
    conf = pack_sphere(D, d, phi, seed=3, diameter_std=sd, free=False)
    assert np.all(np.linalg.norm(conf.position, axis=1) + conf.radius <= 0.5 * D * (1 + 1e-12))
