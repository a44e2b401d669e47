"""The CPU batch backend's compiled step loop: M members of one granule — the same spheres, bonds
and walls, each with its own materials, bond parameters, seed and wall motion — advanced together,
with the member index innermost in every array (``x[particle, component, member]``).

One element — a neighbour entry, a bond, a particle — is computed in every member at once, in
``LANE_WIDTH`` lanes.  A pair or a bond is copied, all its member lanes together, into the lone
engine's scratch rows (:mod:`dembpm.engine.contact_block`, :mod:`dembpm.engine.bond_block`):
each row of one element is the M values of one component, side by side in the member-innermost
arrays, copied by :func:`copy_lanes` (one ``llvm.memcpy`` of a constant size, which LLVM knows
does not overlap; an element loop between two arrays that it cannot prove apart stays scalar).
The lone engine's own vector loop computes the lanes; the results are selected across the lanes
by bit masks (vectorised, where a floating-point select is not) and copied back the same way.
Walls and particles run lane by lane.  Each lane runs the physics of the lone engine — the
same entry points of :mod:`dembpm.physics` through the same scalar bodies of
:mod:`dembpm.engine.bodies` (``sphere_contact``, ``wall_load``, ``bond_step``, ``body_torque``,
``kick_drift``, ``moved_check``, ``carried_off``), with per-lane IEEE arithmetic — so no
physics is written here, only the mapping of elements and members to loops.  What a batch is
worth against its members one by one: benchmarks/bench_batch.py, docs/performance.md.

Lane masking.  Every lane computes; what a lane keeps is selected afterwards.  A neighbour entry
is *eligible* in member m (``elig[e, m]``) unless the member is inactive, one of its particles is
removed there, or (contacts between bonded spheres off) a bond of that member joins the pair; an
eligible entry whose spheres touch writes its loads and history, any other writes zeros (history
forgotten, as the lone engine does on separation).  A bond lane computes only where the bond is
active in that member; a broken or inactive lane keeps its state and loads nothing.  A particle
lane of an inactive member (finished, or unstable) does not move.

The neighbour list is the union of the members' half lists: pair (i, j > i) is listed if it is
within r_i + r_j + skin in any active member (each member's own linked cells), each owner's pairs
in ascending j, then its walls.  So each member's list is complete for its own positions; the list
is rebuilt when any member needs it (a particle or wall of one moved more than skin/2, a bond
broke while bonded contacts are off, a particle was removed).  The union grows as the members'
states drift apart (:meth:`dembpm.engine.cpu_batch.Lanes.union_ratio` measures it).

Bitwise equal to the lone run.  Each lane computes its element with the lone engine's
arithmetic, and a particle sums its loads in the lone engine's order
(:func:`~dembpm.engine.bodies.gather_loads`): the entries it is the partner of (ascending
owner), its own entries summed from zero then added — both lists hold each owner's pairs in
ascending partner order (:func:`~dembpm.engine.bodies.put_sorted`), so a pair that one list has
and the other lacks is one that is apart, which adds an exact zero here and nothing there — its
bonds by ascending slot (a broken one adds a zero); the walls' reactions are summed per particle
block, then in block order.  So every member's state, log and outputs are bit for bit those of
its lone run, after breakage too, whatever M and the other members (tests/engine/test_cpu_batch.py);
only the rebuild count differs (the union is rebuilt when any member needs it).  The loop is
serial: one batch per core.

The loop order of one step is :meth:`dembpm.engine.simulation.Simulation.run`'s, stage by stage
over the whole system instead of particle block by particle block (no element reads a particle
that an earlier stage of the same step moved): 1 rebuild (:func:`lane_rebuild`), 2 wall
velocities, 3 contacts (:func:`lane_contacts`), bonds (:func:`lane_bonds`), particles
(:func:`lane_particles`), 4 (breaks are recorded in the bonds' result slots, the log is made on
the host), 5 wall reactions, 6 walls move, 7 removals, 8 checks — in :func:`lane_steps`.
"""
import math
from collections import namedtuple

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic

from .._jit import inline_kernel, kernel
from ..layout import (ACC_C, ACC_F, ACC_MR, ACC_OC, ACC_OF, ACC_OMR, ACC_ROLL, ACC_T, CAUSE_DRAW_DUE, CAUSE_LEFT_DOMAIN,
                      CAUSE_NONE, E_CODE, E_ENTRY, E_I, E_J, E_LEFT, ERR_DOMAIN, ERR_NAN, ERR_NONE, ERR_OVERLAP, FP_DT,
                      FP_GUARD, FP_GX, FP_HI, FP_LO, FP_REMOVED_KE, FP_REMOVED_P, FP_SKIN, FP_CELL, IP_BONDED_CONTACTS,
                      IP_NCELL, IP_NREBUILD, IP_OVERLAP_POLICY, IP_PBLOCK, IP_REBUILD, IP_REMOVE_ESCAPED, IP_ROLLING_LIMIT,
                      LI_ACTIVE, LI_FIRST, LI_NREBUILD, LI_SEED, LI_STEP, MICRO_CRACKING, MOTION_FREE,
                      MOTION_LEAVING, MOTION_REMOVED, MOTION_THROUGH, MOVED_NONFINITE, MOVED_OUTSIDE, N_ACC,
                      NO_PARTNER, N_RB, N_RC, RB_BREAK_POS, RB_BREAK_STRAIN, RB_FL, RB_TL, RB_TR, RC_C, RC_F, RC_MR, S_CAUSE,
                      S_CODE, S_I, S_J, S_NREMOVED, S_NTHROUGH, S_STEP, ST_LIVE_OVERFLOW, ST_NBR_OVERFLOW, ST_OK,
                      ST_UNSTABLE, TQ_ROLL, TQ_X, WALL_STOP, WALL_THROUGH)
from ..physics.contact import body_torque
from ..physics.walls import schedule_velocity, wall_gap
from .bodies import bonded_active, carried_off, cell_around, cell_index, kick_drift, moved_check, pair_overlap_stops, wall_load, wall_overlap
from .contact_block import (C_E, C_H, C_MI, C_MJ, C_NROWS, C_RI, C_RJ, C_ROW, C_VI, C_VJ, C_WI, C_WJ,
                            N_PAIR_ROW, R_C, R_F, R_H, R_MR, R_NROWS, R_OV, lane_pair_row, pair_contacts)
