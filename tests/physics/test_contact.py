"""Contact sub-models against their analytic forms (theory.md (10)–(23))."""
import math

import numpy as np
import pytest

from dembpm.physics.contact import (damping_beta, effective_moduli, hertz_mindlin, hertz_normal,
                                    limited_spin, rolling_torque)

E1, NU1, E2, NU2 = 1e8, 0.3, 210e9, 0.28


def test_effective_moduli_formulas():
    Es, Gs = effective_moduli(E1, NU1, E2, NU2)
    assert Es == pytest.approx(1 / ((1 - NU1 ** 2) / E1 + (1 - NU2 ** 2) / E2), rel=1e-15)
    G1, G2 = E1 / (2 * (1 + NU1)), E2 / (2 * (1 + NU2))
    assert Gs == pytest.approx(1 / ((2 - NU1) / G1 + (2 - NU2) / G2), rel=1e-14)
    assert effective_moduli(E1, NU1, E2, NU2) == effective_moduli(E2, NU2, E1, NU1)


@pytest.mark.parametrize("overlap_rel", [1e-8, 1e-5, 1e-3, 1e-2, 5e-2, 0.2])
def test_hertz_force_vs_overlap(overlap_rel):
    """F = (4/3) E* √R* ξ^{3/2}, S_n = 2 E* √(R* ξ): relative error < 1e-12."""
    Rs, Es = 0.4e-3, 7.3e7
    xi = overlap_rel * Rs
    F, Sn, a = hertz_normal(xi, Rs, Es)
    assert abs(F / ((4.0 / 3.0) * Es * math.sqrt(Rs) * xi ** 1.5) - 1) < 1e-12
    assert abs(Sn / (2 * Es * math.sqrt(Rs * xi)) - 1) < 1e-12
    # S_n is the derivative of F
    h = 1e-6 * xi
    dF = (hertz_normal(xi + h, Rs, Es)[0] - hertz_normal(xi - h, Rs, Es)[0]) / (2 * h)
    assert dF == pytest.approx(Sn, rel=1e-6)


@pytest.mark.parametrize("e,beta", [(1.0, 0.0), (0.5, math.log(0.5) / math.sqrt(math.log(0.5) ** 2 + math.pi ** 2))])
def test_damping_beta(e, beta):
    assert damping_beta(e) == pytest.approx(beta, abs=1e-15)


def _args(seed=0, n=None):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=3) if n is None else np.asarray(n, float)
    n /= np.linalg.norm(n)
    v1, w1, v2, w2, h = (rng.normal(size=3) * s for s in (0.1, 50.0, 0.1, 50.0, 1e-6))
    return n, v1, w1, v2, w2, h


def _call(n, ov, R1, R2, m1, m2, v1, w1, v2, w2, h, pair, dt=1e-7):
    Rs = R1 * R2 / (R1 + R2)
    ms = m1 * m2 / (m1 + m2)
    return hertz_mindlin(*n, ov, R1, R2, Rs, ms, *v1, *w1, *v2, *w2, *h, pair, dt)


@pytest.mark.parametrize("seed", range(5))
def test_directed_contact_is_exactly_antisymmetric(seed):
    """Computing a pair from either side gives exactly opposite forces and histories and the
    same torque on each body: the result does not depend on which particle owns the pair."""
    n, v1, w1, v2, w2, h = _args(seed)
    pair = (7e7, 2.8e7, damping_beta(0.3), 0.5, 0.1)
    R1, R2, m1, m2, ov = 0.5e-3, 0.3e-3, 1e-6, 3e-7, 1e-6
    a = _call(n, ov, R1, R2, m1, m2, v1, w1, v2, w2, h, pair)
    b = _call(-n, ov, R2, R1, m2, m1, v2, w2, v1, w1, -h, pair)
    assert a[0:3] == tuple(-q for q in b[0:3])
    assert a[9:12] == tuple(-q for q in b[9:12])
    assert a[3:6] == b[6:9] and a[6:9] == b[3:6]
    assert a[12] == b[12]
    # torque on each body is R_i n × F_t + its rolling torque (μ_r = 0.1 here)
    F = np.array(a[0:3])
    Ft = F - np.dot(F, n) * n
    roll1 = -0.1 * R1 * a[12] * w1 / np.linalg.norm(w1)
    assert np.allclose(a[3:6], R1 * np.cross(n, Ft) + roll1, rtol=1e-12, atol=1e-30)


