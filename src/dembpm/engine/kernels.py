"""The compiled time-step loop (CPU backend).

:func:`run_steps` advances the system by up to ``nsteps`` steps without returning to Python.
It returns early only when Python must act: a buffer is too small (neighbour list, live
history, break log), or the run became unstable.  The loop order of one step is documented in
:meth:`dembpm.engine.simulation.Simulation.run` and ARCHITECTURE.md.  Every slot, column, code
and id the loop indexes is named in :mod:`dembpm.layout`.

Race-free, deterministic accumulation without colouring (the CUDA backend sums in the very
same order, :mod:`dembpm.engine.cuda_kernels`):

* every element is computed once and writes its loads to its *own* result slots — a
  neighbour entry of the half Verlet list (pair (i, j > i) held by i, walls as entries
  −1 − wall) to ``res[e, RC_*]`` (:func:`contact_block`, through the model dispatch
  :func:`dembpm.physics.contact.contact_force`), a bond to ``bres[b, RB_*]``
  (:func:`bond_block`).  No element writes a particle's loads;
* each particle gathers its loads in one fixed order (:func:`~dembpm.engine.bodies.gather_loads`: the entries it is
  the partner of, ascending; those it owns, summed and added at once; its bonds, ascending
  slot), then integrates;
* the sweep: particles are cut into blocks; an element belongs to the block of i (of L).  No
  element of a later block reads an earlier block's particles (j > i, R > L), so a serial
  sweep — block c's elements, then block c's particles gather and integrate — integrates each
  particle only after every element that reads it, with its results still in cache.  With
  several threads the blocks are split into one contiguous range per thread: first the
  "boundary" elements (partner in a later range) of all ranges, in parallel; then each range
  sweeps its blocks, in parallel.  Two parallel regions per step, whatever the system;
* SIMD: inside a block, the contact physics runs over sub-blocks of touching pairs, the bond
  physics over sub-blocks of active bonds, whose inputs were gathered into contiguous scratch
  rows, in loops that LLVM vectorises across pairs / bonds (AVX2: 4 lanes).  Lane arithmetic
  is the scalar IEEE arithmetic (no FMA contraction, no reassociation), so the bits are those
  of one element at a time.  A bond whose random draw is due (micro-cracking) is recomputed
  on its own with the draw (``bond_step(..., draws=False)`` says so), keeping the 64-bit
  integer draw arithmetic out of the vector loop.  A contact sub-block whose pairs share one
  pair-table row (one particle material) takes it loop-invariant; a bond sub-block whose
  bonds all crack (micro-cracking, the study's law) runs a copy of the loop with the law id
  a constant (the other laws' code folds away);
* reductions (wall reactions, errors, displacements) use the per-block partial results,
  combined serially in block order; of several overlap errors in a block the smallest entry
  is kept, whichever phase found it.

No sum depends on the thread count, the ranges or which thread ran what: 1 and 2 threads give
bitwise identical results, and so does the CUDA backend under Numba's simulator.

The work on one element of each stage — a particle's loads, leapfrog step and checks, its
removal; a wall's motion and reaction sum; the table rows — is written once in
:mod:`dembpm.engine.bodies` and shared with the CUDA kernels; this module holds the CPU's own
part: the block sweep, the vectorised contact and bond blocks, the per-block error reports.
"""
import numpy as np
from numba import prange

from .._jit import inline_kernel, kernel, parallel_kernel
from ..layout import (CAUSE_DRAW_DUE, CAUSE_LEFT_DOMAIN, CAUSE_NONE, E_CODE, E_ENTRY, E_I, E_J, E_LEFT, ERR_DOMAIN,
                      ERR_NAN, ERR_NONE, ERR_OVERLAP, FP_DT, FP_GUARD, FP_GX, FP_GY, FP_GZ, FP_HI, FP_LO,
                      FP_REMOVED_KE, FP_REMOVED_P, FP_SKIN, IP_BONDED_CONTACTS, IP_FIRST, IP_NREBUILD,
                      IP_ONE_MATERIAL, IP_PBLOCK, IP_REBUILD, IP_REMOVE_ESCAPED, IP_RESUME_MID, IP_ROLLING_LIMIT,
                      IP_SEED, IP_STAGES, IP_THREADS, MICRO_CRACKING, MOTION_LEAVING, MOTION_REMOVED, MOVED_NONFINITE,
                      MOVED_OUTSIDE, N_PAIR_COLUMNS, N_TYPE_COLUMNS, NO_PARTNER, RB_BREAK_POS,
                      RB_BREAK_STRAIN, S_CAUSE, S_CODE, S_I, S_J,
                      S_LOGN, S_NEED, S_NREMOVED, S_RESUME, S_STEP, STAGE_BONDS, STAGE_CONTACTS, STAGE_INTEGRATE,
                      ST_LOG_FULL, ST_OK, ST_UNSTABLE, T_E, T_EPS_B, T_EPS_BC, T_G, T_LAW, T_SHEAR, T_SIG_MAX,
                      T_SIG_Y, T_SIG_YC, T_TAU_MAX, T_W)
from ..physics.bond import bond_step
from .bodies import (PAIR_ROW_COLUMNS, break_record, forget_history, gather_loads, integrate_particle, move_wall, own_load, pair_row,
                     particle_wall_gap, put_bond, put_bond_loads, put_contact, put_loads, remove_particle, separation,
                     set_wall_velocity, sphere_contact, sum_wall_blocks, type_row, wall_contact)
