"""CUDA kernels of one time step (the CUDA backend; driven by :mod:`dembpm.engine.cuda_backend`).

Imported only when the CUDA backend is chosen (it needs ``numba-cuda``).  The physics are the
very functions the CPU kernels inline: each ``@body`` entry point of :mod:`dembpm.physics`
(``contact_force``, ``bond_step``, ``limited_spin``, ``wall_gap``, ``schedule_velocity``) is
compiled here once more as a CUDA device function from its Python source (``fn.py_func``),
with the ``@helper`` sub-models it calls compiled the same way (:func:`device_version`).  So no
law is written twice.  Nor is the loop code around the laws: each stage's work on one element
(a particle's neighbour scan, loads, leapfrog step and checks, removal; a wall's motion and
reaction sum; the table rows) is a function of :mod:`dembpm.engine.bodies` that the CPU loop
inlines and these kernels call as its device version.  What is written here is only the
mapping of elements to threads and the reporting through integer atomics.

Deterministic accumulation without float atomics, in two passes:

* one thread per element computes it and writes its result to the element's own slots
  (a neighbour entry: ``res[e, RC_*]``; a bond: ``bres[b, RB_*]``);
* one thread per particle then gathers, in a fixed order, what its elements give it: the
  entries it is the partner of (``rev``, ascending entry index), the entries it owns (in entry
  order, summed from zero and added at once), its bonds (``badj``, ascending bond slot) — and
  integrates.  The gather is the CPU kernels' own :func:`dembpm.engine.bodies.gather_loads`
  compiled for the device, and the CPU's sweep computes the same elements into the same
  slots: the two sum identically whatever the block and thread counts.

Integer atomics only count (cell and partner counts) and take slots, whose order is then fixed
by sorting each short list; the smallest error key is found with an integer ``atomic.min``.
Per-block wall reactions are summed particle by particle in slot order, as the CPU does.
"""
import math
import types

from numba import cuda

from .. import _jit
from ..layout import (CAUSE_LEFT_DOMAIN, CAUSE_NONE, ERRKEY_SHIFT, ERR_DOMAIN, ERR_NAN, ERR_OVERLAP, FP_DT, FP_GX,
                      FP_GY, FP_GZ, CTL_BROKE, CTL_CODE, CTL_DONE, CTL_ERRKEY, CTL_HALT, CTL_LEAVING, CTL_REBUILD,
                      IP_BONDED_CONTACTS, IP_FIRST, IP_NREBUILD, IP_REBUILD, IP_REMOVE_ESCAPED, IP_ROLLING_LIMIT,
                      MF_CELL, MF_GUARD, MF_HI, MF_LO, MF_REMOVED_KE, MF_REMOVED_P, MF_SKIN, MI_BLOCK0, MI_CELL0,
                      MI_NBLOCK, MI_NCELL, MI_NREMOVED, MI_NTHROUGH, MI_NWALL, MI_OVERLAP_POLICY, MI_P0, MI_PBLOCK,
                      MI_SEED, MI_WALL0, MOTION_LEAVING, MOTION_REMOVED, MOTION_THROUGH, MOVED_NONFINITE,
                      MOVED_OUTSIDE, NO_ERROR_KEY, NO_PARTNER, RC_F, STAGE_CONTACTS, ST_OK, ST_UNSTABLE, S_CAUSE,
                      S_CODE, S_I, S_J, S_NREMOVED, S_NTHROUGH, S_STEP, WALL_STOP, WALL_THROUGH)
from ..physics.bond import bond_step
from . import bodies


