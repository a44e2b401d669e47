"""Hertz–Mindlin contact with restitution damping and rolling friction (physics.md, [3]–[10]).

Each sub-model is a small pure function of scalars returning a tuple of floats: they compile
with :data:`dembpm._jit.body` for the CPU kernels and with ``numba.cuda.jit(device=True)`` for a
GPU kernel unchanged (no NumPy, no allocation).  :func:`hertz_mindlin` composes them for one
contact: it returns the force on body 1 (body 2 receives the opposite force) and the torques on
both bodies.  Each pair is computed once per step, by the kernel that owns the pair.

Registry (ids used by the kernels, see ARCHITECTURE.md "How to add a contact model"):

========================  ====  ==========================================
sub-model                  id    function
========================  ====  ==========================================
normal: Hertz              0     :func:`hertz_normal`  [3, 4]
damping: restitution       0     :func:`normal_damping`, :func:`tangential_damping` [8]
tangential: Mindlin        0     :func:`mindlin_tangential`, :func:`coulomb_limit` [5]–[9]
rolling: directional       0     :func:`rolling_torque` [10]
========================  ====  ==========================================
"""
import math

from .._jit import body, helper

SQRT_5_6 = math.sqrt(5.0 / 6.0)


def damping_beta(restitution: float) -> float:
    """β = ln e / sqrt(ln² e + π²) (negative; 0 for e = 1) — physics.md, damping."""
    if restitution >= 1.0:
        return 0.0
    le = math.log(restitution)
    return le / math.sqrt(le * le + math.pi * math.pi)


def effective_moduli(E1, nu1, E2, nu2):
    """E* and G* of a pair (physics.md, contact, first bullet). Symmetric in 1 <-> 2 bit for bit."""
    a1 = (1.0 - nu1 * nu1) / E1
    a2 = (1.0 - nu2 * nu2) / E2
    g1 = 2.0 * (2.0 - nu1) * (1.0 + nu1) / E1
    g2 = 2.0 * (2.0 - nu2) * (1.0 + nu2) / E2
    return 1.0 / (a1 + a2), 1.0 / (g1 + g2)


@helper
def hertz_normal(overlap, Rstar, Estar):
    """Hertz [3, 4]: elastic normal force magnitude (4/3) E* √R* ξ^{3/2}, S_n = 2 E* a and the
    contact radius a = √(R* ξ)."""
    a = math.sqrt(Rstar * overlap)
    return (4.0 / 3.0) * Estar * a * overlap, 2.0 * Estar * a, a


@body
def hertz_energy(overlap, Rstar, Estar):
    """Elastic energy stored in a Hertz contact, (8/15) E* √R* ξ^{5/2}."""
    a = math.sqrt(Rstar * overlap)
    return (8.0 / 15.0) * Estar * a * overlap * overlap


@helper
def normal_damping(beta, Sn, mstar, vn):
    """Normal damping [8] along n on body 1: −2√(5/6) β √(S_n m*) v_n (β < 0)."""
    return -2.0 * SQRT_5_6 * beta * math.sqrt(Sn * mstar) * vn


@helper
def tangential_damping_coeff(beta, St, mstar):
    """Tangential damping coefficient [8]: force on body 1 is −2√(5/6) β √(S_t m*) v_rel,t."""
    return -2.0 * SQRT_5_6 * beta * math.sqrt(St * mstar)


@helper
def rotate_history(hx, hy, hz, nx, ny, nz):
    """Project the stored tangential displacement onto the tangent plane of n and rescale it to
    its previous length (MUSEN, physics.md tangential [5]–[7])."""
    old2 = hx * hx + hy * hy + hz * hz
    if old2 == 0.0:
        return 0.0, 0.0, 0.0
    d = hx * nx + hy * ny + hz * nz
    px = hx - d * nx
    py = hy - d * ny
    pz = hz - d * nz
    new2 = px * px + py * py + pz * pz
    if new2 == 0.0:
        return 0.0, 0.0, 0.0
    s = math.sqrt(old2 / new2)
    return px * s, py * s, pz * s


