import numba
import numpy as np

from dembpm.physics.rng import uniform, uniform_reference


@numba.njit
def _one(seed, key, ctr):
    return uniform(seed, key, ctr)


def test_compiled_draws_equal_reference():
    for seed, key, ctr in [(0, 0, 0), (1, 2, 3), (2 ** 62, 12345, 99), (7, 2 ** 31 - 1, 1)]:
        assert _one(seed, key, ctr) == uniform_reference(seed, key, ctr)


@numba.njit
def _many(seed, n):
    out = np.empty(n)
    for k in range(n):
        out[k] = uniform(seed, k // 7, k % 7)
    return out


def test_draws_are_uniform_and_keyed():
    u = _many(3, 200000)
    assert u.min() >= 0.0 and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.005
    hist = np.histogram(u, bins=10, range=(0, 1))[0]
    assert np.all(np.abs(hist - 20000) < 600)          # ~4.5 sigma
    assert not np.array_equal(_many(3, 100), _many(4, 100))
    assert np.array_equal(_many(3, 100), _many(3, 100))
