"""Counter-based random numbers for the bond laws.

A draw is a pure function of (seed, bond id, event number): it does not depend on the order in
which bonds are processed, on the thread count or on the device.  The mixer is SplitMix64's
finaliser (Steele, Lea & Flood 2014), applied three times to absorb the three keys.
All arithmetic is on unsigned 64-bit integers, which wrap modulo 2**64 on CPU and CUDA alike.
"""
import numpy as np

from .._jit import helper

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@helper
def mix64(z):
    """SplitMix64 finaliser of a uint64."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@helper
def uniform(seed, key, counter):
    """U[0, 1) from three non-negative integer keys (run seed, bond id, event number)."""
    h = mix64(np.uint64(seed) + _GOLDEN)
    h = mix64(h ^ (np.uint64(key) + _GOLDEN))
    h = mix64(h ^ (np.uint64(counter) + _GOLDEN))
    return float(h >> _S11) * _INV53


def uniform_reference(seed: int, key: int, counter: int) -> float:
    """Pure-Python reference of :func:`uniform` (used by the tests)."""
    mask = (1 << 64) - 1

    def mix(z):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        return z ^ (z >> 31)

    g = 0x9E3779B97F4A7C15
    h = mix((seed + g) & mask)
    h = mix(h ^ ((key + g) & mask))
    h = mix(h ^ ((counter + g) & mask))
    return (h >> 11) * 2.0 ** -53