def test_coulomb_cap_and_history_reset():
    n = np.array([0.0, 0.0, 1.0])
    pair = (7e7, 2.8e7, damping_beta(0.5), 0.3, 0.0)
    R, m, ov = 0.5e-3, 1e-6, 1e-6
    z = np.zeros(3)
    h = np.array([1e-4, 0.0, 0.0])          # far beyond the Coulomb limit
    r = _call(n, ov, R, R, m, m, z, z, z, z, h, pair)
    fn = hertz_normal(ov, R / 2, pair[0])[0]
    ft = np.array(r[0:3]) - np.dot(r[0:3], n) * n
    assert np.linalg.norm(ft) == pytest.approx(0.3 * fn, rel=1e-12)
    assert ft[0] > 0 and abs(ft[1]) < 1e-20
    St = 8 * pair[1] * math.sqrt(R / 2 * ov)
    assert r[9] == pytest.approx(np.linalg.norm(ft) / St, rel=1e-12)   # ξ_t = F_t / S_t


def test_tangential_spring_and_history_rotation():
    """Below the cap the tangential force is S_t ξ_t; a history out of the tangent plane is
    projected and rescaled to its previous length."""
    n = np.array([0.0, 0.0, 1.0])
    pair = (7e7, 2.8e7, 0.0, 10.0, 0.0)
    R, m, ov = 0.5e-3, 1e-6, 1e-6
    z = np.zeros(3)
    h = np.array([3e-9, 0.0, 4e-9])         # |h| = 5e-9, tilted out of the plane
    r = _call(n, ov, R, R, m, m, z, z, z, z, h, pair)
    assert math.hypot(r[9], r[10]) == pytest.approx(5e-9, rel=1e-14) and r[11] == 0.0
    St = 8 * pair[1] * math.sqrt(R / 2 * ov)
    assert r[0] == pytest.approx(St * 5e-9, rel=1e-12)


def test_rolling_torque():
    t = rolling_torque(0.1, 1e-3, 2.0, 0.0, 0.0, -7.0)
    assert t == pytest.approx((0.0, 0.0, 0.1 * 1e-3 * 2.0), rel=1e-15)
    assert rolling_torque(0.1, 1e-3, 2.0, 0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)


def test_limited_spin_cuts_only_the_rolling_torque_that_would_reverse_the_spin():
    """theory.md (22a): w + d to the bit when the full kick keeps the spin's sense; the component
    along ω̂ brought to 0 when the rolling part would reverse it; no rolling torque at all when
    the other torques reverse the spin by themselves."""
    w = np.array([3.0, -4.0, 12.0])                     # |w| = 13
    u = w / 13.0
    d_other = np.array([0.5, 0.2, -0.1])
    for droll, regime in ((2.0, "full"), (20.0, "cut")):
        d = d_other - droll * u                         # the whole kick, rolling part included
        got = np.array(limited_spin(*w, *d, droll))
        if regime == "full":
            assert got.tolist() == (w + d).tolist()
        else:
            a = w + d_other
            assert got @ u == pytest.approx(0.0, abs=1e-12)
            assert got == pytest.approx(a - (a @ u) * u, rel=1e-12)     # the rest of the spin is kept
    d_other = -2.0 * w                                  # other torques reverse the spin alone
    got = np.array(limited_spin(*w, *(d_other - 5.0 * u), 5.0))
    assert got == pytest.approx(w + d_other, rel=1e-12)
    assert limited_spin(0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0) == (1.0, 2.0, 3.0)   # no spin: no rolling torque
