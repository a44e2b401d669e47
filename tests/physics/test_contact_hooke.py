"""The linear spring–dashpot (Hooke) contact model against its analytic forms, theory.md (20)–(23),
and the registry dispatch that selects it per material pair."""
import math

import numpy as np
import pytest

from dembpm.layout import HERTZ_MINDLIN, HOOKE, N_PAIR_COLUMNS, P_COEF, P_MODEL
from dembpm.physics.contact import (CF_C, CF_F, CF_FEL, CF_H, contact_energy, contact_force, damping_beta, hertz_energy, hertz_mindlin,
                                    hertz_row, hooke, hooke_row)

KN, KT = 2.0e4, 6.0e3
R1, R2, M1, M2 = 0.5e-3, 0.3e-3, 1e-6, 3e-7
RS, MS = R1 * R2 / (R1 + R2), M1 * M2 / (M1 + M2)
Z = (0.0, 0.0, 0.0)


def call(pair, ov, n=(0.0, 0.0, 1.0), v1=Z, w1=Z, v2=Z, w2=Z, h=Z, dt=1e-7, model=hooke):
    return model(*n, ov, R1, R2, RS, MS, *v1, *w1, *v2, *w2, *h, pair, dt)


@pytest.mark.parametrize("ov", [1e-9, 1e-7, 1e-6, 2e-5])
def test_linear_normal_force_and_energy(ov):
    """Elastic normal force k_n ξ (repulsive: on 1 along −n), energy ½ k_n ξ² whose derivative is it."""
    r = call((KN, KT, 0.0, 0.5, 0.0), ov)
    assert r[2] == pytest.approx(-KN * ov, rel=1e-14) and r[0] == 0.0 and r[1] == 0.0
    assert r[CF_FEL] == pytest.approx(KN * ov, rel=1e-14)
    row = hooke_row(KN, KT, 0.0, 0.5, 0.0)
    e = contact_energy(ov, RS, row)
    assert e == pytest.approx(0.5 * KN * ov * ov, rel=1e-14)
    d = 1e-4 * ov
    dE = (contact_energy(ov + d, RS, row) - contact_energy(ov - d, RS, row)) / (2 * d)
    assert dE == pytest.approx(KN * ov, rel=1e-8)


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_normal_dashpot_coefficient(e):
    """Normal damping −2β√(k_n m*) v_n: the force changes linearly with the approach speed."""
    beta = damping_beta(e)
    ov, vn = 1e-6, -0.05                           # body 2 moves towards 1 along −n: v_n < 0
    r0 = call((KN, KT, beta, 0.5, 0.0), ov)
    r1 = call((KN, KT, beta, 0.5, 0.0), ov, v2=(0.0, 0.0, vn))
    c = -2.0 * beta * math.sqrt(KN * MS)
    assert r1[2] - r0[2] == pytest.approx(c * vn, rel=1e-12)
    assert r1[2] < r0[2]                          # damping adds repulsion while approaching


def test_tangential_spring_damping_and_coulomb_cap():
    """Below the cap F_t = k_t ξ_t − 2β√(k_t m*) v_t; above it μ_s|F_n| with ξ_t = F_t/k_t."""
    ov, beta = 1e-6, damping_beta(0.5)
    h = (1e-8, 0.0, 0.0)
    r = call((KN, KT, beta, 10.0, 0.0), ov, h=h, dt=0.0)       # dt = 0: history not incremented
    assert r[0] == pytest.approx(KT * 1e-8, rel=1e-14) and r[CF_H][0] == pytest.approx(1e-8, rel=1e-14)
    vt = 0.01
    rv = call((KN, KT, beta, 10.0, 0.0), ov, h=h, v2=(vt, 0.0, 0.0), dt=0.0)
    assert rv[0] - r[0] == pytest.approx(-2.0 * beta * math.sqrt(KT * MS) * vt, rel=1e-12)
    big = (1e-3, 0.0, 0.0)
    rc = call((KN, KT, beta, 0.3, 0.0), ov, h=big, dt=0.0)
    assert rc[0] == pytest.approx(0.3 * KN * ov, rel=1e-12)
    assert rc[CF_H][0] == pytest.approx(0.3 * KN * ov / KT, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_hooke_contact_is_exactly_antisymmetric(seed):
    rng = np.random.default_rng(seed)
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    v1, w1, v2, w2, h = (tuple(rng.normal(size=3) * s) for s in (0.1, 50.0, 0.1, 50.0, 1e-6))
    pair = (KN, KT, damping_beta(0.3), 0.5, 0.1)
    a = hooke(*n, 1e-6, R1, R2, RS, MS, *v1, *w1, *v2, *w2, *h, pair, 1e-7)
    b = hooke(*(-n), 1e-6, R2, R1, RS, MS, *v2, *w2, *v1, *w1, *(-np.array(h)), pair, 1e-7)
    assert a[CF_F] == tuple(-q for q in b[CF_F]) and a[CF_H] == tuple(-q for q in b[CF_H])
    assert a[CF_C] == b[CF_C]


def test_dispatch_follows_the_model_id():
    """contact_force runs the model named in the row: the same geometry gives Hooke's or Hertz's law."""
    pair5 = (7e7, 2.8e7, damping_beta(0.5), 0.5, 0.1)
    ov = 1e-6
    args = (0.0, 0.0, 1.0, ov, R1, R2, RS, MS) + Z * 4 + Z
    hz = contact_force(*args, hertz_row(*pair5), 1e-7)
    hk = contact_force(*args, hooke_row(KN, KT, pair5[2], 0.5, 0.1), 1e-7)
    assert hz == call(pair5, ov, model=hertz_mindlin)
    assert hk[CF_FEL] == pytest.approx(KN * ov, rel=1e-14)
    assert hz[CF_FEL] == pytest.approx(4 / 3 * 7e7 * math.sqrt(RS) * ov ** 1.5, rel=1e-12)
    assert contact_energy(ov, RS, hertz_row(*pair5)) == hertz_energy(ov, RS, 7e7)
    assert len(hertz_row(*pair5)) == N_PAIR_COLUMNS == len(hooke_row(KN, KT, 0.0, 0.0, 0.0))
    assert hertz_row(*pair5)[P_MODEL] == HERTZ_MINDLIN and hooke_row(KN, KT, 0, 0, 0)[P_MODEL] == HOOKE
    assert hooke_row(KN, KT, 0, 0, 0)[P_COEF] == KN and hooke_row(KN, KT, 0, 0, 0)[P_COEF + 1] == KT   # its own slots
