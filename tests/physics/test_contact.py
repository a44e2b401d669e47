"""Contact sub-models against their analytic forms (theory.md (10)–(23))."""
import math

import numpy as np
import pytest

from dembpm.physics.contact import (CF_C, CF_F, CF_FEL, CF_H, CF_LEN, CF_MR, body_torque, damping_beta,
                                    effective_moduli, hertz_mindlin, hertz_normal, limited_spin, rolling_torque)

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
    assert len(a) == CF_LEN
    assert a[CF_F] == tuple(-q for q in b[CF_F])
    assert a[CF_H] == tuple(-q for q in b[CF_H])
    assert a[CF_C] == b[CF_C]                  # n × F_t: (−n) × (−F_t), the same bits
    assert a[CF_FEL] == b[CF_FEL] and a[CF_MR] == b[CF_MR]
    # torque on each body is R_i n × F_t + its rolling torque (μ_r = 0.1 here), theory.md (22), (23)
    F = np.array(a[CF_F])
    Ft = F - np.dot(F, n) * n
    for R, w in ((R1, w1), (R2, w2)):
        T = body_torque(R, *a[CF_C], a[CF_MR], *w)
        roll = -0.1 * R * a[CF_FEL] * w / np.linalg.norm(w)
        assert np.allclose(T[0:3], R * np.cross(n, Ft) + roll, rtol=1e-12, atol=1e-30)
        assert T[3] == pytest.approx(0.1 * R * a[CF_FEL], rel=1e-15)


def test_body_torque_of_summed_contacts_is_the_sum_of_their_torques():
    """The engine sums n × F_t and μ_r |F_n,el| over a body's contacts and takes the torque once
    (body_torque): the same, to rounding, as the sum of each contact's torque — the rolling
    torques all point along −ω̂ of the same body."""
    rng = np.random.default_rng(3)
    R, w = 0.4e-3, rng.normal(size=3) * 30.0
    pair = (7e7, 2.8e7, damping_beta(0.3), 0.5, 0.1)
    outs = []
    for seed in range(6):
        n, v1, _, v2, w2, h = _args(seed)
        outs.append(_call(n, 1e-6 * (1 + seed), R, 0.3e-3, 1e-6, 3e-7, v1, w, v2, w2, h, pair))
    each = np.sum([body_torque(R, *o[CF_C], o[CF_MR], *w) for o in outs], axis=0)
    once = body_torque(R, *np.sum([o[CF_C] for o in outs], axis=0), sum(o[CF_MR] for o in outs), *w)
    assert np.allclose(once, each, rtol=1e-13, atol=0.0)
    assert np.linalg.norm(each[0:3]) > 0 and each[3] > 0


def test_coulomb_cap_and_history_reset():
    n = np.array([0.0, 0.0, 1.0])
    pair = (7e7, 2.8e7, damping_beta(0.5), 0.3, 0.0)
    R, m, ov = 0.5e-3, 1e-6, 1e-6
    z = np.zeros(3)
    h = np.array([1e-4, 0.0, 0.0])          # far beyond the Coulomb limit
    r = _call(n, ov, R, R, m, m, z, z, z, z, h, pair)
    fn = hertz_normal(ov, R / 2, pair[0])[0]
    ft = np.array(r[CF_F]) - np.dot(r[CF_F], n) * n
    assert np.linalg.norm(ft) == pytest.approx(0.3 * fn, rel=1e-12)
    assert ft[0] > 0 and abs(ft[1]) < 1e-20
    St = 8 * pair[1] * math.sqrt(R / 2 * ov)
    assert r[CF_H][0] == pytest.approx(np.linalg.norm(ft) / St, rel=1e-12)   # ξ_t = F_t / S_t


def test_tangential_spring_and_history_rotation():
    """Below the cap the tangential force is S_t ξ_t; a history out of the tangent plane is
    projected and rescaled to its previous length."""
    n = np.array([0.0, 0.0, 1.0])
    pair = (7e7, 2.8e7, 0.0, 10.0, 0.0)
    R, m, ov = 0.5e-3, 1e-6, 1e-6
    z = np.zeros(3)
    h = np.array([3e-9, 0.0, 4e-9])         # |h| = 5e-9, tilted out of the plane
    r = _call(n, ov, R, R, m, m, z, z, z, z, h, pair)
    hx, hy, hz = r[CF_H]
    assert math.hypot(hx, hy) == pytest.approx(5e-9, rel=1e-14) and hz == 0.0
    St = 8 * pair[1] * math.sqrt(R / 2 * ov)
    assert r[0] == pytest.approx(St * 5e-9, rel=1e-12)


def test_rolling_torque():
    """(22): size M against the spin, none without spin; body_torque's size is μ_r R |F_n,el|."""
    t = rolling_torque(0.1 * 1e-3 * 2.0, 0.0, 0.0, -7.0)
    assert t == pytest.approx((0.0, 0.0, 0.1 * 1e-3 * 2.0), rel=1e-15)
    assert rolling_torque(0.1 * 1e-3 * 2.0, 0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)
    assert body_torque(1e-3, 0.0, 0.0, 0.0, 0.1 * 2.0, 3.0, 0.0, 4.0) == pytest.approx(
        (-0.2e-3 * 0.6, 0.0, -0.2e-3 * 0.8, 0.2e-3), rel=1e-14)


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
