"""Beam bonds between particle centres (theory.md (27)–(36)) and their laws (37)–(41).

Pure scalar functions returning tuples of floats (CPU and CUDA compatible, see contact.py).

Conventions (theory.md, section 4): b = x_L − x_R, n = b/|b|; forces and torques returned act on L,
R receives the opposite force and the torque −M_n − M_t − (b/2 × F_t).

Stored vectors are carried from the previous bond axis to the current one with a *proper*
rotation (the reference code's unnormalised rotation is a known defect):

* the minimal rotation taking the old axis n_o onto the new axis n,
  R u = c u + s × u + s (s·u)/(1 + c),  c = n_o·n, s = n_o × n  (exactly orthogonal);
* then the rotation about n by the mean spin φ = dt (ω_L + ω_R)·n / 2 in Cayley form
  (exactly orthogonal; its angle 2 atan(φ/2) equals φ to O(φ³), ~1e-13 relative here).

The previous axis is reconstructed as b − dt (v_L − v_R): leapfrog positions moved by exactly
dt·v during the last step, so no per-bond copy of the old axis needs to be stored.

The normal moment M_n stays parallel to n and is stored as its signed magnitude along n.

Law ids and break causes are named in :mod:`dembpm.layout` (registry, see ARCHITECTURE.md
"How to add a bond model"); the bond-type table's columns too (``T_*``).
"""
import math

from .._jit import body, helper
from ..layout import (CAUSE_COMPRESSION_STRAIN, CAUSE_DRAW_DUE, CAUSE_NAMES, CAUSE_NONE, CAUSE_NORMAL_STRESS,  # noqa: F401
                      CAUSE_SHEAR_STRESS, CAUSE_TENSION_STRAIN, ELASTIC, ELASTO_PLASTIC, MICRO_CRACKING)
from .rng import uniform



@helper
def section(d):
    """Cross-section of a bond of diameter d: A, I, J (= 2I) and R_b."""
    r = 0.5 * d
    A = math.pi * r * r
    I = 0.25 * math.pi * r * r * r * r
    return A, I, 2.0 * I, r


@helper
def carry_vector(ux, uy, uz, onx, ony, onz, sx, sy, sz, c, k, nx, ny, nz, t, g):
    """Carry a stored vector from the old bond axis to the new one, then spin it about the new
    axis n.  Minimal rotation: R u = c u + s × u + s (s·u) k with c = n_o·n, s = n_o × n,
    k = 1/(1 + c).  Spin (Cayley form, exactly orthogonal, angle 2 atan(t) = φ − O(φ³)):
    u' = u + g (t n × u + t² n × (n × u)),  t = φ/2, g = 2/(1 + t²)."""
    d = (sx * ux + sy * uy + sz * uz) * k
    ax = c * ux + (sy * uz - sz * uy) + sx * d
    ay = c * uy + (sz * ux - sx * uz) + sy * d
    az = c * uz + (sx * uy - sy * ux) + sz * d
    px = ny * az - nz * ay
    py = nz * ax - nx * az
    pz = nx * ay - ny * ax
    qx = ny * pz - nz * py
    qy = nz * px - nx * pz
    qz = nx * py - ny * px
    return (ax + g * t * (px + t * qx), ay + g * t * (py + t * qy), az + g * t * (pz + t * qz))


