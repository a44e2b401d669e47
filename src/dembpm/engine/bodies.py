"""Loop bodies of one time step, shared by the CPU step loop and the CUDA kernels.

Each function here is the work of one element of a stage — one particle's neighbour scan, its
loads, its leapfrog step, its removal; one wall's motion and reaction sum; a pair-table or
bond-type row — written once.  The CPU kernels (:mod:`dembpm.engine.kernels`,
:mod:`dembpm.engine.neighbor`) inline them (``inline_kernel``); the CUDA kernels
(:mod:`dembpm.engine.cuda_kernels`) compile the very same source as device functions
(``device_version``).  What differs between the two backends is only how elements are mapped
to threads and how a finding is reported: the CPU sweeps blocks and keeps per-block partial
results, a CUDA thread takes one element and reports through integer atomics.  So CPU and GPU
agree by construction.  The loop order of a step: :meth:`dembpm.engine.simulation.Simulation.run`.

Rules for a body: scalars, array elements and array arguments only (no allocation, no NumPy
calls); every slot, column and code named in :mod:`dembpm.layout`; the physics through the
entry points of :mod:`dembpm.physics`.
"""
import math

from .._jit import inline_kernel, kernel
from ..layout import (CAUSE_NONE, MOTION_FREE, MOTION_REMOVED, MOTION_THROUGH, OVERLAP_STOP, WALL_OK, WALL_STOP,
                      WALL_THROUGH, MOVED_NONFINITE, MOVED_OK, MOVED_OUTSIDE, N_MODEL_COEFFS,
                      N_PAIR_COLUMNS, P_BETA, P_COEF, P_MODEL, P_MU_R, P_MU_S, RB_BREAK_POS, RB_BREAK_STRAIN, RB_FL,
                      RB_TL, RB_TR, RC_C, RC_F, RC_MR, STAGE_BONDS, STAGE_CONTACTS, STAGE_INTEGRATE, TQ_ROLL, TQ_X,
                      T_E, T_EPS_B, T_EPS_BC, T_G, T_LAW, T_SHEAR, T_SIG_MAX, T_SIG_Y, T_SIG_YC, T_TAU_MAX, T_W)
from ..physics.contact import body_torque, contact_force, limited_spin, root
from ..physics.walls import schedule_velocity, wall_gap


# ---------------------------------------------------------------- table rows
@inline_kernel
def pair_row(ptab, a, b):
    """The pair-table row of materials a and b as a tuple in column order (indexable by the
    ``P_*`` names of :mod:`dembpm.layout`): what :func:`~dembpm.physics.contact.contact_force`
    takes."""
    return (ptab[a, b, P_MODEL], ptab[a, b, P_BETA], ptab[a, b, P_MU_S], ptab[a, b, P_MU_R],
            ptab[a, b, P_COEF], ptab[a, b, P_COEF + 1], ptab[a, b, P_COEF + 2], ptab[a, b, P_COEF + 3])


#: pair_row's order is the table's column order: the shared columns, then the model's slots
PAIR_ROW_COLUMNS = (P_MODEL, P_BETA, P_MU_S, P_MU_R) + tuple(P_COEF + k for k in range(N_MODEL_COEFFS))
assert PAIR_ROW_COLUMNS == tuple(range(N_PAIR_COLUMNS))


@inline_kernel
def type_row(btab, ty):
    """The bond-type row of type ``ty`` in column order: what
    :func:`~dembpm.physics.bond.bond_step` takes."""
    return (btab[ty, T_LAW], btab[ty, T_E], btab[ty, T_G], btab[ty, T_SIG_Y], btab[ty, T_SIG_YC],
            btab[ty, T_EPS_B], btab[ty, T_EPS_BC], btab[ty, T_SIG_MAX], btab[ty, T_TAU_MAX], btab[ty, T_W],
            btab[ty, T_SHEAR])