@helper
def coulomb_limit(fx, fy, fz, fmax):
    """Coulomb cap [9]: returns (scale, capped) with scale applied to the spring force."""
    f2 = fx * fx + fy * fy + fz * fz
    if f2 > fmax * fmax:
        return fmax / math.sqrt(f2), 1.0
    return 1.0, 0.0


@helper
def rolling_torque(mu_r, R, fn_el, wx, wy, wz):
    """Rolling friction [10]: M_r = −μ_r R |F_n,el| ω/|ω| on a body with its own spin ω."""
    w2 = wx * wx + wy * wy + wz * wz
    if w2 == 0.0:
        return 0.0, 0.0, 0.0
    s = -mu_r * R * fn_el / math.sqrt(w2)
    return s * wx, s * wy, s * wz


@body
def hertz_mindlin(nx, ny, nz, overlap, R1, R2, Rstar, mstar,
                  v1x, v1y, v1z, w1x, w1y, w1z,
                  v2x, v2y, v2z, w2x, w2y, w2z,
                  hx, hy, hz, pair, dt):
    """One contact 1 -> 2 (n from 1 to 2, overlap > 0), physics.md [3]–[10].

    Returns (Fx, Fy, Fz, T1x, T1y, T1z, T2x, T2y, T2z, hx, hy, hz, Fn_el): the force on 1 (2
    receives −F), the torques on 1 and 2 (R_i n × F_t plus each body's own rolling torque), the
    updated stored tangential displacement and the elastic normal force magnitude.  A wall is
    body 2 with R2 = 0, zero spin, Rstar = R1 and mstar = m1.  ``pair`` = (E*, G*, β, μ_s, μ_r).
    """
    Estar, Gstar, beta, mu_s, mu_r = pair
    # relative velocity of the contact point, rotation included
    r1x = R1 * nx
    r1y = R1 * ny
    r1z = R1 * nz
    r2x = -R2 * nx
    r2y = -R2 * ny
    r2z = -R2 * nz
    c1x = w1y * r1z - w1z * r1y
    c1y = w1z * r1x - w1x * r1z
    c1z = w1x * r1y - w1y * r1x
    c2x = w2y * r2z - w2z * r2y
    c2y = w2z * r2x - w2x * r2z
    c2z = w2x * r2y - w2y * r2x
    vrx = (v2x + c2x) - (v1x + c1x)
    vry = (v2y + c2y) - (v1y + c1y)
    vrz = (v2z + c2z) - (v1z + c1z)
    vn = nx * vrx + ny * vry + nz * vrz
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz

    # normal: Hertz + damping; force on 1 along n
    fel, Sn, a = hertz_normal(overlap, Rstar, Estar)
    fn = -fel + normal_damping(beta, Sn, mstar, vn)
    Fnx = fn * nx
    Fny = fn * ny
    Fnz = fn * nz

    # tangential: Mindlin spring on the rotated history, damping, Coulomb cap
    hx, hy, hz = rotate_history(hx, hy, hz, nx, ny, nz)
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    St = 8.0 * Gstar * a
    sx = St * hx
    sy = St * hy
    sz = St * hz
    scale, capped = coulomb_limit(sx, sy, sz, mu_s * abs(fn))
    if capped > 0.0:
        Ftx = sx * scale
        Fty = sy * scale
        Ftz = sz * scale
        if St > 0.0:
            hx = Ftx / St
            hy = Fty / St
            hz = Ftz / St
    else:
        ct = tangential_damping_coeff(beta, St, mstar)
        Ftx = sx + ct * vtx
        Fty = sy + ct * vty
        Ftz = sz + ct * vtz

    # torques: R_i n × F_t on both bodies, plus each body's rolling friction with its own spin
    cx = ny * Ftz - nz * Fty
    cy = nz * Ftx - nx * Ftz
    cz = nx * Fty - ny * Ftx
    rx, ry, rz = rolling_torque(mu_r, R1, fel, w1x, w1y, w1z)
    qx, qy, qz = rolling_torque(mu_r, R2, fel, w2x, w2y, w2z)
    return (Fnx + Ftx, Fny + Fty, Fnz + Ftz,
            R1 * cx + rx, R1 * cy + ry, R1 * cz + rz,
            R2 * cx + qx, R2 * cy + qy, R2 * cz + qz,
            hx, hy, hz, fel)