from .bond_block import (G_B, G_D, G_EP, G_EV, G_L0, G_MN, G_MT, G_NROWS, G_ROW, G_VL, G_VR, G_WL, G_WR, G_XI,
                         N_TYPE_ROW, O_CAUSE, O_EP, O_EV, O_FL, O_MN, O_MT, O_NROWS, O_TL, O_TR, O_XI, bond_lane,
                         lane_row)
from .neighbor import partners

#: the lanes' arrays, by name (engine/cpu_batch.py builds them from the members' simulations)
LaneParticles = namedtuple("LaneParticles", "x v w f t rad mass inertia mat fixed xref")
LaneContacts = namedtuple("LaneContacts", "nbr_off nbr_j nbr_h res touch elig rev_off rev live_off live_j live_h "
                                          "cnt mark cell_start order adj_off adj_b")
LaneBonds = namedtuple("LaneBonds", "bL bR btype bd bL0 bid bxi bMn bMt bep bstate bbreak bevents bres")
LaneWalls = namedtuple("LaneWalls", "wkind wa wr wmat wp wref wv st sv sn wf_acc wf_last wf_sum")
LaneTables = namedtuple("LaneTables", "ptab btab cracking")
LaneMembers = namedtuple("LaneMembers", "li lf status err dmax")


# ---------------------------------------------------------------- 1. the union neighbour list
@kernel
def scan_union(i, fill, start, stamp, x, rad, fixed, mark, cell_start, order, lo, cell, nc, skin, wkind, wp, wa,
               wr, active, nbr_j):
    """Count (``fill`` False) or write from entry ``start`` the union entries of particle i:
    partners j > i within r_i + r_j + skin in the 27 cells around i in any active member (each
    member's own cells; ``mark[j] == stamp``: already taken), sorted by j; then its walls within
    the skin in any active member.  Returns how many."""
    M = LANE_WIDTH
    k = start
    ri = rad[i]
    for m in range(M):
        if active[m] == 0 or fixed[i, m] == MOTION_REMOVED:
            continue
        xi = x[i, 0, m]
        yi = x[i, 1, m]
        zi = x[i, 2, m]
        cx, cy, cz = cell_index(xi, yi, zi, lo, cell, nc)
        for u in range(27):
            c = cell_around(cx, cy, cz, u, nc)
            if c < 0:
                continue
            for q in range(cell_start[m, c], cell_start[m, c + 1]):
                j = order[m, q]
                if j <= i or mark[j] == stamp or fixed[j, m] == MOTION_REMOVED:
                    continue
                ex = x[j, 0, m] - xi
                ey = x[j, 1, m] - yi
                ez = x[j, 2, m] - zi
                cut = ri + rad[j] + skin
                if ex * ex + ey * ey + ez * ez >= cut * cut:
                    continue
                mark[j] = stamp
                if fill:                           # insertion into the sorted run
                    p = k
                    while p > start and nbr_j[p - 1] > j:
                        nbr_j[p] = nbr_j[p - 1]
                        p -= 1
                    nbr_j[p] = j
                k += 1
    for w in range(wkind.shape[0]):
        near = False
        for m in range(M):
            if active[m] == 0 or fixed[i, m] == MOTION_REMOVED:
                continue
            gap, nx, ny, nz = wall_gap(wkind[w], wp[w, 0, m], wp[w, 1, m], wp[w, 2, m], wa[w, 0], wa[w, 1],
                                       wa[w, 2], wr[w], x[i, 0, m], x[i, 1, m], x[i, 2, m], ri)
            if gap < skin:
                near = True
        if near:
            if fill:
                nbr_j[k] = -1 - w
            k += 1
    return k - start


@kernel
def lane_rebuild(P, NB, B, W, fp, ip, active):
    """Rebuild the union list (histories carried by pair identity, member by member), its
    eligibility per member and its partner index.  Returns (status code, needed size); on an
    overflow code nothing has changed."""
    x, rad, fixed, xref = P.x, P.rad, P.fixed, P.xref
    nbr_off, nbr_j, nbr_h, elig, rev_off, rev = NB.nbr_off, NB.nbr_j, NB.nbr_h, NB.elig, NB.rev_off, NB.rev
    live_off, live_j, live_h, cnt, mark = NB.live_off, NB.live_j, NB.live_h, NB.cnt, NB.mark
    cell_start, order, adj_off, adj_b = NB.cell_start, NB.order, NB.adj_off, NB.adj_b
    bL, bR, bstate = B.bL, B.bR, B.bstate
    wkind, wa, wr, wp, wref = W.wkind, W.wa, W.wr, W.wp, W.wref
    n = x.shape[0]
    M = LANE_WIDTH
    skin = fp[FP_SKIN]
    lo = fp[FP_LO:FP_LO + 3]
    cell = fp[FP_CELL:FP_CELL + 3]
    nc = ip[IP_NCELL:IP_NCELL + 3]
    exclude_bonded = ip[IP_BONDED_CONTACTS] == 0
    # linked cells of each member: counting sort by cell (stable)
    ncell = cell_start.shape[1] - 1
    for m in range(M):
        for c in range(ncell + 1):
            cell_start[m, c] = 0
        for i in range(n):
            cx, cy, cz = cell_index(x[i, 0, m], x[i, 1, m], x[i, 2, m], lo, cell, nc)
            cnt[i] = (cz * nc[1] + cy) * nc[0] + cx
            cell_start[m, cnt[i] + 1] += 1
        for c in range(ncell):
            cell_start[m, c + 1] += cell_start[m, c]
        for i in range(n):
            c = cnt[i]
            order[m, cell_start[m, c]] = i
            cell_start[m, c] += 1
        for c in range(ncell, 0, -1):
            cell_start[m, c] = cell_start[m, c - 1]
        cell_start[m, 0] = 0
    # count
    for i in range(n):
        mark[i] = -1
    total = 0
    for i in range(n):
        cnt[i] = scan_union(i, False, 0, 2 * i, x, rad, fixed, mark, cell_start, order, lo, cell, nc, skin,
                            wkind, wp, wa, wr, active, nbr_j)
        total += cnt[i]
    if total > nbr_j.shape[0]:
        return ST_NBR_OVERFLOW, total
    e_old = nbr_off[n]
    if e_old > live_j.shape[0]:
        return ST_LIVE_OVERFLOW, e_old
    # the old list kept (pair identity -> each member's history)
    for i in range(n + 1):
        live_off[i] = nbr_off[i]
    for e in range(e_old):
        live_j[e] = nbr_j[e]
        for q in range(3):
            for m in range(M):
                live_h[e, q, m] = nbr_h[e, q, m]
    nbr_off[0] = 0
    for i in range(n):
        nbr_off[i + 1] = nbr_off[i] + cnt[i]
    # fill, histories, eligibility
    for i in range(n):
        e0 = nbr_off[i]
        scan_union(i, True, e0, 2 * i + 1, x, rad, fixed, mark, cell_start, order, lo, cell, nc, skin, wkind,
                   wp, wa, wr, active, nbr_j)
        for e in range(e0, nbr_off[i + 1]):
            j = nbr_j[e]
            found = -1
            for q in range(live_off[i], live_off[i + 1]):
                if live_j[q] == j:
                    found = q
                    break
            for q in range(3):
                for m in range(M):
                    nbr_h[e, q, m] = live_h[found, q, m] if found >= 0 else 0.0
            for m in range(M):
                ok = active[m] != 0 and fixed[i, m] != MOTION_REMOVED
                if ok and j >= 0:
                    ok = fixed[j, m] != MOTION_REMOVED and not (
                        exclude_bonded and bonded_active(i, j, adj_off, adj_b, bL, bR, bstate[:, m]))
                elig[e, m] = 1 if ok else 0
    for i in range(n):
        for q in range(3):
            for m in range(M):
                xref[i, q, m] = x[i, q, m]
    for w in range(wp.shape[0]):
        for q in range(3):
            for m in range(M):
                wref[w, q, m] = wp[w, q, m]
    partners(nbr_off, nbr_j, rev_off, rev)
    return ST_OK, total