@helper
def beam_kinematics(bx, by, bz, vLx, vLy, vLz, vRx, vRy, vRz,
                    wLx, wLy, wLz, wRx, wRy, wRz, dt, d, L0, E, G,
                    xix, xiy, xiz, Mn, Mtx, Mty, Mtz):
    """Advance a bond's stored shear displacement and moments by one step, theory.md (29)–(33).

    Returns (eps_T, l, nx, ny, nz, xix, xiy, xiz, Mn, Mtx, Mty, Mtz)."""
    l = math.sqrt(bx * bx + by * by + bz * bz)
    il = 1.0 / l
    nx = bx * il
    ny = by * il
    nz = bz * il
    # previous axis from the last leapfrog drift
    ox = bx - dt * (vLx - vRx)
    oy = by - dt * (vLy - vRy)
    oz = bz - dt * (vLz - vRz)
    io = 1.0 / math.sqrt(ox * ox + oy * oy + oz * oz)
    ox *= io
    oy *= io
    oz *= io
    c = ox * nx + oy * ny + oz * nz
    sx = oy * nz - oz * ny
    sy = oz * nx - ox * nz
    sz = ox * ny - oy * nx
    k = 1.0 / (1.0 + c)
    wsx = wLx + wRx
    wsy = wLy + wRy
    wsz = wLz + wRz
    t = 0.25 * dt * (wsx * nx + wsy * ny + wsz * nz)  # φ/2, φ = dt (ω_L + ω_R)·n / 2
    g = 2.0 / (1.0 + t * t)
    xix, xiy, xiz = carry_vector(xix, xiy, xiz, ox, oy, oz, sx, sy, sz, c, k, nx, ny, nz, t, g)
    Mtx, Mty, Mtz = carry_vector(Mtx, Mty, Mtz, ox, oy, oz, sx, sy, sz, c, k, nx, ny, nz, t, g)

    # relative velocity of L with respect to R at the bond centre, and relative spin
    hbx = 0.5 * bx
    hby = 0.5 * by
    hbz = 0.5 * bz
    vrx = vLx - vRx - (wsy * hbz - wsz * hby)
    vry = vLy - vRy - (wsz * hbx - wsx * hbz)
    vrz = vLz - vRz - (wsx * hby - wsy * hbx)
    vn = vrx * nx + vry * ny + vrz * nz
    wrx = wLx - wRx
    wry = wLy - wRy
    wrz = wLz - wRz
    wn = wrx * nx + wry * ny + wrz * nz

    A, I, J, Rb = section(d)
    iL0 = 1.0 / L0
    xix -= (vrx - vn * nx) * dt                      # (31)
    xiy -= (vry - vn * ny) * dt
    xiz -= (vrz - vn * nz) * dt
    Mn -= G * J * iL0 * wn * dt                      # (32)
    kb = E * I * iL0 * dt
    Mtx -= kb * (wrx - wn * nx)                      # (33)
    Mty -= kb * (wry - wn * ny)
    Mtz -= kb * (wrz - wn * nz)
    eps = (l - L0) * iL0
    return eps, l, nx, ny, nz, xix, xiy, xiz, Mn, Mtx, Mty, Mtz


@helper
def plastic_law(law, eps, eps_p, E, sig_y, sig_yc, W, seed, bond_id, events, draws):
    """Normal stress of the elasto-plastic (38) or micro-cracking (39) law (theory.md).

    Returns (sigma_b, eps_p, events).  Elasto-plastic: return mapping onto ±yield.  Micro-
    cracking: when the trial stress reaches the yield stress σ_y (or −σ_yc) the stress drops
    to η σ_y (or −η σ_yc), η = W·U with U = uniform(seed, bond id, event); ε_p is set so that
    E (ε_T − ε_p) equals the dropped stress.  Without ``draws`` a due draw is not made:
    events = −1 says so (see :func:`bond_step`)."""
    sig = E * (eps - eps_p)
    # (each branch returns: a variable assigned in several branches trips Numba's SSA check
    # when this is inlined three levels deep, as in the vectorised bond loop)
    if law == ELASTO_PLASTIC:
        if sig > sig_y:
            return sig_y, eps - sig_y / E, events
        if sig < -sig_yc:
            return -sig_yc, eps + sig_yc / E, events
        return sig, eps_p, events
    if (sig >= sig_y or sig <= -sig_yc) and not draws:
        return sig, eps_p, -1.0
    if sig >= sig_y:
        s = W * uniform(seed, bond_id, events) * sig_y            # η σ_y, η = W U
        return s, eps - s / E, events + 1.0
    if sig <= -sig_yc:
        s = -(W * uniform(seed, bond_id, events)) * sig_yc        # −η σ_yc
        return s, eps - s / E, events + 1.0
    return sig, eps_p, events


@helper
def stress_measures(sig_b, A, I, J, Rb, Ftx, Fty, Ftz, Mn, Mtx, Mty, Mtz):
    """theory.md (35): σ = F_n,signed/A + |M_t| R_b/I (tension positive), τ = |F_t|/A + |M_n| R_b/J."""
    mt = math.sqrt(Mtx * Mtx + Mty * Mty + Mtz * Mtz)
    ft = math.sqrt(Ftx * Ftx + Fty * Fty + Ftz * Ftz)
    return sig_b + mt * Rb / I, ft / A + abs(Mn) * Rb / J


@body
def bond_energy(sig_b, E, G, d, L0, xix, xiy, xiz, Mn, Mtx, Mty, Mtz):
    """Elastic energy of a bond, theory.md (36): normal ½σ²AL0/E, shear ½(GA/L0)|ξ|², torsion ½M_n²L0/(GJ),
    bending ½|M_t|²L0/(EI)."""
    A, I, J, Rb = section(d)
    e = 0.5 * sig_b * sig_b * A * L0 / E
    e += 0.5 * G * A / L0 * (xix * xix + xiy * xiy + xiz * xiz)
    e += 0.5 * Mn * Mn * L0 / (G * J)
    e += 0.5 * (Mtx * Mtx + Mty * Mty + Mtz * Mtz) * L0 / (E * I)
    return e


