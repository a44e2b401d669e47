"""The contact stage of one particle block (CPU backend): :func:`contact_block` evaluates
:func:`~dembpm.physics.contact.contact_force` over sub-blocks of ``SIMD_PAIRS`` touching pairs
gathered into contiguous scratch rows, in a loop that LLVM vectorises across pairs (lanes =
pairs, per-lane IEEE arithmetic), then walks the entries in order writing each entry's loads to
its own result slots; the block's wall contacts and its wall reactions as well.  Called by the
sweep of :func:`dembpm.engine.kernels.run_steps` (stage 3)."""
import numpy as np

from .._jit import inline_kernel, kernel
from ..layout import E_CODE, E_ENTRY, E_I, E_J, ERR_NONE, ERR_OVERLAP, N_PAIR_COLUMNS, WALL_STOP, WALL_THROUGH
from .bodies import (PAIR_ROW_COLUMNS, forget_history, mark_through, pair_overlap_stops, pair_row, particle_wall_gap,
                     put_contact, separation, sphere_contact, wall_contact, wall_overlap)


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
def contact_block(c, i0, i1, jlo, jhi, walls, x, v, w, rad, mass, mat, fixed, nbr_off, nbr_j, nbr_h, res, touch,
                  wkind, wp, wa, wr, wmat, wv, wf_blk, blk_err, ptab, one_mat, dt, guard, policy):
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
    entry (whatever entries another call took first) — under the overlap ``policy``
    (:func:`~dembpm.engine.bodies.pair_overlap_stops`, :func:`~dembpm.engine.bodies.wall_overlap`):
    a particle pushed through a wall is marked in ``fixed`` (its own block's particle, so no
    other thread writes it) for removal at the end of the step."""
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
            mk = m & (SIMD_PAIRS - 1)                # = m (< SIMD_PAIRS); see NONNEG above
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
                if pair_overlap_stops(o[R_OV * S + kk], rad[i], rad[j], guard, policy):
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
                verdict = wall_overlap(gap, rad[i], guard, policy)
                if verdict == WALL_STOP:
                    overlap_error(c, e, i, j, blk_err)
                elif verdict == WALL_THROUGH:
                    mark_through(i, fixed)