# ---------------------------------------------------------------- 3. contacts
@kernel
def lane_error(err, m, code, i, j, e):
    """An error of member m in this step: an overlap is kept if it is the member's first error or
    lies at a smaller entry; a NaN or domain error replaces an overlap."""
    old = err[m, E_CODE]
    if code == ERR_OVERLAP:
        if old == ERR_NONE or (old == ERR_OVERLAP and e < err[m, E_ENTRY]):
            err[m, E_CODE] = code
            err[m, E_I] = i
            err[m, E_J] = j
            err[m, E_ENTRY] = e
    elif old == ERR_NONE or old == ERR_OVERLAP:
        err[m, E_CODE] = code
        err[m, E_I] = i
        err[m, E_J] = j


@kernel
def lane_contacts(P, NB, W, T, fp, ip, err, ov, wf_blk):
    """Every neighbour entry in every member: its loads to ``res[e, RC_*, m]`` (zeros in a lane
    where it is not eligible or its bodies are apart), its history (forgotten there), ``touch``;
    overlaps beyond the guard as the members' errors, or (policy "continue") a particle pushed
    through a wall marked.  Pairs in sub-blocks of ``LANES // M`` entries, all their member lanes
    copied into the scratch rows ``C_*`` of :mod:`dembpm.engine.contact_block` and computed by its
    vector loop (:func:`~dembpm.engine.contact_block.pair_contacts`); walls lane by lane, their
    reactions of the step (``wf_acc``) summed per particle block in entry order (``wf_blk``), then
    in block order, as the lone engine sums them."""
    x, v, w, rad, mass, mat, fixed = P.x, P.v, P.w, P.rad, P.mass, P.mat, P.fixed
    nbr_off, nbr_j, nbr_h, res, touch, elig = NB.nbr_off, NB.nbr_j, NB.nbr_h, NB.res, NB.touch, NB.elig
    wkind, wa, wr, wmat, wp, wv, wf_acc = W.wkind, W.wa, W.wr, W.wmat, W.wp, W.wv, W.wf_acc
    ptab = T.ptab
    n = x.shape[0]
    M = LANE_WIDTH
    dt = fp[FP_DT]
    guard = fp[FP_GUARD]
    policy = ip[IP_OVERLAP_POLICY]
    pb = ip[IP_PBLOCK]
    S = PAIR_STRIDE                          # row r of lane k at r * S + k (a constant stride)
    per = max(LANES // M, 1)                 # pair entries per sub-block
    g = np.empty(C_LANE_ROWS * S)
    o = np.empty(R_NROWS * S)
    eg = np.zeros(LANES, np.int8)            # the entries' eligibility, lane by lane
    sel = np.zeros(LANES, np.int64)          # ALL_BITS: eligible and touching (its loads kept)
    tch = np.zeros(LANES, np.int8)
    ent = np.empty(LANES, np.int64)
    own = np.empty(LANES, np.int64)
    nmat = ptab.shape[1]                     # (ptab[a, b, r, m], C order: the flat offsets)
    nrow = ptab.shape[2]
    # pairs
    nsub = 0
    for i in range(n):
        ri = rad[i]
        a = mat[i]
        for e in range(nbr_off[i], nbr_off[i + 1]):
            j = nbr_j[e]
            if j < 0:
                continue
            jb = nsub & (LANES - 1)                  # = nsub (< LANES): NONNEG, contact_block.py
            ent[jb] = e
            own[jb] = i
            k0 = jb * M
            rj = rad[j]
            b = mat[j]
            for m in range(M):
                g[C_RI * S + k0 + m] = ri
                g[C_RJ * S + k0 + m] = rj
            copy_lanes(g, C_MI * S + k0, mass, i * M)
            copy_lanes(g, C_MJ * S + k0, mass, j * M)
            copy_bodies(g, S, k0, x, v, w, j, C_E, C_VJ, C_WJ, i, C_XI, C_VI, C_WI)
            for q in range(3):
                copy_lanes(g, (C_H + q) * S + k0, nbr_h, (e * 3 + q) * M)
            for r in range(N_PAIR_ROW):
                copy_lanes(g, (C_ROW + r) * S + k0, ptab, ((a * nmat + b) * nrow + r) * M)
            copy_lanes(eg, k0, elig, e * M)
            nsub += 1
            if nsub == per:
                pair_lanes(g, o, nsub, eg, sel, tch, ent, own, res, nbr_h, touch, rad, nbr_j, err, guard, policy, dt)
                nsub = 0
    if nsub > 0:
        pair_lanes(g, o, nsub, eg, sel, tch, ent, own, res, nbr_h, touch, rad, nbr_j, err, guard, policy, dt)
    # walls, lane by lane
    for k in range(wkind.shape[0]):
        for q in range(3):
            for m in range(M):
                wf_acc[k, q, m] = 0.0
                wf_blk[k, q, m] = 0.0
    for i in range(n):
        if i % pb == 0 and i > 0:                    # a particle block's wall reactions, in block order
            add_block(wf_acc, wf_blk)
        ri = rad[i]
        a = mat[i]
        for e in range(nbr_off[i], nbr_off[i + 1]):
            j = nbr_j[e]
            if j >= 0:
                continue
            k = -1 - j
            for m in range(M):
                gap, nx, ny, nz = wall_gap(wkind[k], wp[k, 0, m], wp[k, 1, m], wp[k, 2, m], wa[k, 0], wa[k, 1],
                                           wa[k, 2], wr[k], x[i, 0, m], x[i, 1, m], x[i, 2, m], ri)
                ok = elig[e, m] != 0 and gap < 0.0
                c = wmat[k]
                row = (ptab[a, c, 0, m], ptab[a, c, 1, m], ptab[a, c, 2, m], ptab[a, c, 3, m],
                       ptab[a, c, 4, m], ptab[a, c, 5, m], ptab[a, c, 6, m], ptab[a, c, 7, m])
                (Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, fel, mr) = wall_load(
                    nx, ny, nz, gap, ri, mass[i, m], v[i, 0, m], v[i, 1, m], v[i, 2, m],
                    w[i, 0, m], w[i, 1, m], w[i, 2, m], wv[k, 0, m], wv[k, 1, m], wv[k, 2, m],
                    nbr_h[e, 0, m], nbr_h[e, 1, m], nbr_h[e, 2, m], row, dt)
                res[e, RC_F, m] = Fx if ok else 0.0
                res[e, RC_F + 1, m] = Fy if ok else 0.0
                res[e, RC_F + 2, m] = Fz if ok else 0.0
                res[e, RC_C, m] = Cx if ok else 0.0
                res[e, RC_C + 1, m] = Cy if ok else 0.0
                res[e, RC_C + 2, m] = Cz if ok else 0.0
                res[e, RC_MR, m] = mr if ok else 0.0
                nbr_h[e, 0, m] = hx if ok else 0.0
                nbr_h[e, 1, m] = hy if ok else 0.0
                nbr_h[e, 2, m] = hz if ok else 0.0
                touch[e, m] = 1 if ok else 0
                ov[m] = gap
                if ok:
                    wf_blk[k, 0, m] -= Fx
                    wf_blk[k, 1, m] -= Fy
                    wf_blk[k, 2, m] -= Fz
            for m in range(M):
                if touch[e, m] != 0:
                    verdict = wall_overlap(ov[m], ri, guard, policy)
                    if verdict == WALL_STOP:
                        lane_error(err, m, ERR_OVERLAP, i, j, e)
                    elif verdict == WALL_THROUGH and fixed[i, m] == MOTION_FREE:
                        fixed[i, m] = np.int8(MOTION_THROUGH)
    add_block(wf_acc, wf_blk)


@kernel
def pair_lanes(g, o, nsub, eg, sel, tch, ent, own, res, nbr_h, touch, rad, nbr_j, err, guard, policy, dt):
    """A copied pair sub-block (``nsub`` entries × M lanes in the scratch ``g``, x_i in the rows
    ``C_XI``, eligibility in ``eg``): x_j − x_i and which lanes count (eligible and touching) in
    vector loops, the lone engine's vector loop
    (:func:`~dembpm.engine.contact_block.pair_contacts`), then each row of the results selected
    across the lanes (zeros, and a forgotten history, where a lane does not count) and copied
    back, one :func:`copy_lanes` per row of an entry; overlaps beyond the guard as the members'
    errors.  (The row stride S and the lanes M are constants here, not arguments: only so can
    LLVM prove the scratch rows apart and vectorise the loops.)"""
    S = PAIR_STRIDE
    M = LANE_WIDTH
    nl = nsub * M
    for q in range(3):
        for k in range(nl):
            g[(C_E + q) * S + k] -= g[(C_XI + q) * S + k]
    for k in range(nl):
        ex = g[C_E * S + k]
        ey = g[(C_E + 1) * S + k]
        ez = g[(C_E + 2) * S + k]
        rs = g[C_RI * S + k] + g[C_RJ * S + k]
        on = (eg[k] != 0) & (ex * ex + ey * ey + ez * ez < rs * rs)
        sel[k] = -np.int64(on)               # ALL_BITS or 0
        tch[k] = np.int8(on)
    for k in range(nl):
        pair_contacts(g, o, S, k, lane_pair_row(g, S, k), dt)
    oi = o.view(np.int64)
    for r in range(R_OV):                    # (the overlap row is read lane by lane below)
        for k in range(nl):
            oi[r * S + k] &= sel[k]
    for jq in range(nsub):
        e, k0 = sub_element(ent, jq)
        if e < 0:                                    # (never: NONNEG)
            continue
        for c in range(3):
            copy_lanes(res, (e * N_RC + RC_F + c) * M, o, (R_F + c) * S + k0)
            copy_lanes(res, (e * N_RC + RC_C + c) * M, o, (R_C + c) * S + k0)
            copy_lanes(nbr_h, (e * 3 + c) * M, o, (R_H + c) * S + k0)
        copy_lanes(res, (e * N_RC + RC_MR) * M, o, R_MR * S + k0)
        copy_lanes(touch, e * M, tch, k0)
        i = own[jq & (LANES - 1)]
        j = nbr_j[e]
        for m in range(M):
            if tch[k0 + m] != 0 and pair_overlap_stops(o[R_OV * S + k0 + m], rad[i], rad[j], guard, policy):
                lane_error(err, m, ERR_OVERLAP, i, j, e)


@kernel
def add_block(wf_acc, wf_blk):
    """A particle block's partial wall reactions added to the step's sums, and cleared (the lone
    engine's per-block partials, summed in block order: the same bits)."""
    for k in range(wf_acc.shape[0]):
        for q in range(3):
            for m in range(wf_acc.shape[2]):
                wf_acc[k, q, m] += wf_blk[k, q, m]
                wf_blk[k, q, m] = 0.0


# ---------------------------------------------------------------- 3. bonds
@kernel
def lane_break(b, m, cause, step, x, bL, bR, bL0, bstate, bbreak, bres):
    """Bond b breaks in member m now: its cause and step, and its break record (midpoint and
    strain at the start of the step) in its result slots, from which the host logs it."""
    L = bL[b]
    R = bR[b]
    ex = x[L, 0, m] - x[R, 0, m]
    ey = x[L, 1, m] - x[R, 1, m]
    ez = x[L, 2, m] - x[R, 2, m]
    l = math.sqrt(ex * ex + ey * ey + ez * ez)
    bstate[b, m] = np.int8(cause)
    bbreak[b, m] = step
    for q in range(3):
        bres[b, RB_BREAK_POS + q, m] = 0.5 * (x[L, q, m] + x[R, q, m])
    bres[b, RB_BREAK_STRAIN, m] = (l - bL0[b]) / bL0[b]


#: member lanes of every array: a constant, so that each loop over the members has a known trip
#: count (measured: copies in loops of a run-time trip count of 8 take twice as long); a batch of
#: fewer members fills the other lanes with inactive copies of its first (engine/cpu_batch.py)
LANE_WIDTH = 8


@intrinsic
def copy_lanes(typingctx, dst, d0, src, s0):
    """``dst.flat[d0 : d0 + LANE_WIDTH] = src.flat[s0 : s0 + LANE_WIDTH]`` for C-contiguous float64
    arrays, as one ``llvm.memcpy`` of a constant size: LLVM knows that source and destination do
    not overlap, so it becomes two vector loads and two stores, where an element loop between
    two arrays that LLVM cannot prove apart stays a scalar loop."""
    if not (isinstance(dst, types.Array) and isinstance(src, types.Array) and dst.dtype == src.dtype
            and dst.layout == "C" and src.layout == "C"):
        return None
    sig = types.void(dst, d0, src, s0)

    def codegen(context, builder, signature, args):
        da = context.make_array(signature.args[0])(context, builder, args[0])
        sa = context.make_array(signature.args[2])(context, builder, args[2])
        dp = builder.gep(da.data, [args[1]])
        sp = builder.gep(sa.data, [args[3]])
        size = context.get_abi_sizeof(context.get_data_type(signature.args[0].dtype))
        cgutils.raw_memcpy(builder, dp, sp, context.get_constant(types.intp, LANE_WIDTH), size)
        return context.get_dummy_value()
    return sig, codegen
@inline_kernel
def sub_element(ent, jq):
    """Element jq of a sub-block: its index (``ent``) and its first lane (jq × M)."""
    jb = jq & (LANES - 1)                    # = jq (< LANES): NONNEG, contact_block.py
    return ent[jb], jb * LANE_WIDTH


@inline_kernel
def copy_bodies(g, S, k0, x, v, w, p, xp, vp, wp, q, xq, vq, wq):
    """The position, velocity and spin of particles p and q in all their member lanes into the
    scratch rows xp, vp, wp and xq, vq, wq (3 rows each, stride S) at lane k0."""
    M = LANE_WIDTH
    for c in range(3):
        copy_lanes(g, (xp + c) * S + k0, x, (p * 3 + c) * M)
        copy_lanes(g, (xq + c) * S + k0, x, (q * 3 + c) * M)
        copy_lanes(g, (vp + c) * S + k0, v, (p * 3 + c) * M)
        copy_lanes(g, (vq + c) * S + k0, v, (q * 3 + c) * M)
        copy_lanes(g, (wp + c) * S + k0, w, (p * 3 + c) * M)
        copy_lanes(g, (wq + c) * S + k0, w, (q * 3 + c) * M)


#: lanes per sub-block of :func:`lane_bonds` (bond × member; a sub-block holds LANES // M bonds
#: with all their member lanes): a constant, so that the scratch's row stride is one and LLVM can
#: prove its rows apart (as in :mod:`dembpm.engine.bond_block`)
LANES = 128
#: a lane's mask in the selects of :func:`lane_bonds` and :func:`pair_lanes` (all 64 bits set:
#: take the new value)
ALL_BITS = -1
#: scratch rows of :func:`lane_contacts` beyond contact_block's inputs: x_i (x_j − x_i is made in
#: place from x_j's rows)
C_XI = C_NROWS
#: the row stride of the pair scratch (a constant in each loop over it)
PAIR_STRIDE = LANES + 4
C_LANE_ROWS = C_XI + 3
assert (R_F, R_C, R_H, R_MR, R_OV, R_NROWS) == (0, 3, 6, 9, 10, 11)   # pair_lanes' selects: R_OV last


#: scratch rows of :func:`lane_bonds` beyond bond_block's inputs: x_R (x_L − x_R is made in place
#: from x_L's rows), and the bonds' result slots as they were (kept where a lane is not computed)
G_XR = G_NROWS
G_RB = G_XR + 3
G_LANE_ROWS = G_RB + N_RB
# the stored state in the same order in the inputs and in the results, and the result slots'
# loads in bond_step's order: one row offset maps each
assert (G_MN - G_XI, G_MT - G_XI, G_EP - G_XI, G_EV - G_XI, O_NROWS - O_XI) == (
    O_MN - O_XI, O_MT - O_XI, O_EP - O_XI, O_EV - O_XI, G_EV + 1 - G_XI)
assert (RB_FL, RB_TL - RB_FL, RB_TR - RB_FL, N_RB) == (0, O_TL - O_FL, O_TR - O_FL, O_XI - O_FL)


@kernel
def lane_bonds(P, B, T, li, dt):
    """Every bond in every member where it is active, in sub-blocks of ``LANES // M`` bonds: (1)
    each bond's inputs in all M members copied into the scratch rows ``G_*`` of
    :mod:`dembpm.engine.bond_block` (lane k = bond × M + member: each row of one bond one
    :func:`copy_lanes` of its member-innermost arrays); (2) the lone engine's vector loop over the
    lanes, :func:`~dembpm.engine.bond_block.bond_lane` (``bond_step`` without random draws; the
    law id a constant when every member's bonds of the sub-block crack); (3) lane by lane, which
    lanes count: the bond active in an active member — a draw due? that lane again with the
    member's seed; then, in vector loops over the lanes, each row's value selected (the new state
    where the lane counts, the new loads where it counts and did not break, the old values
    elsewhere) and copied back, one :func:`copy_lanes` per row of a bond; last, in bond order,
    the lanes broken now get their cause, step and break record.  Returns 1 if a bond broke in
    some member."""
    x, v, w, fixed = P.x, P.v, P.w, P.fixed
    bL, bR, btype, bd, bL0, bid = B.bL, B.bR, B.btype, B.bd, B.bL0, B.bid
    bxi, bMn, bMt, bep, bstate, bbreak, bevents, bres = B.bxi, B.bMn, B.bMt, B.bep, B.bstate, B.bbreak, B.bevents, B.bres
    btab, cracking = T.btab, T.cracking
    M = LANE_WIDTH
    nb = bL.shape[0]
    S = LANES + 4                            # row r of lane k at r * S + k (a constant stride)
    per = max(LANES // M, 1)                 # bonds per sub-block (M <= LANES: cpu_batch checks)
    g = np.empty(G_LANE_ROWS * S)
    o = np.empty(O_NROWS * S)
    key = np.empty(LANES, np.int64)
    ent = np.empty(LANES, np.int64)
    ev = np.empty(LANES, np.int32)           # events, in and out (an int32 array's lanes)
    sel_state = np.zeros(LANES, np.int64)    # ALL_BITS: the bond counts in this lane (new state)
    sel_loads = np.zeros(LANES, np.int64)    # ALL_BITS: ... and is intact (new loads)
    oi = o.view(np.int64)                    # the results' and inputs' bits, for the selects
    gi = g.view(np.int64)
    broke = 0
    for s0 in range(0, nb, per):
        s1 = min(s0 + per, nb)
        # 1. the sub-block's bonds with an active lane, all their lanes copied
        nsub = 0
        crack = True
        for b in range(s0, s1):
            L = bL[b]
            R = bR[b]
            live = 0
            for m in range(M):
                if bstate[b, m] != CAUSE_NONE or li[m, LI_ACTIVE] == 0:
                    continue
                if fixed[L, m] == MOTION_REMOVED or fixed[R, m] == MOTION_REMOVED:   # removed with its particle
                    lane_break(b, m, CAUSE_LEFT_DOMAIN, li[m, LI_STEP], x, bL, bR, bL0, bstate, bbreak, bres)
                    broke = 1
                    continue
                live += 1
            if live == 0 or L < 0 or R < 0:
                continue
            ty = btype[b]
            if cracking[ty] == 0:
                crack = False
            jb = nsub & (LANES - 1)                  # = nsub (< LANES): NONNEG, contact_block.py
            ent[jb] = b
            k0 = jb * M
            copy_bodies(g, S, k0, x, v, w, L, G_B, G_VL, G_WL, R, G_XR, G_VR, G_WR)
            for q in range(3):
                copy_lanes(g, (G_XI + q) * S + k0, bxi, (b * 3 + q) * M)
                copy_lanes(g, (G_MT + q) * S + k0, bMt, (b * 3 + q) * M)
            copy_lanes(g, G_MN * S + k0, bMn, b * M)
            copy_lanes(g, G_EP * S + k0, bep, b * M)
            copy_lanes(ev, k0, bevents, b * M)
            for r in range(N_RB):
                copy_lanes(g, (G_RB + r) * S + k0, bres, (b * N_RB + r) * M)
            for r in range(N_TYPE_ROW):
                copy_lanes(g, (G_ROW + r) * S + k0, btab, (ty * N_TYPE_ROW + r) * M)
            d = bd[b]
            l0 = bL0[b]
            kb = bid[b]
            for m in range(M):
                g[G_D * S + k0 + m] = d
                g[G_L0 * S + k0 + m] = l0
                key[k0 + m] = kb
            nsub += 1
        if nsub == 0:
            continue
        nl = nsub * M
        for q in range(3):
            for k in range(nl):
                g[(G_B + q) * S + k] -= g[(G_XR + q) * S + k]
        for k in range(nl):
            g[G_EV * S + k] = float(ev[k])
        # 2. the physics across the lanes (the lone engine's loop)
        if crack:
            for k in range(nl):
                bond_lane(g, o, S, k, lane_row(g, S, k, float(MICRO_CRACKING)), dt, 0, key, False)
        else:
            for k in range(nl):
                bond_lane(g, o, S, k, lane_row(g, S, k, g[G_ROW * S + k]), dt, 0, key, False)
        # 3. which lanes count (the bond active in an active member), a draw due in one of them:
        #    that lane again, with its member's seed
        for jq in range(nsub):
            b, k0 = sub_element(ent, jq)
            if b < 0:                                # (never: NONNEG)
                continue
            for m in range(M):
                k = k0 + m
                sel_state[k] = 0
                sel_loads[k] = 0
                if bstate[b, m] != CAUSE_NONE or li[m, LI_ACTIVE] == 0:
                    continue
                if o[O_CAUSE * S + k] == CAUSE_DRAW_DUE:
                    bond_lane(g, o, S, k, lane_row(g, S, k, g[G_ROW * S + k]), dt, li[m, LI_SEED], key, True)
                sel_state[k] = ALL_BITS
                if o[O_CAUSE * S + k] == CAUSE_NONE:
                    sel_loads[k] = ALL_BITS
        #    each row's values selected across the lanes: the new state where the lane counts,
        #    the new loads where it counts and is intact, the old values elsewhere
        #    (a select of the bits, by an all-ones or all-zeros mask: LLVM vectorises this, not
        #    a floating-point select)
        for r in range(O_XI, O_NROWS):
            for k in range(nl):
                mk = sel_state[k]
                oi[r * S + k] = (oi[r * S + k] & mk) | (gi[(G_XI + r - O_XI) * S + k] & ~mk)
        for r in range(N_RB):
            for k in range(nl):
                mk = sel_loads[k]
                oi[(O_FL + r) * S + k] = (oi[(O_FL + r) * S + k] & mk) | (gi[(G_RB + r) * S + k] & ~mk)
        for k in range(nl):
            ev[k] = np.int32(o[O_EV * S + k])
        #    copied back, a row of a bond at a time; then the bonds broken now, in bond order
        for jq in range(nsub):
            b, k0 = sub_element(ent, jq)
            if b < 0:                                # (never: NONNEG)
                continue
            for q in range(3):
                copy_lanes(bxi, (b * 3 + q) * M, o, (O_XI + q) * S + k0)
                copy_lanes(bMt, (b * 3 + q) * M, o, (O_MT + q) * S + k0)
            copy_lanes(bMn, b * M, o, O_MN * S + k0)
            copy_lanes(bep, b * M, o, O_EP * S + k0)
            copy_lanes(bevents, b * M, ev, k0)
            for r in range(N_RB):
                copy_lanes(bres, (b * N_RB + r) * M, o, (O_FL + r) * S + k0)
            for m in range(M):
                if sel_state[k0 + m] != sel_loads[k0 + m]:        # counts, and broke now
                    lane_break(b, m, int(o[O_CAUSE * S + k0 + m]), li[m, LI_STEP], x, bL, bR, bL0, bstate, bbreak,
                               bres)
                    broke = 1
    return broke


# ---------------------------------------------------------------- 3. particles
@kernel
def lane_particles(P, NB, B, fp, ip, M_, acc, dt):
    """Every particle in every active member: its loads gathered in the lone engine's order
    (:func:`~dembpm.engine.bodies.gather_loads`: its own load m g, minus the entries it is the
    partner of, ascending; plus its own entries summed from zero; its contact torque by
    body_torque; plus its bonds by ascending slot — masked lanes add zeros), then its leapfrog
    step (kick_drift: a half kick on a member's first step), its checks (moved_check: NaN → the
    member's error; outside the domain → marked for removal, or an error) and its displacement
    since the last rebuild (each member's largest in ``dmax``).  The sums run in loops over the
    members (rows ``ACC_*`` of ``acc``)."""
    x, v, w, f, t, rad, mass, inertia, fixed, xref = P.x, P.v, P.w, P.f, P.t, P.rad, P.mass, P.inertia, P.fixed, P.xref
    nbr_off, res, rev_off, rev, adj_off, adj_b = NB.nbr_off, NB.res, NB.rev_off, NB.rev, NB.adj_off, NB.adj_b
    bL, bstate, bres = B.bL, B.bstate, B.bres
    li, lf, err, dmax = M_.li, M_.lf, M_.err, M_.dmax
    n = x.shape[0]
    M = LANE_WIDTH
    remove_escaped = ip[IP_REMOVE_ESCAPED] != 0
    rolling_limit = ip[IP_ROLLING_LIMIT] != 0
    lox, loy, loz = fp[FP_LO], fp[FP_LO + 1], fp[FP_LO + 2]
    hix, hiy, hiz = fp[FP_HI], fp[FP_HI + 1], fp[FP_HI + 2]
    for m in range(M):
        dmax[m] = 0.0
    for i in range(n):
        for c in range(3):
            for m in range(M):
                acc[ACC_F + c, m] = mass[i, m] * lf[m, FP_GX + c]       # own load (own_load)
                acc[ACC_C + c, m] = 0.0
                acc[ACC_OF + c, m] = 0.0
                acc[ACC_OC + c, m] = 0.0
        for m in range(M):
            acc[ACC_MR, m] = 0.0
            acc[ACC_OMR, m] = 0.0
        for q in range(rev_off[i], rev_off[i + 1]):          # contacts of lower owners, ascending
            e = rev[q]
            for c in range(3):
                for m in range(M):
                    acc[ACC_F + c, m] -= res[e, RC_F + c, m]
                    acc[ACC_C + c, m] += res[e, RC_C + c, m]
            for m in range(M):
                acc[ACC_MR, m] += res[e, RC_MR, m]
        for e in range(nbr_off[i], nbr_off[i + 1]):          # own contacts, summed from zero
            for c in range(3):
                for m in range(M):
                    acc[ACC_OF + c, m] += res[e, RC_F + c, m]
                    acc[ACC_OC + c, m] += res[e, RC_C + c, m]
            for m in range(M):
                acc[ACC_OMR, m] += res[e, RC_MR, m]
        for m in range(M):                                   # ... then added; the contact torque
            tx, ty, tz, troll = body_torque(rad[i], acc[ACC_C, m] + acc[ACC_OC, m],
                                            acc[ACC_C + 1, m] + acc[ACC_OC + 1, m],
                                            acc[ACC_C + 2, m] + acc[ACC_OC + 2, m], acc[ACC_MR, m] + acc[ACC_OMR, m],
                                            w[i, 0, m], w[i, 1, m], w[i, 2, m])
            acc[ACC_T, m] = tx
            acc[ACC_T + 1, m] = ty
            acc[ACC_T + 2, m] = tz
            acc[ACC_ROLL, m] = troll
        for c in range(3):
            for m in range(M):
                acc[ACC_F + c, m] += acc[ACC_OF + c, m]
        for q in range(adj_off[i], adj_off[i + 1]):          # bonds, ascending slot
            b = adj_b[q]
            if bL[b] == i:
                for c in range(3):
                    for m in range(M):
                        on = bstate[b, m] == CAUSE_NONE
                        acc[ACC_F + c, m] += bres[b, RB_FL + c, m] if on else 0.0
                        acc[ACC_T + c, m] += bres[b, RB_TL + c, m] if on else 0.0
            else:
                for c in range(3):
                    for m in range(M):
                        on = bstate[b, m] == CAUSE_NONE
                        acc[ACC_F + c, m] -= bres[b, RB_FL + c, m] if on else 0.0
                        acc[ACC_T + c, m] += bres[b, RB_TR + c, m] if on else 0.0
        for m in range(M):
            if li[m, LI_ACTIVE] == 0:
                continue
            fx, fy, fz = acc[ACC_F, m], acc[ACC_F + 1, m], acc[ACC_F + 2, m]
            tx, ty, tz, troll = acc[ACC_T, m], acc[ACC_T + 1, m], acc[ACC_T + 2, m], acc[ACC_ROLL, m]
            f[i, 0, m] = fx                                  # (a removed particle's too, as put_loads does)
            f[i, 1, m] = fy
            f[i, 2, m] = fz
            t[i, TQ_X, m] = tx
            t[i, TQ_X + 1, m] = ty
            t[i, TQ_X + 2, m] = tz
            t[i, TQ_ROLL, m] = troll
            if fixed[i, m] == MOTION_REMOVED:
                continue
            h = 0.5 * dt if li[m, LI_FIRST] != 0 else dt
            x0, x1, x2, v0, v1, v2, w0, w1, w2 = kick_drift(
                fixed[i, m] == MOTION_FREE, h, dt, fx, fy, fz, tx, ty, tz, troll, mass[i, m], inertia[i, m],
                rolling_limit, x[i, 0, m], x[i, 1, m], x[i, 2, m], v[i, 0, m], v[i, 1, m], v[i, 2, m],
                w[i, 0, m], w[i, 1, m], w[i, 2, m])
            x[i, 0, m] = x0
            x[i, 1, m] = x1
            x[i, 2, m] = x2
            v[i, 0, m] = v0
            v[i, 1, m] = v1
            v[i, 2, m] = v2
            w[i, 0, m] = w0
            w[i, 1, m] = w1
            w[i, 2, m] = w2
            check = moved_check(x0, x1, x2, v0, v1, v2, w0, w1, w2, lox, loy, loz, hix, hiy, hiz)
            if check == MOVED_NONFINITE:
                lane_error(err, m, ERR_NAN, i, NO_PARTNER, 0)
            elif fixed[i, m] == MOTION_THROUGH:
                err[m, E_LEFT] += 1                          # pushed through a wall: removed in stage 7
            elif check == MOVED_OUTSIDE:
                if remove_escaped:                           # removed at the end of this step (stage 7)
                    fixed[i, m] = np.int8(MOTION_LEAVING)
                    err[m, E_LEFT] += 1
                else:
                    lane_error(err, m, ERR_DOMAIN, i, NO_PARTNER, 0)
            ddx = x0 - xref[i, 0, m]
            ddy = x1 - xref[i, 1, m]
            ddz = x2 - xref[i, 2, m]
            d2 = ddx * ddx + ddy * ddy + ddz * ddz
            if d2 > dmax[m]:
                dmax[m] = d2


# ---------------------------------------------------------------- the step loop
@kernel
def lane_steps(nsteps, P, NB, B, W, T, MB, fp, ip):
    """Advance every active member (``li[m, LI_ACTIVE]``) by up to ``nsteps`` steps; returns
    (steps done, code, needed size): code ``ST_OK``, or an overflow code (``ST_NBR_OVERFLOW``: the
    host enlarges the list's buffers and calls again — the step had not begun).  A member that
    becomes unstable finishes its step, gets its error in ``status[m]`` and stops (inactive); the
    others go on.  Stages as numbered in :meth:`dembpm.engine.simulation.Simulation.run`."""
    li, lf, status, err, dmax = MB.li, MB.lf, MB.status, MB.err, MB.dmax
    wkind, wp, wref, wv, st, sv, sn = W.wkind, W.wp, W.wref, W.wv, W.st, W.sv, W.sn
    wf_acc, wf_last, wf_sum = W.wf_acc, W.wf_last, W.wf_sum
    v, w, f, t, mass, inertia, fixed = P.v, P.w, P.f, P.t, P.mass, P.inertia, P.fixed
    M = LANE_WIDTH
    n = P.x.shape[0]
    nw = wkind.shape[0]
    dt = fp[FP_DT]
    skin = fp[FP_SKIN]
    half2 = 0.25 * skin * skin
    bonded_contacts = ip[IP_BONDED_CONTACTS] != 0
    ov = np.zeros(M)
    wf_blk = np.zeros((nw, 3, M))
    acc = np.zeros((N_ACC, M))
    active = np.zeros(M, np.int8)
    for s in range(nsteps):
        nact = 0
        for m in range(M):
            active[m] = 1 if li[m, LI_ACTIVE] != 0 else 0
            nact += active[m]
        if nact == 0:
            return s, ST_OK, 0
        # 1. the union neighbour list
        if ip[IP_REBUILD] != 0:
            code, need = lane_rebuild(P, NB, B, W, fp, ip, active)
            if code != ST_OK:
                return s, code, need
            ip[IP_REBUILD] = 0
            ip[IP_NREBUILD] += 1
            for m in range(M):
                if active[m] != 0:
                    li[m, LI_NREBUILD] += 1
        # 2. wall velocities v_w(t − dt/2); errors cleared
        for m in range(M):
            err[m, E_CODE] = ERR_NONE
            err[m, E_LEFT] = 0
            if active[m] == 0:
                continue
            tw = max(li[m, LI_STEP] * dt - 0.5 * dt, 0.0)
            for k in range(nw):
                vx, vy, vz = schedule_velocity(st[m, k], sv[m, k], sn[m, k], tw)
                wv[k, 0, m] = vx
                wv[k, 1, m] = vy
                wv[k, 2, m] = vz
        # 3. contacts, bonds, particles
        lane_contacts(P, NB, W, T, fp, ip, err, ov, wf_blk)
        broke = lane_bonds(P, B, T, li, dt)
        lane_particles(P, NB, B, fp, ip, MB, acc, dt)
        # 4. broken bonds: their records are in their result slots (the host logs them); a freed
        #    pair must enter the list when bonded contacts are off
        if broke != 0 and not bonded_contacts:
            ip[IP_REBUILD] = 1
        for m in range(M):
            if active[m] == 0:
                continue
            # 5. wall reactions
            for k in range(nw):
                for q in range(3):
                    wf_last[k, q, m] = wf_acc[k, q, m]
                    wf_sum[k, q, m] += wf_acc[k, q, m]
            # 6. walls move with their schedule (midpoint velocity)
            tmid = li[m, LI_STEP] * dt + 0.5 * dt
            for k in range(nw):
                vx, vy, vz = schedule_velocity(st[m, k], sv[m, k], sn[m, k], tmid)
                wp[k, 0, m] += dt * vx
                wp[k, 1, m] += dt * vy
                wp[k, 2, m] += dt * vz
                ddx = wp[k, 0, m] - wref[k, 0, m]
                ddy = wp[k, 1, m] - wref[k, 1, m]
                ddz = wp[k, 2, m] - wref[k, 2, m]
                if ddx * ddx + ddy * ddy + ddz * ddz > half2:
                    ip[IP_REBUILD] = 1
            # 7. particles that left the domain or were pushed through a wall (counted in
            #    err[m, E_LEFT] by lane_particles): removed
            for i in range(n if err[m, E_LEFT] > 0 else 0):
                if fixed[i, m] != MOTION_LEAVING and fixed[i, m] != MOTION_THROUGH:
                    continue
                if fixed[i, m] == MOTION_THROUGH:
                    status[m, S_NTHROUGH] += 1
                ke, px, py, pz = carried_off(mass[i, m], inertia[i, m], v[i, 0, m], v[i, 1, m], v[i, 2, m],
                                             w[i, 0, m], w[i, 1, m], w[i, 2, m])
                for q in range(3):
                    v[i, q, m] = 0.0
                    w[i, q, m] = 0.0
                    f[i, q, m] = 0.0
                    t[i, TQ_X + q, m] = 0.0
                fixed[i, m] = np.int8(MOTION_REMOVED)
                lf[m, FP_REMOVED_KE] += ke
                lf[m, FP_REMOVED_P] += px
                lf[m, FP_REMOVED_P + 1] += py
                lf[m, FP_REMOVED_P + 2] += pz
                status[m, S_NREMOVED] += 1
                ip[IP_REBUILD] = 1
            # 8. rebuild flag from the displacements; an error stops this member
            if dmax[m] > half2:
                ip[IP_REBUILD] = 1
            if err[m, E_CODE] != ERR_NONE:
                status[m, S_CODE] = ST_UNSTABLE
                status[m, S_CAUSE] = err[m, E_CODE]
                status[m, S_STEP] = li[m, LI_STEP]
                status[m, S_I] = err[m, E_I]
                status[m, S_J] = err[m, E_J]
                li[m, LI_ACTIVE] = 0
                ip[IP_REBUILD] = 1                  # the list no longer needs its spheres
            li[m, LI_STEP] += 1
            li[m, LI_FIRST] = 0
    return nsteps, ST_OK, 0