from .neighbor import rebuild


def block_size(n_particles: int) -> int:
    """Particles per block.  It depends on the system size only — never on the thread count.
    Particle forces do not depend on it at all (each particle gathers in its own fixed order);
    the per-block partial sums of the wall reactions do.  A block's contacts, bonds and
    particles are one unit of work: large blocks keep its data in cache, at least ~64 blocks
    leave work to share between threads, and blocks of nearly equal size share it evenly."""
    target = int(min(1024, max(64, n_particles // 64)))
    nblocks = max(1, -(-n_particles // target))
    return max(1, -(-n_particles // nblocks))          # blocks of nearly equal size


@kernel
def collect_breaks(step, start, pid, B, LOG, status):
    """Append the bonds broken at ``step`` (flagged per particle block) to the log, in bond
    order, from bond index ``start``, with the break records their result slots hold
    (``RB_BREAK_*``).  Returns -1 when done, else the bond index where the log became full."""
    bL, bR, bstate, bbreak, bid, blk_bond_off = B.bL, B.bR, B.bstate, B.bbreak, B.bid, B.blk_bond_off
    blk_broke, bres = B.blk_broke, B.bres
    lstep, lbond, lL, lR, lpos, lcause = LOG.lstep, LOG.lbond, LOG.lL, LOG.lR, LOG.lpos, LOG.lcause
    lstrain = LOG.lstrain
    cap = lstep.shape[0]
    nch = blk_bond_off.shape[0] - 1
    nlog = status[S_LOGN]
    for ch in range(nch):
        if blk_broke[ch] == 0 or blk_bond_off[ch + 1] <= start:
            continue
        for b in range(max(start, blk_bond_off[ch]), blk_bond_off[ch + 1]):
            if bstate[b] == CAUSE_NONE or bbreak[b] != step:
                continue
            if nlog >= cap:
                status[S_LOGN] = nlog
                return b
            lstep[nlog] = step
            lbond[nlog] = bid[b]
            lL[nlog] = pid[bL[b]]
            lR[nlog] = pid[bR[b]]
            lpos[nlog, 0] = bres[b, RB_BREAK_POS]
            lpos[nlog, 1] = bres[b, RB_BREAK_POS + 1]
            lpos[nlog, 2] = bres[b, RB_BREAK_POS + 2]
            lcause[nlog] = bstate[b]
            lstrain[nlog] = bres[b, RB_BREAK_STRAIN]
            nlog += 1
        blk_broke[ch] = 0
    status[S_LOGN] = nlog
    return -1


#: bonds per vector sub-block of :func:`bond_block` (a power of two: NONNEG, below)
SIMD_BONDS = 64
# scratch rows of a bond sub-block (inputs of bond_step)
G_B = 0            # 3 rows: x_L − x_R
G_VL = 3           # 3 rows each: v_L, v_R, ω_L, ω_R
G_VR = 6
G_WL = 9
G_WR = 12
G_D = 15           # diameter, initial length
G_L0 = 16
G_XI = 17          # the stored state in bond_step's order: ξ (3 rows), M_n, M_t (3), ε_p, events
G_MN = 20
G_MT = 21
G_EP = 24
G_EV = 25
G_ROW = 26         # N_TYPE_ROW rows: each bond's bond-type row, in type_row's order
N_TYPE_ROW = N_TYPE_COLUMNS
assert (T_LAW, T_E, T_G, T_SIG_Y, T_SIG_YC, T_EPS_B, T_EPS_BC, T_SIG_MAX, T_TAU_MAX, T_W, T_SHEAR) == tuple(
    range(N_TYPE_ROW))                 # type_row's order is the table's column order
G_NROWS = G_ROW + N_TYPE_ROW
# scratch rows of the results (bond_step's return tuple, in its order; its strain not kept)
O_CAUSE = 0
O_FL = 1           # 3 rows each: force on L, torques on L and R
O_TL = 4
O_TR = 7
O_XI = 10          # the new state: ξ (3 rows), M_n, M_t (3), ε_p, events
O_MN = 13
O_MT = 14
O_EP = 17
O_EV = 18
O_NROWS = 19


@inline_kernel
def bond_lane(g, o, S, k, row, dt, seed, key, draws):
    """Bond k of a gathered sub-block (scratch rows ``G_*`` of stride S in ``g``, its id in
    ``key[k]``): :func:`~dembpm.physics.bond.bond_step` with the bond-type ``row`` (and
    ``draws``), its results to the rows ``O_*`` of ``o``.  Called in loops over k that LLVM
    vectorises (draws False), and once for a bond whose draw is due (draws True)."""
    (cause, eps, FLx, FLy, FLz, TLx, TLy, TLz, TRx, TRy, TRz,
     xix, xiy, xiz, Mn, Mtx, Mty, Mtz, eps_p, events) = bond_step(
        g[G_B * S + k], g[(G_B + 1) * S + k], g[(G_B + 2) * S + k],
        g[G_VL * S + k], g[(G_VL + 1) * S + k], g[(G_VL + 2) * S + k],
        g[G_VR * S + k], g[(G_VR + 1) * S + k], g[(G_VR + 2) * S + k],
        g[G_WL * S + k], g[(G_WL + 1) * S + k], g[(G_WL + 2) * S + k],
        g[G_WR * S + k], g[(G_WR + 1) * S + k], g[(G_WR + 2) * S + k],
        dt, g[G_D * S + k], g[G_L0 * S + k], row,
        (g[G_XI * S + k], g[(G_XI + 1) * S + k], g[(G_XI + 2) * S + k], g[G_MN * S + k],
         g[G_MT * S + k], g[(G_MT + 1) * S + k], g[(G_MT + 2) * S + k], g[G_EP * S + k], g[G_EV * S + k]),
        seed, key[k], draws)
    o[O_CAUSE * S + k] = cause
    o[O_FL * S + k] = FLx
    o[(O_FL + 1) * S + k] = FLy
    o[(O_FL + 2) * S + k] = FLz
    o[O_TL * S + k] = TLx
    o[(O_TL + 1) * S + k] = TLy
    o[(O_TL + 2) * S + k] = TLz
    o[O_TR * S + k] = TRx
    o[(O_TR + 1) * S + k] = TRy
    o[(O_TR + 2) * S + k] = TRz
    o[O_XI * S + k] = xix
    o[(O_XI + 1) * S + k] = xiy
    o[(O_XI + 2) * S + k] = xiz
    o[O_MN * S + k] = Mn
    o[O_MT * S + k] = Mtx
    o[(O_MT + 1) * S + k] = Mty
    o[(O_MT + 2) * S + k] = Mtz
    o[O_EP * S + k] = eps_p
    o[O_EV * S + k] = events


@inline_kernel
def lane_row(g, S, k, law):
    """The bond-type row of bond k of a sub-block (scratch rows ``G_ROW`` …), in type_row's
    order, with the law id ``law`` — a constant where the caller knows it."""
    return (law, g[(G_ROW + 1) * S + k], g[(G_ROW + 2) * S + k], g[(G_ROW + 3) * S + k], g[(G_ROW + 4) * S + k],
            g[(G_ROW + 5) * S + k], g[(G_ROW + 6) * S + k], g[(G_ROW + 7) * S + k], g[(G_ROW + 8) * S + k],
            g[(G_ROW + 9) * S + k], g[(G_ROW + 10) * S + k])


@kernel
def bond_block(b0, b1, rlo, rhi, step, x, v, w, fixed, bL, bR, btype, bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak,
               bevents, bid, bres, btab, dt, seed):
    """Bonds b0 … b1-1 whose R lies in [rlo, rhi), in sub-blocks of ``SIMD_BONDS``: (1) gather
    the active bonds' inputs into contiguous scratch rows (a bond with a removed end breaks
    here, "left domain"); (2) evaluate :func:`~dembpm.physics.bond.bond_step` — kinematics,
    law, breakage — across them in one loop that LLVM vectorises (lanes = bonds, per-lane IEEE
    arithmetic: the bits of one bond at a time), each bond's type row in scratch rows too
    (filled in when the sub-block's bonds share a type, else gathered) and, when all of them
    crack, the law id a constant in the loop; (3) in bond
    order, each bond's new state to its arrays and its loads on L and R to its result slots
    ``bres[b, RB_*]`` (a bond broken now writes its break record there instead; the gather
    skips it).  Returns 1 if a bond broke.  (Not inlined: one call per block keeps the step
    loop small enough for LLVM to optimise these hot loops well.)"""
    S = SIMD_BONDS + 4                       # row r of bond k at r * S + k (constant stride, not a power of two)
    g = np.empty(G_NROWS * S)
    o = np.empty(O_NROWS * S)
    ent = np.empty(SIMD_BONDS, np.int64)
    key = np.empty(SIMD_BONDS, np.int64)
    lix = np.empty(SIMD_BONDS, np.int64)     # the picked bonds' L and R
    rix = np.empty(SIMD_BONDS, np.int64)
    broke = 0
    for s0 in range(max(b0, 0), b1, SIMD_BONDS):     # (never negative: NONNEG)
        s1 = min(s0 + SIMD_BONDS, b1)
        # 1. gather the active bonds
        m = 0
        t0 = btype[s0]
        mixed = False
        for b in range(s0, s1):
            R = bR[b]
            L = bL[b]
            if bstate[b] != CAUSE_NONE or R < rlo or R >= rhi or R < 0 or L < 0:
                continue
            if fixed[L] == MOTION_REMOVED or fixed[R] == MOTION_REMOVED:     # removed with its particle
                bstate[b] = np.int8(CAUSE_LEFT_DOMAIN)
                bbreak[b] = step
                break_record(b, L, R, x, bL0, bres)
                broke = 1
                continue
            if btype[b] != t0:
                mixed = True
            mk = m & (SIMD_BONDS - 1)                # = m (< SIMD_BONDS): NONNEG
            ent[mk] = b
            key[mk] = bid[b]
            lix[mk] = L
            rix[mk] = R
            m += 1
        # (the inputs in loops over the picked bonds, one group of arrays each: fewer arrays live
        #  per loop than in one loop over all of them; docs/performance.md)
        for k in range(m):
            kk = k & (SIMD_BONDS - 1)
            L = lix[kk]
            R = rix[kk]
            if L < 0 or R < 0:                       # (never: NONNEG)
                continue
            for q in range(3):
                g[(G_B + q) * S + kk] = x[L, q] - x[R, q]
                g[(G_VL + q) * S + kk] = v[L, q]
                g[(G_VR + q) * S + kk] = v[R, q]
                g[(G_WL + q) * S + kk] = w[L, q]
                g[(G_WR + q) * S + kk] = w[R, q]
        for k in range(m):
            kk = k & (SIMD_BONDS - 1)
            b = ent[kk]
            if b < 0:                                # (never: NONNEG)
                continue
            for q in range(3):
                g[(G_XI + q) * S + kk] = bxi[b, q]
                g[(G_MT + q) * S + kk] = bMt[b, q]
            g[G_MN * S + kk] = bMn[b]
            g[G_EP * S + kk] = bep[b]
        for k in range(m):
            kk = k & (SIMD_BONDS - 1)
            b = ent[kk]
            if b < 0:                                # (never: NONNEG)
                continue
            g[G_D * S + kk] = bd[b]
            g[G_L0 * S + kk] = bL0[b]
            g[G_EV * S + kk] = float(bevents[b])
        # 2. the physics, across the gathered bonds, each with its bond-type row in the scratch
        #    (one type: its row filled in; mixed types: each bond's gathered).  When every bond
        #    of the sub-block cracks (the study's law), the law id is a constant in the loop:
        #    LLVM drops the other laws' code from it
        if m > 0:
            if not mixed:
                for r in range(N_TYPE_ROW):                         # (type_row's order = column order)
                    val = btab[t0, r]
                    for k in range(m):
                        g[(G_ROW + r) * S + k] = val
                cracking = btab[t0, T_LAW] == MICRO_CRACKING
            else:
                cracking = True
                for k in range(m):
                    ty = btype[ent[k & (SIMD_BONDS - 1)]]
                    for r in range(N_TYPE_ROW):
                        g[(G_ROW + r) * S + k] = btab[ty, r]
                    if btab[ty, T_LAW] != MICRO_CRACKING:
                        cracking = False
            if cracking:
                for k in range(m):
                    bond_lane(g, o, S, k, lane_row(g, S, k, float(MICRO_CRACKING)), dt, seed, key, False)
            else:
                for k in range(m):
                    bond_lane(g, o, S, k, lane_row(g, S, k, g[G_ROW * S + k]), dt, seed, key, False)
        # 3. results in bond order
        for k in range(m):
            kk = k & (SIMD_BONDS - 1)
            b = ent[kk]
            if b < 0:                                # (never: NONNEG)
                continue
            if o[O_CAUSE * S + kk] == CAUSE_DRAW_DUE:   # a random draw is due: this bond again, with it
                bond_lane(g, o, S, kk, type_row(btab, btype[b]), dt, seed, key, True)
            put_bond(b, bxi, bMn, bMt, bep, bevents, o[O_XI * S + kk], o[(O_XI + 1) * S + kk],
                     o[(O_XI + 2) * S + kk], o[O_MN * S + kk], o[O_MT * S + kk], o[(O_MT + 1) * S + kk],
                     o[(O_MT + 2) * S + kk], o[O_EP * S + kk], o[O_EV * S + kk])
            cause = o[O_CAUSE * S + kk]
            if cause != CAUSE_NONE:
                bstate[b] = np.int8(int(cause))
                bbreak[b] = step
                break_record(b, bL[b], bR[b], x, bL0, bres)
                broke = 1
                continue
            put_bond_loads(b, bres, o[O_FL * S + kk], o[(O_FL + 1) * S + kk], o[(O_FL + 2) * S + kk],
                           o[O_TL * S + kk], o[(O_TL + 1) * S + kk], o[(O_TL + 2) * S + kk],
                           o[O_TR * S + kk], o[(O_TR + 1) * S + kk], o[(O_TR + 2) * S + kk])
    return broke


#: neighbour entries per vector sub-block of :func:`contact_block` (the scratch of ``C_NROWS`` +
#: ``R_NROWS`` rows of this many doubles, ~49 KB, stays in the L1/L2 caches)
SIMD_PAIRS = 128
assert SIMD_PAIRS & (SIMD_PAIRS - 1) == 0
# NONNEG: Numba guards every array index of a signed type against a negative value
# (``if i < 0: i += n``, a compare, select and add per access) unless LLVM can prove it
# non-negative.  The hot loops say what is always true so that it can: a scratch counter
# below SIMD_PAIRS is masked with ``& (SIMD_PAIRS - 1)`` (a power of two: the mask changes
# nothing), a loop starts from ``max(start, 0)``, an index read from an array is tested
# ``< 0`` with its other range checks (what it was worth: docs/performance.md).
# scratch rows of a contact sub-block (the pair's inputs: the geometry that contact_force takes
# — unit normal, overlap, R*, m* — is computed in the vector loop, with its square root and
# three divisions, not one pair at a time in the gather)
C_E = 0            # 3 rows: x_j − x_i
C_RI = 3           # radii and masses of i and j
C_RJ = 4
C_MI = 5
C_MJ = 6
C_VI = 7           # 3 rows each: v_i, ω_i, v_j, ω_j
C_WI = 10
C_VJ = 13
C_WJ = 16
C_H = 19           # 3 rows: stored tangential displacement
C_ROW = 22         # N_PAIR_ROW rows: the pair-table row, in pair_row's order
N_PAIR_ROW = N_PAIR_COLUMNS
assert PAIR_ROW_COLUMNS == tuple(range(N_PAIR_ROW))      # pair_row's order is the table's column order
C_NROWS = C_ROW + N_PAIR_ROW
# scratch rows of the results (contact_force's return tuple, in its order, less |F_n,el|; then the overlap)
R_F = 0            # 3 rows: force on i
R_C = 3            # 3 rows: n × F_t
R_H = 6            # 3 rows: new tangential displacement
R_MR = 9           # μ_r |F_n,el|  (|F_n,el| itself is not kept: nothing reads it)
R_OV = 10          # overlap (for the guard)
R_NROWS = 11


@inline_kernel
def lane_pair_row(g, S, k):
    """The pair-table row of pair k of a sub-block (scratch rows ``C_ROW`` …), in pair_row's order."""
    return (g[C_ROW * S + k], g[(C_ROW + 1) * S + k], g[(C_ROW + 2) * S + k], g[(C_ROW + 3) * S + k],
            g[(C_ROW + 4) * S + k], g[(C_ROW + 5) * S + k], g[(C_ROW + 6) * S + k], g[(C_ROW + 7) * S + k])


@inline_kernel
def overlap_error(c, e, i, j, blk_err):
    """An overlap beyond the guard at entry e of block c: kept if it is the block's first error
    or an overlap at a smaller entry."""
    code = blk_err[c, E_CODE]
    if code == ERR_NONE or (code == ERR_OVERLAP and e < blk_err[c, E_ENTRY]):
        blk_err[c, E_CODE] = ERR_OVERLAP
        blk_err[c, E_I] = i
        blk_err[c, E_J] = j
        blk_err[c, E_ENTRY] = e


@inline_kernel
def pair_contacts(g, o, S, k, row, dt):
    """Pair k of a gathered contact sub-block (scratch rows ``C_*`` of stride S in ``g``): its
    geometry — n = e/|e|, overlap r_i + r_j − |e|, R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i +
    m_j) — and :func:`~dembpm.physics.contact.contact_force` with the pair-table ``row``; its
    results and overlap to the rows ``R_*`` of ``o``.  Called in loops over k that LLVM vectorises."""
    (ov, Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, mr) = sphere_contact(
        g[C_E * S + k], g[(C_E + 1) * S + k], g[(C_E + 2) * S + k], g[C_RI * S + k], g[C_RJ * S + k],
        g[C_MI * S + k], g[C_MJ * S + k],
        g[C_VI * S + k], g[(C_VI + 1) * S + k], g[(C_VI + 2) * S + k],
        g[C_WI * S + k], g[(C_WI + 1) * S + k], g[(C_WI + 2) * S + k],
        g[C_VJ * S + k], g[(C_VJ + 1) * S + k], g[(C_VJ + 2) * S + k],
        g[C_WJ * S + k], g[(C_WJ + 1) * S + k], g[(C_WJ + 2) * S + k],
        g[C_H * S + k], g[(C_H + 1) * S + k], g[(C_H + 2) * S + k], row, dt)
    o[R_OV * S + k] = ov
    o[R_F * S + k] = Fx
    o[(R_F + 1) * S + k] = Fy
    o[(R_F + 2) * S + k] = Fz
    o[R_C * S + k] = Cx
    o[(R_C + 1) * S + k] = Cy
    o[(R_C + 2) * S + k] = Cz
    o[R_H * S + k] = hx
    o[(R_H + 1) * S + k] = hy
    o[(R_H + 2) * S + k] = hz
    o[R_MR * S + k] = mr


@kernel
def contact_block(c, i0, i1, jlo, jhi, walls, x, v, w, rad, mass, mat, nbr_off, nbr_j, nbr_h, res, touch,
                  wkind, wp, wa, wr, wmat, wv, wf_blk, blk_err, ptab, one_mat, dt, guard):
    """The contacts owned by particles i0 … i1-1 (block ``c``) with a partner j in [jlo, jhi)
    and, if ``walls``, their wall contacts; their neighbour entries taken in sub-blocks of
    ``SIMD_PAIRS`` entries: (1) gather the touching particle pairs' inputs into
    contiguous scratch rows (pairs apart: their history is reset); (2) evaluate
    :func:`~dembpm.physics.contact.contact_force` across the gathered pairs in one loop that
    LLVM vectorises (lanes = pairs, per-lane IEEE arithmetic) — with one loop-invariant
    pair-table row when every particle has one material (``one_mat`` ≥ 0, then no material is
    read per pair) or the sub-block's pairs share one, else with each pair's row gathered too; (3) walk the entries again in
    order — pair results from the scratch, wall contacts computed there — writing each entry's
    loads to its result slots ``res[e, RC_*]`` and ``touch[e]`` (1: in contact), its new
    history, the block's wall reactions (entry order) and its overlap error of the smallest
    entry (whatever entries another call took first)."""
    S = SIMD_PAIRS + 4                       # row r of pair k at r * S + k (a constant stride, not a
                                             # power of two: rows 4 KiB apart alias in the load/store unit)
    g = np.empty(C_NROWS * S)
    o = np.empty(R_NROWS * S)
    ent = np.empty(SIMD_PAIRS, np.int64)
    mpair = np.empty(SIMD_PAIRS, np.int64)
    nmat = ptab.shape[0]
    e_end = nbr_off[i1]
    i0 = max(i0, 0)                          # (indices are never negative: saying so removes
    e_start = max(nbr_off[i0], 0)            #  Numba's wraparound code from every access)
    gi = i0                                  # owner of the entry being gathered
    si = i0                                  # owner of the entry being applied
    for e0 in range(e_start, e_end, SIMD_PAIRS):
        e1 = min(e0 + SIMD_PAIRS, e_end)
        # 1. gather the touching pairs
        m = 0
        mixed = False
        for e in range(e0, e1):
            while nbr_off[gi + 1] <= e:
                gi += 1
            j = nbr_j[e]
            if j < 0 or j < jlo or j >= jhi:         # a wall, or a partner another call takes
                continue
            i = gi
            ex, ey, ez, ri, rj, apart = separation(i, j, x, rad)
            if apart:
                forget_history(e, nbr_h)
                continue
            mk = m & (SIMD_PAIRS - 1)                # = m (< SIMD_PAIRS); see NONNEG below
            ent[mk] = e
            g[C_E * S + mk] = ex
            g[(C_E + 1) * S + mk] = ey
            g[(C_E + 2) * S + mk] = ez
            g[C_RI * S + mk] = ri
            g[C_RJ * S + mk] = rj
            g[C_MI * S + mk] = mass[i]
            g[C_MJ * S + mk] = mass[j]
            for q in range(3):
                g[(C_VI + q) * S + mk] = v[i, q]
                g[(C_WI + q) * S + mk] = w[i, q]
                g[(C_VJ + q) * S + mk] = v[j, q]
                g[(C_WJ + q) * S + mk] = w[j, q]
                g[(C_H + q) * S + mk] = nbr_h[e, q]
            if one_mat < 0:
                mpair[mk] = mat[i] * nmat + mat[j]      # the pair-table row, as one index
                if mpair[mk] != mpair[0]:
                    mixed = True
            m += 1
        # 2. the physics, across the gathered pairs: with one pair-table row for the sub-block
        #    (loop-invariant: every particle has one material, or these pairs share theirs) or,
        #    where materials differ, each pair's row gathered as well
        if m > 0 and (one_mat >= 0 or not mixed):
            r = one_mat * (nmat + 1) if one_mat >= 0 else mpair[0]
            row = pair_row(ptab, r // nmat, r % nmat)
            for k in range(m):
                pair_contacts(g, o, S, k, row, dt)
        elif m > 0:
            for k in range(m):
                a = mpair[k] // nmat
                b = mpair[k] % nmat
                for r in range(N_PAIR_ROW):                     # (pair_row's order = column order)
                    g[(C_ROW + r) * S + k] = ptab[a, b, r]
            for k in range(m):
                pair_contacts(g, o, S, k, lane_pair_row(g, S, k), dt)
        # 3. results in entry order (walls computed here, one at a time)
        k = 0
        for e in range(e0, e1):
            while nbr_off[si + 1] <= e:
                si += 1
            i = si
            j = nbr_j[e]
            if j >= 0:
                if j < jlo or j >= jhi:                       # another call's
                    continue
                if k >= m or ent[k & (SIMD_PAIRS - 1)] != e:   # apart (history reset while gathering)
                    touch[e] = 0
                    continue
                kk = k & (SIMD_PAIRS - 1)
                put_contact(e, res, nbr_h, touch, o[R_F * S + kk], o[(R_F + 1) * S + kk], o[(R_F + 2) * S + kk],
                            o[R_C * S + kk], o[(R_C + 1) * S + kk], o[(R_C + 2) * S + kk], o[R_MR * S + kk],
                            o[R_H * S + kk], o[(R_H + 1) * S + kk], o[(R_H + 2) * S + kk])
                if o[R_OV * S + kk] > guard * min(rad[i], rad[j]):
                    overlap_error(c, e, i, j, blk_err)
                k += 1
            elif walls:
                q = -1 - j
                gap, nx, ny, nz = particle_wall_gap(i, q, x, rad, wkind, wp, wa, wr)
                if gap >= 0.0:
                    touch[e] = 0
                    if nbr_h[e, 0] != 0.0 or nbr_h[e, 1] != 0.0 or nbr_h[e, 2] != 0.0:
                        forget_history(e, nbr_h)
                    continue
                (Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, fel, mr) = wall_contact(
                    i, q, nx, ny, nz, gap, v, w, rad, mass, mat, wmat, wv, nbr_h[e, 0], nbr_h[e, 1], nbr_h[e, 2],
                    ptab, dt)
                put_contact(e, res, nbr_h, touch, Fx, Fy, Fz, Cx, Cy, Cz, mr, hx, hy, hz)
                wf_blk[c, q, 0] -= Fx
                wf_blk[c, q, 1] -= Fy
                wf_blk[c, q, 2] -= Fz
                if -gap > guard * rad[i]:
                    overlap_error(c, e, i, j, blk_err)


@parallel_kernel
def run_steps(nsteps, step0, P, NB, B, W, T, S, LOG, fp, ip, status):
    """Advance up to ``nsteps`` steps from global step ``step0``; return the steps completed.
    The arrays come in the named bundles of :mod:`dembpm.engine.state`."""
    x, v, w, f, t, rad = P.x, P.v, P.w, P.f, P.t, P.rad
    mass, inertia, mat, fixed, fext, pid = P.mass, P.inertia, P.mat, P.fixed, P.fext, P.pid
    nbr_off, nbr_j, nbr_h, xref, adj_off = NB.nbr_off, NB.nbr_j, NB.nbr_h, NB.xref, NB.adj_off
    adj_b, rev_off, rev, res, touch = NB.adj_b, NB.rev_off, NB.rev, NB.res, NB.touch
    bL, bR, btype, bd, bL0, bxi = B.bL, B.bR, B.btype, B.bd, B.bL0, B.bxi
    bMn, bMt, bep, bstate, bbreak, bevents = B.bMn, B.bMt, B.bep, B.bstate, B.bbreak, B.bevents
    bid, blk_bond_off, blk_broke, bres = B.bid, B.blk_bond_off, B.blk_broke, B.bres
    wkind, wp, wa, wr, wmat, st = W.wkind, W.wp, W.wa, W.wr, W.wmat, W.st
    sv, sn, wref, wv, wf_last, wf_sum = W.sv, W.sn, W.wref, W.wv, W.wf_last, W.wf_sum
    wf_blk = W.wf_blk
    btab, ptab = T.btab, T.ptab
    blk_err, blk_disp = S.blk_err, S.blk_disp

    n = x.shape[0]
    nw = wkind.shape[0]
    pb = ip[IP_PBLOCK]
    nblk = (n + pb - 1) // pb
    dt = fp[FP_DT]
    gx = fp[FP_GX]
    gy = fp[FP_GY]
    gz = fp[FP_GZ]
    skin = fp[FP_SKIN]
    guard = fp[FP_GUARD]
    lox, loy, loz = fp[FP_LO], fp[FP_LO + 1], fp[FP_LO + 2]
    hix, hiy, hiz = fp[FP_HI], fp[FP_HI + 1], fp[FP_HI + 2]
    seed = ip[IP_SEED]
    bonded_contacts = ip[IP_BONDED_CONTACTS] != 0
    remove_escaped = ip[IP_REMOVE_ESCAPED] != 0
    rolling_limit = ip[IP_ROLLING_LIMIT] != 0
    one_mat = ip[IP_ONE_MATERIAL]
    stages = ip[IP_STAGES]
    do_contacts = (stages & STAGE_CONTACTS) != 0
    do_bonds = (stages & STAGE_BONDS) != 0
    do_integrate = (stages & STAGE_INTEGRATE) != 0
    zero = np.int64(0)                       # typed values, not literals (see the sweep below)
    with_walls = np.bool_(True)
    no_walls = np.bool_(False)

    for s in range(nsteps):
        step = step0 + s
        time = step * dt
        h = 0.5 * dt if ip[IP_FIRST] != 0 else dt
        resume_mid = ip[IP_RESUME_MID] != 0
        ip[IP_RESUME_MID] = 0
        if not resume_mid:
            # 1. neighbour list
            if ip[IP_REBUILD] != 0:
                code, need = rebuild(P, NB, B, W, fp, ip)
                if code != ST_OK:
                    status[S_CODE] = code
                    status[S_STEP] = step
                    status[S_NEED] = need
                    return s
                ip[IP_REBUILD] = 0
                ip[IP_NREBUILD] += 1

            # wall velocities consistent with the half-step particle velocities
            tw = max(time - 0.5 * dt, 0.0)
            for k in range(nw):
                set_wall_velocity(k, wv, st, sv, sn, tw)

            # 2. the sweep.  Particle blocks are split into one contiguous range per thread.  An
            #    element (contact (i, j > i), bond (L, R > L)) belongs to the block of i (of L);
            #    it is "boundary" if j (R) lies in a later range.  (a) all boundary elements,
            #    in parallel; (b) each range in parallel, its blocks in order: the block's other
            #    elements, then its particles gather their loads and integrate.  No element of a
            #    later block reads an earlier block's particles (j > i), so each particle is
            #    integrated only after every element that reads it; each element writes only its
            #    own result slots, and each particle sums them in one fixed order
            #    (gather_loads): no result depends on the ranges or the thread count.
            for c in range(nblk):
                for k in range(nw):
                    wf_blk[c, k, 0] = 0.0
                    wf_blk[c, k, 1] = 0.0
                    wf_blk[c, k, 2] = 0.0
                blk_err[c, E_CODE] = ERR_NONE
                blk_broke[c] = 0
            nt = max(1, min(ip[IP_THREADS], nblk))
            nlead = ((nt - 1) * nblk) // nt              # blocks of the ranges before the last
            # (the arguments of contact_block and bond_block are typed alike at both call sites:
            #  the prange index converted, no literal 0 / True / False — each distinct argument
            #  type would compile another copy of them, ~20–40 s of cold compile each)
            for cq in prange(nlead):
                c = np.int64(cq)
                rg = (c * nt) // nblk                    # the block's range
                while ((rg + 1) * nblk) // nt <= c:
                    rg += 1
                hi = min(n, (((rg + 1) * nblk) // nt) * pb)   # first particle of the next range
                if do_contacts:
                    contact_block(c, c * pb, min(n, (c + 1) * pb), hi, n, no_walls, x, v, w, rad, mass, mat, nbr_off,
                                  nbr_j, nbr_h, res, touch, wkind, wp, wa, wr, wmat, wv, wf_blk, blk_err, ptab,
                                  one_mat, dt, guard)
                if do_bonds:
                    if bond_block(blk_bond_off[c], blk_bond_off[c + 1], hi, n, step, x, v, w, fixed, bL, bR, btype,
                                  bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak, bevents, bid, bres, btab, dt,
                                  seed) != 0:
                        blk_broke[c] = 1
            for rg in prange(nt):
                hi = min(n, (((rg + 1) * nblk) // nt) * pb)
                for c in range((rg * nblk) // nt, ((rg + 1) * nblk) // nt):
                    if do_contacts:
                        contact_block(c, c * pb, min(n, (c + 1) * pb), zero, hi, with_walls, x, v, w, rad, mass, mat,
                                      nbr_off, nbr_j, nbr_h, res, touch, wkind, wp, wa, wr, wmat, wv, wf_blk,
                                      blk_err, ptab, one_mat, dt, guard)
                    if do_bonds:
                        if bond_block(blk_bond_off[c], blk_bond_off[c + 1], zero, hi, step, x, v, w, fixed, bL, bR,
                                      btype, bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak, bevents, bid, bres, btab,
                                      dt, seed) != 0:
                            blk_broke[c] = 1
                    # the block's particles: gravity (÷ mass scaling), external load and the
                    # gathered loads; leapfrog (half kick on the very first step); stability
                    # and displacement checks
                    dmax = 0.0
                    blk_err[c, E_LEFT] = 0
                    for i in range(c * pb, min(n, (c + 1) * pb)):
                        fx, fy, fz = own_load(i, n, mass, fext, gx, gy, gz)
                        fx, fy, fz, tx, ty, tz, troll = gather_loads(i, fx, fy, fz, stages, nbr_off, nbr_j, res, touch,
                                                                     rev_off, rev, adj_off, adj_b, bL, bstate, bres,
                                                                     rad, w)
                        put_loads(i, f, t, fx, fy, fz, tx, ty, tz, troll)
                        check, d2 = integrate_particle(i, stages, h, dt, fx, fy, fz, tx, ty, tz, troll, x, v, w,
                                                       mass, inertia, fixed, rolling_limit, lox, loy, loz, hix, hiy,
                                                       hiz, xref)
                        if check == MOVED_NONFINITE:
                            if blk_err[c, E_CODE] == ERR_NONE or blk_err[c, E_CODE] == ERR_OVERLAP:
                                blk_err[c, E_CODE] = ERR_NAN
                                blk_err[c, E_I] = i
                                blk_err[c, E_J] = NO_PARTNER
                        elif check == MOVED_OUTSIDE:
                            if remove_escaped:                      # removed at the end of this step
                                fixed[i] = MOTION_LEAVING
                                blk_err[c, E_LEFT] += 1
                            elif blk_err[c, E_CODE] == ERR_NONE or blk_err[c, E_CODE] == ERR_OVERLAP:
                                blk_err[c, E_CODE] = ERR_DOMAIN
                                blk_err[c, E_I] = i
                                blk_err[c, E_J] = NO_PARTNER
                        if d2 > dmax:
                            dmax = d2
                    blk_disp[c] = dmax

            # 4. broken-bond log (serial, in bond order)
            any_broke = False
            for ch in range(blk_broke.shape[0]):
                if blk_broke[ch] != 0:
                    any_broke = True
                    break
            if any_broke:
                if not bonded_contacts:
                    ip[IP_REBUILD] = 1   # the freed pair must enter the contact list
                at = collect_breaks(step, 0, pid, B, LOG, status)
                if at >= 0:
                    status[S_CODE] = ST_LOG_FULL
                    status[S_STEP] = step
                    status[S_RESUME] = at
                    return s

        # 5. wall reactions (last value and running sum), serial over blocks
        for k in range(nw):
            sum_wall_blocks(k, k, 0, nblk, wf_blk, wf_last, wf_sum)

        ip[IP_FIRST] = 0

        # 7. walls move with their schedule (midpoint velocity of the step)
        half2 = 0.25 * skin * skin
        for k in range(nw):
            if move_wall(k, wp, wref, st, sv, sn, time + 0.5 * dt, dt, half2):
                ip[IP_REBUILD] = 1

        # 8. particles that left the domain: removed (serial, block order); their bonds break
        #    with cause "left domain" in the next bond stage
        if remove_escaped:
            for c in range(nblk if do_integrate else 0):
                if blk_err[c, E_LEFT] == 0:
                    continue
                for i in range(c * pb, min(n, (c + 1) * pb)):
                    if fixed[i] != MOTION_LEAVING:
                        continue
                    ke, px, py, pz = remove_particle(i, v, w, f, t, mass, inertia, fixed)
                    fp[FP_REMOVED_KE] += ke
                    fp[FP_REMOVED_P] += px
                    fp[FP_REMOVED_P + 1] += py
                    fp[FP_REMOVED_P + 2] += pz
                    status[S_NREMOVED] += 1
                ip[IP_REBUILD] = 1

        # 9. rebuild flag, instability
        err = ERR_NONE
        for c in range(nblk):
            if blk_disp[c] > half2:
                ip[IP_REBUILD] = 1
            if err == ERR_NONE and blk_err[c, E_CODE] != ERR_NONE:
                err = blk_err[c, E_CODE]
                status[S_I] = blk_err[c, E_I]
                status[S_J] = blk_err[c, E_J]
        if err != ERR_NONE:
            status[S_CODE] = ST_UNSTABLE
            status[S_CAUSE] = err
            status[S_STEP] = step
            return s + 1
    return nsteps