def device_version(fn, _made={}):
    """``fn``'s Python source compiled as a CUDA device function, every ``@helper`` it calls
    replaced by the helper's own device version (recursively): the same code, with no
    ``register_jitable`` inlining, which numba-cuda cannot compile for a real GPU."""
    py = getattr(fn, "py_func", fn)
    if py not in _made:
        _jit.mark_device_built()             # the contact-model registry is fixed from now on
        env = dict(py.__globals__)
        for name in py.__code__.co_names:
            obj = env.get(name)
            if getattr(obj, "dembpm_helper", False) or _is_ours(obj):
                env[name] = device_version(obj)
        _made[py] = cuda.jit(device=True)(types.FunctionType(py.__code__, env, py.__name__, py.__defaults__,
                                                             py.__closure__))
    return _made[py]


def _is_ours(obj) -> bool:
    """A compiled CPU function of dembpm (an ``@body``, ``inline_kernel`` or ``kernel``): a body
    calling it gets its device version instead."""
    py = getattr(obj, "py_func", None)
    return py is not None and getattr(py, "__module__", "").startswith("dembpm.")


# the shared physics and the shared loop bodies (engine.bodies), compiled for the device from their Python source
d_bond_step = device_version(bond_step)
d_pair_row = device_version(bodies.pair_row)
d_type_row = device_version(bodies.type_row)
d_cell_index = device_version(bodies.cell_index)
d_separation = device_version(bodies.separation)
d_forget_history = device_version(bodies.forget_history)
d_sphere_contact = device_version(bodies.sphere_contact)
d_particle_wall_gap = device_version(bodies.particle_wall_gap)
d_pair_overlap_stops = device_version(bodies.pair_overlap_stops)
d_wall_overlap = device_version(bodies.wall_overlap)
d_mark_through = device_version(bodies.mark_through)
d_wall_contact = device_version(bodies.wall_contact)
d_scan_particle = device_version(bodies.scan_particle)
d_own_load = device_version(bodies.own_load)
d_gather_loads = device_version(bodies.gather_loads)
d_put_loads = device_version(bodies.put_loads)
d_integrate_particle = device_version(bodies.integrate_particle)
d_remove_particle = device_version(bodies.remove_particle)
d_break_record = device_version(bodies.break_record)
d_put_contact = device_version(bodies.put_contact)
d_put_bond = device_version(bodies.put_bond)
d_put_bond_loads = device_version(bodies.put_bond_loads)
d_set_wall_velocity = device_version(bodies.set_wall_velocity)
d_move_wall = device_version(bodies.move_wall)
d_sum_wall_blocks = device_version(bodies.sum_wall_blocks)


THREADS = 128      # threads per block of every element-parallel launch