# ---------------------------------------------------------------- neighbour search
@inline_kernel
def cell_index(x, y, z, lo, cell, nc):
    """The linked cell (cx, cy, cz) of a point: grid corner ``lo``, cell edges ``cell``, ``nc``
    cells per axis (points outside are clamped to the border cells)."""
    cx = int(math.floor((x - lo[0]) / cell[0]))
    cy = int(math.floor((y - lo[1]) / cell[1]))
    cz = int(math.floor((z - lo[2]) / cell[2]))
    cx = min(max(cx, 0), nc[0] - 1)
    cy = min(max(cy, 0), nc[1] - 1)
    cz = min(max(cz, 0), nc[2] - 1)
    return cx, cy, cz


@inline_kernel
def cell_around(cx, cy, cz, t, nc):
    """The t-th (0 … 26) of the 27 cells around cell (cx, cy, cz) — offsets ascending in z, y, x —
    as an index (z·ny + y)·nx + x of the grid of ``nc`` cells per axis, or −1 beyond its border."""
    qz = cz + t // 9 - 1
    qy = cy + (t // 3) % 3 - 1
    qx = cx + t % 3 - 1
    if qz < 0 or qz >= nc[2] or qy < 0 or qy >= nc[1] or qx < 0 or qx >= nc[0]:
        return -1
    return (qz * nc[1] + qy) * nc[0] + qx


@inline_kernel
def bonded_active(i, j, adj_off, adj_b, bL, bR, bstate):
    """True if an unbroken bond joins particles i and j."""
    for q in range(adj_off[i], adj_off[i + 1]):
        b = adj_b[q]
        if bstate[b] == CAUSE_NONE and (bL[b] == j or bR[b] == j):
            return True
    return False


@inline_kernel
def scan_particle(i, fill, start, x, rad, cell_start, order, lo, cell, nc, c0, skin, exclude_bonded,
                  adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr, w0, w1,
                  nbr_j, nbr_h, hist_off, hist_j, hist_h):
    """Count (``fill`` False) or write from entry ``start`` (``fill`` True) the half-list entries
    of particle i and return how many: its partners j > i closer than r_i + r_j + skin in the 27
    cells around it (cell c0 + (z·ny + y)·nx + x of the grid ``lo``/``cell``/``nc``), listed in
    ascending j (:func:`put_sorted`) — then its walls w0 … w1-1 closer than the skin.  None for a
    removed particle, none with one, and (``exclude_bonded``) none with a bonded partner.  A written entry takes the tangential history of the same pair from the
    list ``hist_off``/``hist_j``/``hist_h`` (:func:`put_entry`)."""
    if fixed[i] == MOTION_REMOVED:
        return 0
    xi = x[i, 0]
    yi = x[i, 1]
    zi = x[i, 2]
    ri = rad[i]
    cx, cy, cz = cell_index(xi, yi, zi, lo, cell, nc)
    k = start
    for t in range(27):
        c = cell_around(cx, cy, cz, t, nc)
        if c < 0:
            continue
        for q in range(cell_start[c0 + c], cell_start[c0 + c + 1]):
            j = order[q]
            if j <= i or fixed[j] == MOTION_REMOVED:
                continue
            ex = x[j, 0] - xi
            ey = x[j, 1] - yi
            ez = x[j, 2] - zi
            cut = ri + rad[j] + skin
            if ex * ex + ey * ey + ez * ez >= cut * cut:
                continue
            if exclude_bonded and bonded_active(i, j, adj_off, adj_b, bL, bR, bstate):
                continue
            if fill:
                put_sorted(start, k, i, j, nbr_j, nbr_h, hist_off, hist_j, hist_h)
            k += 1
    for w in range(w0, w1):
        gap, nx, ny, nz = wall_gap(wkind[w], wp[w, 0], wp[w, 1], wp[w, 2], wa[w, 0], wa[w, 1], wa[w, 2],
                                   wr[w], xi, yi, zi, ri)
        if gap < skin:
            if fill:
                put_entry(k, i, -1 - w, nbr_j, nbr_h, hist_off, hist_j, hist_h)
            k += 1
    return k - start


@inline_kernel
def put_sorted(start, k, i, j, nbr_j, nbr_h, hist_off, hist_j, hist_h):
    """Partner j of particle i into i's entries ``start`` … ``k`` (k written last so far), kept in
    ascending j: the entries above its place move up by one.  So each particle's pairs are listed
    by partner, whatever the cells' order — the order in which it sums its own contacts
    (:func:`gather_loads`) is the same for any list that holds them, which the CPU batch
    backend's union lists rely on (:mod:`dembpm.engine.lane_kernels`)."""
    p = k
    while p > start and nbr_j[p - 1] > j:
        nbr_j[p] = nbr_j[p - 1]
        nbr_h[p, 0] = nbr_h[p - 1, 0]
        nbr_h[p, 1] = nbr_h[p - 1, 1]
        nbr_h[p, 2] = nbr_h[p - 1, 2]
        p -= 1
    put_entry(p, i, j, nbr_j, nbr_h, hist_off, hist_j, hist_h)


@inline_kernel
def put_entry(k, i, j, nbr_j, nbr_h, hist_off, hist_j, hist_h):
    """Entry k: partner j of particle i, with the history of pair (i, j) found in i's part of
    the history list (zero if none)."""
    nbr_j[k] = j
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    for q in range(hist_off[i], hist_off[i + 1]):
        if hist_j[q] == j:
            h0 = hist_h[q, 0]
            h1 = hist_h[q, 1]
            h2 = hist_h[q, 2]
            break
    nbr_h[k, 0] = h0
    nbr_h[k, 1] = h1
    nbr_h[k, 2] = h2


# ---------------------------------------------------------------- contacts
@inline_kernel
def separation(i, j, x, rad):
    """Pair (i, j): e = x_j − x_i, the radii, and whether the spheres are apart
    (|e|² ≥ (r_i + r_j)²)."""
    ex = x[j, 0] - x[i, 0]
    ey = x[j, 1] - x[i, 1]
    ez = x[j, 2] - x[i, 2]
    ri = rad[i]
    rj = rad[j]
    rs = ri + rj
    return ex, ey, ez, ri, rj, ex * ex + ey * ey + ez * ez >= rs * rs


@inline_kernel
def forget_history(e, nh):
    """Entry e's stored tangential displacement reset (its bodies are apart)."""
    nh[e, 0] = 0.0
    nh[e, 1] = 0.0
    nh[e, 2] = 0.0


@inline_kernel
def sphere_contact(ex, ey, ez, ri, rj, mi, mj, vix, viy, viz, wix, wiy, wiz, vjx, vjy, vjz, wjx, wjy, wjz,
                   hx, hy, hz, row, dt):
    """Two touching spheres, e = x_j − x_i: the pair's geometry — n = e/|e|, overlap
    r_i + r_j − |e|, R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j) — and
    :func:`~dembpm.physics.contact.contact_force` with the pair-table ``row``.  Returns the
    overlap, then contact_force's results less |F_n,el| (nothing reads it): (overlap, Fx, Fy, Fz,
    Cx, Cy, Cz, hx, hy, hz, m_r)."""
    rs = ri + rj
    dd = root(ex * ex + ey * ey + ez * ez)
    inv = 1.0 / dd
    ov = rs - dd
    (Fx, Fy, Fz, Cx, Cy, Cz, nhx, nhy, nhz, fel, mr) = contact_force(
        ex * inv, ey * inv, ez * inv, ov, ri, rj, ri * rj / rs, mi * mj / (mi + mj),
        vix, viy, viz, wix, wiy, wiz, vjx, vjy, vjz, wjx, wjy, wjz, hx, hy, hz, row, dt)
    return ov, Fx, Fy, Fz, Cx, Cy, Cz, nhx, nhy, nhz, mr


@inline_kernel
def particle_wall_gap(i, q, x, rad, wkind, wp, wa, wr):
    """Particle i and wall q: (gap, unit normal from the particle towards the wall)."""
    return wall_gap(wkind[q], wp[q, 0], wp[q, 1], wp[q, 2], wa[q, 0], wa[q, 1], wa[q, 2], wr[q],
                    x[i, 0], x[i, 1], x[i, 2], rad[i])


@inline_kernel
def wall_contact(i, q, nx, ny, nz, gap, v, w, rad, mass, mat, wmat, wv, hx, hy, hz, ptab, dt):
    """Particle i touching wall q (gap < 0, normal n): contact_force with the wall as body 2 — no
    radius, no spin, its velocity, R* = r_i, m* = m_i — and the pair row of their materials."""
    return wall_load(nx, ny, nz, gap, rad[i], mass[i], v[i, 0], v[i, 1], v[i, 2], w[i, 0], w[i, 1], w[i, 2],
                     wv[q, 0], wv[q, 1], wv[q, 2], hx, hy, hz, pair_row(ptab, mat[i], wmat[q]), dt)


@inline_kernel
def wall_load(nx, ny, nz, gap, ri, mi, vix, viy, viz, wix, wiy, wiz, wvx, wvy, wvz, hx, hy, hz, row, dt):
    """A particle (radius ``ri``, mass ``mi``, velocity, spin) touching a wall (gap < 0, normal n,
    velocity ``wv``): contact_force with the wall as body 2 — no radius, no spin, R* = r_i,
    m* = m_i — and the pair-table ``row`` of their materials (scalars: shared by
    :func:`wall_contact` and the CPU batch backend)."""
    return contact_force(nx, ny, nz, -gap, ri, 0.0, ri, mi, vix, viy, viz, wix, wiy, wiz, wvx, wvy, wvz,
                         0.0, 0.0, 0.0, hx, hy, hz, row, dt)


@inline_kernel
def pair_overlap_stops(ov, ri, rj, guard, policy):
    """Whether a pair's overlap ``ov`` [m] stops the run: beyond ``guard`` × the smaller radius
    under the policy ``OVERLAP_STOP``; never under ``OVERLAP_CONTINUE`` (as in MUSEN: the largest
    overlap is in the outputs, and a run that really blows up stops on NaN or energy growth)."""
    return policy == OVERLAP_STOP and ov > guard * min(ri, rj)


@inline_kernel
def wall_overlap(gap, r, guard, policy):
    """What a wall contact's overlap −``gap`` [m] of a particle of radius ``r`` means: ``WALL_OK``
    within ``guard`` × r; beyond it ``WALL_STOP`` (the run stops) under ``OVERLAP_STOP``, or
    ``WALL_THROUGH`` under ``OVERLAP_CONTINUE``: the particle is pushed through the wall and
    removed at the end of the step (theory.md (48c))."""
    if -gap <= guard * r:
        return WALL_OK
    if policy == OVERLAP_STOP:
        return WALL_STOP
    return WALL_THROUGH


@inline_kernel
def mark_through(i, fixed):
    """Particle i is pushed through a wall: a free one is marked for removal at the end of the
    step (``MOTION_THROUGH``; a fixed one is left as it is)."""
    if fixed[i] == MOTION_FREE:
        fixed[i] = MOTION_THROUGH


# ---------------------------------------------------------------- element results
@inline_kernel
def put_contact(e, res, nh, touch, Fx, Fy, Fz, Cx, Cy, Cz, mr, hx, hy, hz):
    """A touching entry's loads to its result slots ``res[e, RC_*]`` (force, n × F_t, μ_r |F_n,el|),
    its new history, touch = 1."""
    res[e, RC_F] = Fx
    res[e, RC_F + 1] = Fy
    res[e, RC_F + 2] = Fz
    res[e, RC_C] = Cx
    res[e, RC_C + 1] = Cy
    res[e, RC_C + 2] = Cz
    res[e, RC_MR] = mr
    nh[e, 0] = hx
    nh[e, 1] = hy
    nh[e, 2] = hz
    touch[e] = 1


@inline_kernel
def put_bond(b, bxi, bMn, bMt, bep, bevents, xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events):
    """A bond's new stored state."""
    bxi[b, 0] = xix
    bxi[b, 1] = xiy
    bxi[b, 2] = xiz
    bMn[b] = Mn
    bMt[b, 0] = Mtx
    bMt[b, 1] = Mty
    bMt[b, 2] = Mtz
    bep[b] = eps_p
    bevents[b] = int(events)


@kernel
def put_bond_loads(b, bres, FLx, FLy, FLz, TLx, TLy, TLz, TRx, TRy, TRz):
    """An active bond's loads on L and R to its result slots ``bres[b, RB_*]``.  (A plain
    compiled function that LLVM inlines, not an IR-inlined one: the CPU's bond block passes
    ``bres`` to it and to :func:`break_record` on two paths that join, and the IR-inlined
    versions left an atomic incref/decref of ``bres`` in the loop, once per bond.)"""
    bres[b, RB_FL] = FLx
    bres[b, RB_FL + 1] = FLy
    bres[b, RB_FL + 2] = FLz
    bres[b, RB_TL] = TLx
    bres[b, RB_TL + 1] = TLy
    bres[b, RB_TL + 2] = TLz
    bres[b, RB_TR] = TRx
    bres[b, RB_TR + 1] = TRy
    bres[b, RB_TR + 2] = TRz


@kernel
def break_record(b, L, R, x, bL0, bres):
    """A bond broken now: its midpoint and strain (start-of-step positions) to its slots."""
    ex = x[L, 0] - x[R, 0]
    ey = x[L, 1] - x[R, 1]
    ez = x[L, 2] - x[R, 2]
    l = math.sqrt(ex * ex + ey * ey + ez * ez)
    bres[b, RB_BREAK_POS] = 0.5 * (x[L, 0] + x[R, 0])
    bres[b, RB_BREAK_POS + 1] = 0.5 * (x[L, 1] + x[R, 1])
    bres[b, RB_BREAK_POS + 2] = 0.5 * (x[L, 2] + x[R, 2])
    bres[b, RB_BREAK_STRAIN] = (l - bL0[b]) / bL0[b]


# ---------------------------------------------------------------- particles
@inline_kernel
def own_load(i, n, mass, fext, gx, gy, gz):
    """Particle i's own load: gravity (m g) plus its external load, if ``fext`` has a row per
    particle (n rows)."""
    mi = mass[i]
    fx = mi * gx
    fy = mi * gy
    fz = mi * gz
    if fext.shape[0] == n:
        fx += fext[i, 0]
        fy += fext[i, 1]
        fz += fext[i, 2]
    return fx, fy, fz


@inline_kernel
def gather_loads(i, fx, fy, fz, stages, nbr_off, nbr_j, res, touch, rev_off, rev, adj_off, adj_b, bL, bstate, bres,
                 rad, w):
    """Particle i's loads from its elements' result slots, added to its own load (fx, fy, fz)
    in one fixed order: the contacts it is the partner of (ascending entry), the contacts it
    owns (summed from zero, then added), its bonds (ascending slot; broken ones skipped).  Of
    the contacts it sums n × F_t and μ_r |F_n,el|; its contact torque then follows from its
    radius and spin, :func:`~dembpm.physics.contact.body_torque` (theory.md (22), (23)).
    ``stages``: the stage mask (contacts, bonds).  Returns (fx, fy, fz, tx, ty, tz, troll)."""
    tx = 0.0
    ty = 0.0
    tz = 0.0
    troll = 0.0
    if (stages & STAGE_CONTACTS) != 0:
        cx = 0.0
        cy = 0.0
        cz = 0.0
        mr = 0.0
        for q in range(max(rev_off[i], 0), rev_off[i + 1]):     # contacts of lower owners
            e = rev[q]
            if e >= 0 and touch[e] != 0:                      # (e >= 0 always: NONNEG, contact_block.py)
                fx -= res[e, RC_F]
                fy -= res[e, RC_F + 1]
                fz -= res[e, RC_F + 2]
                cx += res[e, RC_C]
                cy += res[e, RC_C + 1]
                cz += res[e, RC_C + 2]
                mr += res[e, RC_MR]
        ox = 0.0
        oy = 0.0
        oz = 0.0
        ocx = 0.0
        ocy = 0.0
        ocz = 0.0
        omr = 0.0
        for e in range(max(nbr_off[i], 0), nbr_off[i + 1]):     # own contacts, summed, then added
            if touch[e] != 0:
                ox += res[e, RC_F]
                oy += res[e, RC_F + 1]
                oz += res[e, RC_F + 2]
                ocx += res[e, RC_C]
                ocy += res[e, RC_C + 1]
                ocz += res[e, RC_C + 2]
                omr += res[e, RC_MR]
        fx += ox
        fy += oy
        fz += oz
        tx, ty, tz, troll = body_torque(rad[i], cx + ocx, cy + ocy, cz + ocz, mr + omr, w[i, 0], w[i, 1], w[i, 2])
    if (stages & STAGE_BONDS) != 0:
        for q in range(max(adj_off[i], 0), adj_off[i + 1]):     # bonds, ascending slot
            b = adj_b[q]
            if b < 0 or bstate[b] != CAUSE_NONE:               # (b >= 0 always: NONNEG)
                continue
            if bL[b] == i:
                fx += bres[b, RB_FL]
                fy += bres[b, RB_FL + 1]
                fz += bres[b, RB_FL + 2]
                tx += bres[b, RB_TL]
                ty += bres[b, RB_TL + 1]
                tz += bres[b, RB_TL + 2]
            else:
                fx -= bres[b, RB_FL]
                fy -= bres[b, RB_FL + 1]
                fz -= bres[b, RB_FL + 2]
                tx += bres[b, RB_TR]
                ty += bres[b, RB_TR + 1]
                tz += bres[b, RB_TR + 2]
    return fx, fy, fz, tx, ty, tz, troll


@inline_kernel
def put_loads(i, f, t, fx, fy, fz, tx, ty, tz, troll):
    """Particle i's total force and torque (and its rolling part) to ``f`` and ``t``."""
    f[i, 0] = fx
    f[i, 1] = fy
    f[i, 2] = fz
    t[i, TQ_X] = tx
    t[i, TQ_X + 1] = ty
    t[i, TQ_X + 2] = tz
    t[i, TQ_ROLL] = troll


@inline_kernel
def integrate_particle(i, stages, h, dt, fx, fy, fz, tx, ty, tz, troll, x, v, w, mass, inertia, fixed,
                       rolling_limit, lox, loy, loz, hix, hiy, hiz, xref):
    """Particle i's leapfrog step (theory.md (1)–(4)) with its loads: a free particle's kick by
    ``h`` (dt, or dt/2 on the very first step) — its spin limited so that the rolling torque
    never reverses it (``rolling_limit``, theory.md (22a)) — then every unremoved particle's
    drift by dt; then the checks.  Nothing moves if the stage mask has no integration.

    Returns (check, d²): ``MOVED_OK``, ``MOVED_NONFINITE`` (NaN or Inf in its position or
    velocity) or ``MOVED_OUTSIDE`` (outside the box lo … hi), and its squared displacement since
    the last neighbour-list build (reference positions ``xref``; 0 if it did not move)."""
    if (stages & STAGE_INTEGRATE) == 0 or fixed[i] == MOTION_REMOVED:
        return MOVED_OK, 0.0
    x0, x1, x2, v0, v1, v2, w0, w1, w2 = kick_drift(
        fixed[i] == MOTION_FREE, h, dt, fx, fy, fz, tx, ty, tz, troll, mass[i], inertia[i], rolling_limit,
        x[i, 0], x[i, 1], x[i, 2], v[i, 0], v[i, 1], v[i, 2], w[i, 0], w[i, 1], w[i, 2])
    x[i, 0] = x0
    x[i, 1] = x1
    x[i, 2] = x2
    v[i, 0] = v0
    v[i, 1] = v1
    v[i, 2] = v2
    w[i, 0] = w0
    w[i, 1] = w1
    w[i, 2] = w2
    check = moved_check(x0, x1, x2, v0, v1, v2, w0, w1, w2, lox, loy, loz, hix, hiy, hiz)
    ddx = x0 - xref[i, 0]
    ddy = x1 - xref[i, 1]
    ddz = x2 - xref[i, 2]
    return check, ddx * ddx + ddy * ddy + ddz * ddz


@inline_kernel
def kick_drift(free, h, dt, fx, fy, fz, tx, ty, tz, troll, mass, inertia, rolling_limit, x0, x1, x2, v0, v1, v2,
               w0, w1, w2):
    """One particle's leapfrog step on scalars (theory.md (1)–(4)): a ``free`` particle's kick by
    ``h`` with its loads — its spin limited so that the rolling torque never reverses it
    (``rolling_limit``, theory.md (22a)) — then its drift by dt.  Returns the new
    (x, v, ω) as 9 scalars.  (Shared by :func:`integrate_particle` and the CPU batch backend.)"""
    if free:
        km = h / mass
        ki = h / inertia
        v0 += km * fx
        v1 += km * fy
        v2 += km * fz
        if rolling_limit:
            w0, w1, w2 = limited_spin(w0, w1, w2, ki * tx, ki * ty, ki * tz, ki * troll)
        else:
            w0 += ki * tx
            w1 += ki * ty
            w2 += ki * tz
    x0 += dt * v0
    x1 += dt * v1
    x2 += dt * v2
    return x0, x1, x2, v0, v1, v2, w0, w1, w2


@inline_kernel
def moved_check(x0, x1, x2, v0, v1, v2, w0, w1, w2, lox, loy, loz, hix, hiy, hiz):
    """A particle's state after its step: ``MOVED_NONFINITE`` (NaN or Inf in its position,
    velocity or spin), ``MOVED_OUTSIDE`` (outside the box lo … hi) or ``MOVED_OK``."""
    q = x0 + x1 + x2 + v0 + v1 + v2 + w0 + w1 + w2
    if not math.isfinite(q):
        return MOVED_NONFINITE
    if x0 < lox or x0 > hix or x1 < loy or x1 > hiy or x2 < loz or x2 > hiz:
        return MOVED_OUTSIDE
    return MOVED_OK


@inline_kernel
def remove_particle(i, v, w, f, t, mass, inertia, fixed):
    """Particle i leaves the system: its motion and loads are zeroed and it is marked removed.
    Returns what it carries off: (kinetic energy [J], momentum x, y, z [kg m/s])."""
    ke, px, py, pz = carried_off(mass[i], inertia[i], v[i, 0], v[i, 1], v[i, 2], w[i, 0], w[i, 1], w[i, 2])
    for q in range(3):
        v[i, q] = 0.0
        w[i, q] = 0.0
        f[i, q] = 0.0
        t[i, TQ_X + q] = 0.0
    fixed[i] = MOTION_REMOVED
    return ke, px, py, pz


@inline_kernel
def carried_off(mi, Ii, vx, vy, vz, wx, wy, wz):
    """What a removed particle of mass ``mi`` and inertia ``Ii`` carries off: (kinetic energy [J],
    momentum x, y, z [kg m/s])."""
    ke = 0.5 * mi * (vx * vx + vy * vy + vz * vz) + 0.5 * Ii * (wx * wx + wy * wy + wz * wz)
    return ke, mi * vx, mi * vy, mi * vz


# ---------------------------------------------------------------- walls
@inline_kernel
def set_wall_velocity(k, wv, st, sv, sn, tw):
    """Wall k's velocity at time ``tw`` from its schedule."""
    vx, vy, vz = schedule_velocity(st[k], sv[k], sn[k], tw)
    wv[k, 0] = vx
    wv[k, 1] = vy
    wv[k, 2] = vz


@inline_kernel
def move_wall(k, wp, wref, st, sv, sn, tmid, dt, half2):
    """Wall k moves by dt with its schedule's velocity at ``tmid`` (the step's midpoint).
    Returns True if it is now farther than √half2 (half the skin) from where the neighbour list
    was built."""
    vx, vy, vz = schedule_velocity(st[k], sv[k], sn[k], tmid)
    wp[k, 0] += dt * vx
    wp[k, 1] += dt * vy
    wp[k, 2] += dt * vz
    ddx = wp[k, 0] - wref[k, 0]
    ddy = wp[k, 1] - wref[k, 1]
    ddz = wp[k, 2] - wref[k, 2]
    return ddx * ddx + ddy * ddy + ddz * ddz > half2


@inline_kernel
def sum_wall_blocks(k, kb, c0, c1, wblk, wf_last, wf_sum):
    """Wall k's reaction of this step: the partial sums ``wblk[c, kb]`` of blocks c0 … c1-1, in
    block order, to ``wf_last[k]`` and added to the running sum ``wf_sum[k]``."""
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for c in range(c0, c1):
        sx += wblk[c, kb, 0]
        sy += wblk[c, kb, 1]
        sz += wblk[c, kb, 2]
    wf_last[k, 0] = sx
    wf_last[k, 1] = sy
    wf_last[k, 2] = sz
    wf_sum[k, 0] += sx
    wf_sum[k, 1] += sy
    wf_sum[k, 2] += sz
