"""The bond stage of one particle block (CPU backend): :func:`bond_block` evaluates
:func:`~dembpm.physics.bond.bond_step` over sub-blocks of ``SIMD_BONDS`` active bonds gathered
into contiguous scratch rows, in a loop that LLVM vectorises across bonds (lanes = bonds,
per-lane IEEE arithmetic), and writes each bond's loads to its own result slots.  Called by
the sweep of :func:`dembpm.engine.kernels.run_steps` (stage 3)."""
import numpy as np

from .._jit import inline_kernel, kernel
from ..layout import (CAUSE_DRAW_DUE, CAUSE_LEFT_DOMAIN, CAUSE_NONE, MICRO_CRACKING, MOTION_REMOVED, N_TYPE_COLUMNS,
                      T_E, T_EPS_B, T_EPS_BC, T_G, T_LAW, T_SHEAR, T_SIG_MAX, T_SIG_Y, T_SIG_YC, T_TAU_MAX, T_W)
from ..physics.bond import bond_step
from .bodies import break_record, put_bond, put_bond_loads, type_row


#: bonds per vector sub-block of :func:`bond_block` (a power of two: NONNEG, contact_block.py)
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