def grid(n: int) -> tuple:
    """Launch configuration covering n threads (blocks of THREADS; one block of n for fewer —
    no idle threads, which Numba's CUDA simulator would run as Python threads all the same)."""
    t = max(1, min(THREADS, n))
    return (max(1, (n + t - 1) // t), t)


# ---------------------------------------------------------------- generic
@cuda.jit
def k_fill(a, val):
    k = cuda.grid(1)
    if k < a.shape[0]:
        a[k] = val


@cuda.jit
def k_scan_parts(src, n, seg, part):
    """Part sums of consecutive segments of ``seg`` values (exclusive scan, pass 1)."""
    g = cuda.grid(1)
    if g < part.shape[0]:
        s = 0
        for k in range(g * seg, min(n, (g + 1) * seg)):
            s += src[k]
        part[g] = s


@cuda.jit
def k_scan_top(part):
    """Exclusive prefix of the part sums (pass 2, one thread)."""
    if cuda.grid(1) == 0:
        s = 0
        for g in range(part.shape[0]):
            c = part[g]
            part[g] = s
            s += c


@cuda.jit
def k_scan_out(src, n, seg, part, out):
    """out[0] = 0, out[k + 1] = src[0] + … + src[k] (pass 3)."""
    g = cuda.grid(1)
    if g < part.shape[0]:
        s = part[g]
        if g == 0:
            out[0] = 0
        for k in range(g * seg, min(n, (g + 1) * seg)):
            s += src[k]
            out[k + 1] = s


@cuda.jit(device=True)
def sort_segment(a, lo, hi):
    """Insertion sort of a[lo:hi] ascending (short lists: a cell, a particle's partners)."""
    for p in range(lo + 1, hi):
        key = a[p]
        q = p - 1
        while q >= lo and a[q] > key:
            a[q + 1] = a[q]
            q -= 1
        a[q + 1] = key


# ---------------------------------------------------------------- neighbour list
@cuda.jit(device=True)
def cell_of_particle(x, i, m, mfp, mip):
    """Merged cell index of particle i of member m (each member has its own cell grid)."""
    nc = mip[m, MI_NCELL:MI_NCELL + 3]
    cx, cy, cz = d_cell_index(x[i, 0], x[i, 1], x[i, 2], mfp[m, MF_LO:MF_LO + 3], mfp[m, MF_CELL:MF_CELL + 3], nc)
    return mip[m, MI_CELL0] + (cz * nc[1] + cy) * nc[0] + cx


@cuda.jit(device=True)
def block_of(i, m, mip):
    """Merged particle-block index of particle i of member m (the CPU's blocks of that member)."""
    return mip[m, MI_BLOCK0] + (i - mip[m, MI_P0]) // mip[m, MI_PBLOCK]


@cuda.jit
def k_cells(x, psys, mfp, mip, cell_of, cell_cnt):
    """Cell of each particle and the particles per cell (counting sort, pass 1)."""
    i = cuda.grid(1)
    if i < x.shape[0]:
        c = cell_of_particle(x, i, psys[i], mfp, mip)
        cell_of[i] = c
        cuda.atomic.add(cell_cnt, c, 1)


@cuda.jit
def k_cell_place(cell_of, cell_start, cell_fill, order):
    i = cuda.grid(1)
    if i < cell_of.shape[0]:
        c = cell_of[i]
        order[cell_start[c] + cuda.atomic.add(cell_fill, c, 1)] = i


@cuda.jit
def k_cell_sort(cell_start, order):
    """Particles of each cell ascending: the CPU's stable counting sort, whatever the slot order."""
    c = cuda.grid(1)
    if c < cell_start.shape[0] - 1:
        sort_segment(order, cell_start[c], cell_start[c + 1])


@cuda.jit(device=True)
def scan_member_particle(i, fill, start, x, rad, fixed, psys, mfp, mip, cell_start, order, ip, adj_off, adj_b, bL,
                         bR, bstate, wkind, wp, wa, wr, old_off, old_j, old_h, nj, nh):
    """The shared :func:`~dembpm.engine.bodies.scan_particle` of particle i in its member's cell
    grid and with its member's walls (members never meet: each has its own cells), the
    histories taken from the old list."""
    m = psys[i]
    return d_scan_particle(i, fill, start, x, rad, cell_start, order, mfp[m, MF_LO:MF_LO + 3],
                           mfp[m, MF_CELL:MF_CELL + 3], mip[m, MI_NCELL:MI_NCELL + 3], mip[m, MI_CELL0],
                           mfp[m, MF_SKIN], ip[IP_BONDED_CONTACTS] == 0, adj_off, adj_b, bL, bR, bstate, fixed,
                           wkind, wp, wa, wr, mip[m, MI_WALL0], mip[m, MI_WALL0] + mip[m, MI_NWALL], nj, nh,
                           old_off, old_j, old_h)


@cuda.jit
def k_count(x, rad, fixed, psys, mfp, mip, cell_start, order, ip, adj_off, adj_b, bL, bR, bstate, wkind, wp, wa, wr,
            old_off, old_j, old_h, cnt):
    i = cuda.grid(1)
    if i < x.shape[0]:
        cnt[i] = scan_member_particle(i, False, 0, x, rad, fixed, psys, mfp, mip, cell_start, order, ip, adj_off,
                                      adj_b, bL, bR, bstate, wkind, wp, wa, wr, old_off, old_j, old_h, old_j, old_h)


@cuda.jit
def k_fill_list(x, rad, fixed, psys, mfp, mip, cell_start, order, ip, adj_off, adj_b, bL, bR, bstate, wkind, wp,
                wa, wr, old_off, old_j, old_h, noff, nj, nh, xref):
    """The new list's entries (then :func:`k_owner` writes each entry's owner)."""
    i = cuda.grid(1)
    if i < x.shape[0]:
        scan_member_particle(i, True, noff[i], x, rad, fixed, psys, mfp, mip, cell_start, order, ip, adj_off,
                             adj_b, bL, bR, bstate, wkind, wp, wa, wr, old_off, old_j, old_h, nj, nh)
        xref[i, 0] = x[i, 0]
        xref[i, 1] = x[i, 1]
        xref[i, 2] = x[i, 2]


@cuda.jit
def k_rebuilt(ip, wp, wref):
    if cuda.grid(1) == 0:
        for w in range(wp.shape[0]):
            wref[w, 0] = wp[w, 0]
            wref[w, 1] = wp[w, 1]
            wref[w, 2] = wp[w, 2]
        ip[IP_REBUILD] = 0
        ip[IP_NREBUILD] += 1


@cuda.jit
def k_owner(noff, ni):
    """Owner of each entry (of a list just built, or one that came from the host)."""
    i = cuda.grid(1)
    if i < noff.shape[0] - 1:
        for e in range(noff[i], noff[i + 1]):
            ni[e] = i


@cuda.jit
def k_rev_count(nj, total, rcnt):
    e = cuda.grid(1)
    if e < total:
        j = nj[e]
        if j >= 0:
            cuda.atomic.add(rcnt, j, 1)


@cuda.jit
def k_rev_place(nj, total, roff, rfill, rev):
    e = cuda.grid(1)
    if e < total:
        j = nj[e]
        if j >= 0:
            rev[roff[j] + cuda.atomic.add(rfill, j, 1)] = e


@cuda.jit
def k_rev_sort(roff, rev):
    i = cuda.grid(1)
    if i < roff.shape[0] - 1:
        sort_segment(rev, roff[i], roff[i + 1])


# ---------------------------------------------------------------- one step
@cuda.jit
def k_wall_velocity(step, dt, st, sv, sn, wv):
    """Wall velocities at the start of ``step``: consistent with the half-step particle velocities."""
    if cuda.grid(1) == 0:
        time = step * dt
        tw = max(time - 0.5 * dt, 0.0)
        for k in range(wv.shape[0]):
            d_set_wall_velocity(k, wv, st, sv, sn, tw)


@cuda.jit
def k_contacts(total, ni, nj, nh, x, v, w, rad, mass, mat, fixed, psys, mfp, mip, ptab, wkind, wp, wa, wr, wmat, wv,
               fp, res, touch, ctl):
    """One thread per neighbour entry: the contact through the shared
    :func:`~dembpm.physics.contact.contact_force`, its loads to the entry's slots, its history
    in place (an entry apart: history reset); an overlap beyond the guard under its member's
    policy (an error, or a particle pushed through a wall: marked for removal — threads of the
    particle's wall entries write the same mark)."""
    e = cuda.grid(1)
    if e >= total or ctl[CTL_HALT] != 0:
        return
    dt = fp[FP_DT]
    i = ni[e]
    j = nj[e]
    m = psys[i]
    guard = mfp[m, MF_GUARD]
    policy = mip[m, MI_OVERLAP_POLICY]
    if j >= 0:
        ex, ey, ez, ri, rj, apart = d_separation(i, j, x, rad)
        if apart:
            d_forget_history(e, nh)
            touch[e] = 0
            return
        (ov, Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, mr) = d_sphere_contact(
            ex, ey, ez, ri, rj, mass[i], mass[j], v[i, 0], v[i, 1], v[i, 2], w[i, 0], w[i, 1], w[i, 2],
            v[j, 0], v[j, 1], v[j, 2], w[j, 0], w[j, 1], w[j, 2], nh[e, 0], nh[e, 1], nh[e, 2],
            d_pair_row(ptab, mat[i], mat[j]), dt)
        if d_pair_overlap_stops(ov, ri, rj, guard, policy):
            cuda.atomic.min(ctl, CTL_ERRKEY, (block_of(int(i), m, mip) * 2 + 1) * ERRKEY_SHIFT + e)
    else:
        q = -1 - j
        gap, nx, ny, nz = d_particle_wall_gap(i, q, x, rad, wkind, wp, wa, wr)
        if gap >= 0.0:
            d_forget_history(e, nh)
            touch[e] = 0
            return
        (Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, fel, mr) = d_wall_contact(
            i, q, nx, ny, nz, gap, v, w, rad, mass, mat, wmat, wv, nh[e, 0], nh[e, 1], nh[e, 2], ptab, dt)
        verdict = d_wall_overlap(gap, rad[i], guard, policy)
        if verdict == WALL_STOP:
            cuda.atomic.min(ctl, CTL_ERRKEY, (block_of(int(i), m, mip) * 2 + 1) * ERRKEY_SHIFT + e)
        elif verdict == WALL_THROUGH:
            d_mark_through(i, fixed)
            ctl[CTL_LEAVING] = 1
    d_put_contact(e, res, nh, touch, Fx, Fy, Fz, Cx, Cy, Cz, mr, hx, hy, hz)


@cuda.jit
def k_bonds(step, x, v, w, fixed, bL, bR, btype, bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak, bevents, bid,
            bsys, mip, btab, dt, bres, ctl):
    """One thread per bond: kinematics, law and breakage through the shared
    :func:`~dembpm.physics.bond.bond_step`; loads to the bond's slots; a break recorded with the
    midpoint and strain the CPU's log takes."""
    b = cuda.grid(1)
    if b >= bL.shape[0] or bstate[b] != CAUSE_NONE or ctl[CTL_HALT] != 0:
        return
    L = bL[b]
    R = bR[b]
    if fixed[L] == MOTION_REMOVED or fixed[R] == MOTION_REMOVED:
        bstate[b] = CAUSE_LEFT_DOMAIN
        bbreak[b] = step
        d_break_record(b, L, R, x, bL0, bres)
        ctl[CTL_BROKE] = 1
        return
    ty = btype[b]
    (cause, eps, FLx, FLy, FLz, TLx, TLy, TLz, TRx, TRy, TRz,
     xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events) = d_bond_step(
        x[L, 0] - x[R, 0], x[L, 1] - x[R, 1], x[L, 2] - x[R, 2],
        v[L, 0], v[L, 1], v[L, 2], v[R, 0], v[R, 1], v[R, 2],
        w[L, 0], w[L, 1], w[L, 2], w[R, 0], w[R, 1], w[R, 2],
        dt, bd[b], bL0[b],
        d_type_row(btab, ty),
        (bxi[b, 0], bxi[b, 1], bxi[b, 2], bMn[b], bMt[b, 0], bMt[b, 1], bMt[b, 2],
         bep[b], float(bevents[b])), mip[bsys[b], MI_SEED], bid[b], True)
    d_put_bond(b, bxi, bMn, bMt, bep, bevents, xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events)
    if cause != CAUSE_NONE:
        bstate[b] = int(cause)
        bbreak[b] = step
        d_break_record(b, L, R, x, bL0, bres)
        ctl[CTL_BROKE] = 1
        return
    d_put_bond_loads(b, bres, FLx, FLy, FLz, TLx, TLy, TLz, TRx, TRy, TRz)


@cuda.jit
def k_particles(stages, x, v, w, f, t, rad, mass, inertia, fixed, fext, nbr_off, nj, res, touch, roff, rev,
                badj_off, badj, bL, bstate, bres, pwf, xref, psys, mfp, mip, fp, ip, ctl):
    """One thread per particle: gather its loads (gravity and external load; the contacts it is
    the partner of; those it owns; its bonds), then the leapfrog kick and drift (a half kick on
    the very first step) and the checks: NaN, domain (removal or error), Verlet displacement.
    ``stages``: the stage mask (contacts, bonds, integration).  Its wall reactions go to
    ``pwf[i, k]`` (k: the wall's index among its member's) for the per-block sums."""
    i = cuda.grid(1)
    n = x.shape[0]
    if i >= n or ctl[CTL_HALT] != 0:
        return
    m = psys[i]
    w0 = mip[m, MI_WALL0]
    fx, fy, fz = d_own_load(i, n, mass, fext, fp[FP_GX], fp[FP_GY], fp[FP_GZ])
    for k in range(pwf.shape[1]):
        pwf[i, k, 0] = 0.0
        pwf[i, k, 1] = 0.0
        pwf[i, k, 2] = 0.0
    if stages & STAGE_CONTACTS:
        for e in range(nbr_off[i], nbr_off[i + 1]):         # wall reactions, for the per-block sums
            j = nj[e]
            if j < 0 and touch[e] != 0:
                pwf[i, -1 - j - w0, 0] = -res[e, RC_F]
                pwf[i, -1 - j - w0, 1] = -res[e, RC_F + 1]
                pwf[i, -1 - j - w0, 2] = -res[e, RC_F + 2]
    fx, fy, fz, tx, ty, tz, troll = d_gather_loads(i, fx, fy, fz, stages, nbr_off, nj, res, touch, roff, rev,
                                                   badj_off, badj, bL, bstate, bres, rad, w)
    d_put_loads(i, f, t, fx, fy, fz, tx, ty, tz, troll)
    dt = fp[FP_DT]
    h = 0.5 * dt if ip[IP_FIRST] != 0 else dt
    check, d2 = d_integrate_particle(i, stages, h, dt, fx, fy, fz, tx, ty, tz, troll, x, v, w, mass, inertia, fixed,
                                     ip[IP_ROLLING_LIMIT] != 0, mfp[m, MF_LO], mfp[m, MF_LO + 1], mfp[m, MF_LO + 2],
                                     mfp[m, MF_HI], mfp[m, MF_HI + 1], mfp[m, MF_HI + 2], xref)
    if check == MOVED_NONFINITE:
        cuda.atomic.min(ctl, CTL_ERRKEY, (block_of(i, m, mip) * 2) * ERRKEY_SHIFT + i)
    elif fixed[i] == MOTION_THROUGH:                  # pushed through a wall (k_contacts): removed in k_finish
        pass
    elif check == MOVED_OUTSIDE:
        if ip[IP_REMOVE_ESCAPED] != 0:
            fixed[i] = MOTION_LEAVING
            ctl[CTL_LEAVING] = 1
        else:
            cuda.atomic.min(ctl, CTL_ERRKEY, (block_of(i, m, mip) * 2) * ERRKEY_SHIFT + i)
    skin = mfp[m, MF_SKIN]
    if d2 > 0.25 * skin * skin:
        ip[IP_REBUILD] = 1


@cuda.jit
def k_wall_blocks(pwf, blk_start, blk_member, mip, wblk, ctl):
    """Reaction on each of its member's walls from each particle block: the block's particles'
    terms in slot order."""
    g = cuda.grid(1)
    nw = pwf.shape[1]
    if g >= wblk.shape[0] * nw or ctl[CTL_HALT] != 0:
        return
    c = g // nw
    k = g - c * nw
    if k >= mip[blk_member[c], MI_NWALL]:
        return
    sx = 0.0
    sy = 0.0
    sz = 0.0
    for i in range(blk_start[c], blk_start[c + 1]):
        sx += pwf[i, k, 0]
        sy += pwf[i, k, 1]
        sz += pwf[i, k, 2]
    wblk[c, k, 0] = sx
    wblk[c, k, 1] = sy
    wblk[c, k, 2] = sz


@cuda.jit
def k_finish(step, x, v, w, f, t, mass, inertia, fixed, psys, mfp, mip, ni, nj, wblk, wsys, st, sv, sn, wp, wref, wv,
             wf_last, wf_sum, fp, ip, status, ctl):
    """The serial end of a step (one thread): wall reactions summed over blocks in block order,
    walls moved, particles that left the domain removed (slot order), rebuild flag, the first
    error decoded into the status; then the next step's wall velocities and the flags reset; a
    rebuild due or an error halts the steps launched after this one (``CTL_HALT``)."""
    if cuda.grid(1) != 0 or ctl[CTL_HALT] != 0:
        return
    dt = fp[FP_DT]
    time = step * dt
    nw = wp.shape[0]
    for k in range(nw):
        m = wsys[k]
        d_sum_wall_blocks(k, k - mip[m, MI_WALL0], mip[m, MI_BLOCK0], mip[m, MI_BLOCK0] + mip[m, MI_NBLOCK], wblk,
                          wf_last, wf_sum)
    if ctl[CTL_BROKE] != 0 and ip[IP_BONDED_CONTACTS] == 0:
        ip[IP_REBUILD] = 1                      # the freed pair must enter the contact list
    ip[IP_FIRST] = 0
    for k in range(nw):
        skin = mfp[wsys[k], MF_SKIN]
        if d_move_wall(k, wp, wref, st, sv, sn, time + 0.5 * dt, dt, 0.25 * skin * skin):
            ip[IP_REBUILD] = 1
    if ctl[CTL_LEAVING] != 0:
        for i in range(x.shape[0]):
            if fixed[i] != MOTION_LEAVING and fixed[i] != MOTION_THROUGH:
                continue
            m = psys[i]
            if fixed[i] == MOTION_THROUGH:
                mip[m, MI_NTHROUGH] += 1
                status[S_NTHROUGH] += 1
            ke, px, py, pz = d_remove_particle(i, v, w, f, t, mass, inertia, fixed)
            mfp[m, MF_REMOVED_KE] += ke
            mfp[m, MF_REMOVED_P] += px
            mfp[m, MF_REMOVED_P + 1] += py
            mfp[m, MF_REMOVED_P + 2] += pz
            mip[m, MI_NREMOVED] += 1
            status[S_NREMOVED] += 1
        ip[IP_REBUILD] = 1
    key = ctl[CTL_ERRKEY]
    if key != NO_ERROR_KEY:
        idx = key % ERRKEY_SHIFT
        if (key // ERRKEY_SHIFT) % 2 == 1:
            status[S_CAUSE] = ERR_OVERLAP
            status[S_I] = ni[idx]
            status[S_J] = nj[idx]
        else:
            q = x[idx, 0] + x[idx, 1] + x[idx, 2] + v[idx, 0] + v[idx, 1] + v[idx, 2] + w[idx, 0] + w[idx, 1] \
                + w[idx, 2]
            status[S_CAUSE] = ERR_DOMAIN if math.isfinite(q) else ERR_NAN
            status[S_I] = idx
            status[S_J] = NO_PARTNER
        status[S_CODE] = ST_UNSTABLE
        status[S_STEP] = step
    ctl[CTL_DONE] += 1
    tw = max((step + 1) * dt - 0.5 * dt, 0.0)
    for k in range(nw):
        d_set_wall_velocity(k, wv, st, sv, sn, tw)
    ctl[CTL_ERRKEY] = NO_ERROR_KEY
    ctl[CTL_LEAVING] = 0
    ctl[CTL_BROKE] = 0
    ctl[CTL_REBUILD] = ip[IP_REBUILD]
    ctl[CTL_CODE] = status[S_CODE]
    if ip[IP_REBUILD] != 0 or status[S_CODE] != ST_OK:
        ctl[CTL_HALT] = 1                         # the host acts before the next step