@body
def bond_step(bx, by, bz, vLx, vLy, vLz, vRx, vRy, vRz,
              wLx, wLy, wLz, wRx, wRy, wRz, dt, d, L0, params, state, seed, bond_id, draws):
    """One bond, one step: kinematics, law, breakage and the loads on L and R.

    ``draws``: True makes the random draws of the micro-cracking law (every caller but one).
    False — the vectorised CPU pass, where the 64-bit integer arithmetic of a draw is costly
    in every lane — returns cause = ``CAUSE_DRAW_DUE`` (everything else undefined) for a bond
    that needs one; the caller then calls again with draws.  Either way the bits of a bond's
    results are the same.

    ``params`` is the bond type's row (law, E, G, σ_y, σ_yc, ε_b, ε_bc, σ_max, τ_max, W,
    shear option) and ``state`` the stored (ξ_x, ξ_y, ξ_z, M_n, M_tx, M_ty, M_tz, ε_p, events).
    (Tuples keep the call under CPython's 30-argument limit beyond which calls are compiled
    as ``f(*args)``, which Numba's inliner rejects.)

    Returns (cause, eps_T, FLx, FLy, FLz, TLx, TLy, TLz, TRx, TRy, TRz,
             xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events) — all floats; cause > 0 means
    the bond broke this step and exerts no load from this step on."""
    law, E, G, sig_y, sig_yc, eps_b, eps_bc, sig_max, tau_max, W, shear_opt = params
    xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events = state
    eps, l, nx, ny, nz, xix, xiy, xiz, Mn, Mtx, Mty, Mtz = beam_kinematics(
        bx, by, bz, vLx, vLy, vLz, vRx, vRy, vRz, wLx, wLy, wLz, wRx, wRy, wRz,
        dt, d, L0, E, G, xix, xiy, xiz, Mn, Mtx, Mty, Mtz)
    A, I, J, Rb = section(d)
    cause = float(CAUSE_NONE)
    if law == ELASTIC:
        sig = E * eps
    else:
        if eps > eps_b:                                      # (40)
            cause = float(CAUSE_TENSION_STRAIN)
        elif eps < -eps_bc:
            cause = float(CAUSE_COMPRESSION_STRAIN)
        sig, eps_p, events = plastic_law(law, eps, eps_p, E, sig_y, sig_yc, W, seed, bond_id, events, draws)
        if events < 0.0:
            return (float(CAUSE_DRAW_DUE), eps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                    0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if shear_opt != 0.0:
            lim = sig_y * L0 / G                             # |ξ_t| at which G|ξ_t|/L0 = σ_y
            xi2 = xix * xix + xiy * xiy + xiz * xiz
            if xi2 > lim * lim:                              # compare squares: no sqrt per step
                if law == ELASTO_PLASTIC:
                    s = lim / math.sqrt(xi2)                 # MUSEN's shear cap
                else:
                    if not draws:
                        return (float(CAUSE_DRAW_DUE), eps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                    s = W * uniform(seed, bond_id, events)  # independent shear drop
                    events += 1.0
                xix *= s
                xiy *= s
                xiz *= s
    kt = G * A * (1.0 / L0)
    Ftx = kt * xix
    Fty = kt * xiy
    Ftz = kt * xiz
    if law == ELASTIC:                                       # (37)
        sigma, tau = stress_measures(sig, A, I, J, Rb, Ftx, Fty, Ftz, Mn, Mtx, Mty, Mtz)
        if sigma >= sig_max:
            cause = float(CAUSE_NORMAL_STRESS)
        elif tau >= tau_max:
            cause = float(CAUSE_SHEAR_STRESS)
    if cause != CAUSE_NONE:
        return (cause, eps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events)
    fn = -sig * A
    FLx = fn * nx + Ftx
    FLy = fn * ny + Fty
    FLz = fn * nz + Ftz
    # b/2 × F_t
    hx = 0.5 * (by * Ftz - bz * Fty)
    hy = 0.5 * (bz * Ftx - bx * Ftz)
    hz = 0.5 * (bx * Fty - by * Ftx)
    Mx = Mn * nx + Mtx
    My = Mn * ny + Mty
    Mz = Mn * nz + Mtz
    return (cause, eps, FLx, FLy, FLz, Mx - hx, My - hy, Mz - hz, -Mx - hx, -My - hy, -Mz - hz,
            xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events)
