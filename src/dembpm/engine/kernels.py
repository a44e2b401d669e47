"""The compiled time-step loop (CPU backend).

:func:`run_steps` advances the system by up to ``nsteps`` steps without returning to Python.
It returns early only when Python must act: a buffer is too small (neighbour list, live
history, break log), or the run became unstable.  The loop order of one step, numbered
as its stage helpers here, is :meth:`dembpm.engine.simulation.Simulation.run`'s pseudocode.  Every slot, column, code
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
:mod:`dembpm.engine.bodies` and shared with the CUDA kernels.  The CPU's own part: this module
(the step loop, its stage helpers, the block sweep, the per-block error reports, the break
log) and the vectorised element blocks, :mod:`dembpm.engine.contact_block` and
:mod:`dembpm.engine.bond_block`.
"""
import numpy as np
from numba import prange

from .._jit import inline_kernel, kernel, parallel_kernel
from ..layout import (CAUSE_NONE, E_CODE, E_I, E_J, E_LEFT, ERR_DOMAIN, ERR_NAN, ERR_NONE, ERR_OVERLAP, FP_DT,
                      FP_GUARD, FP_GX, FP_GY, FP_GZ, FP_HI, FP_LO, FP_REMOVED_KE, FP_REMOVED_P, FP_SKIN,
                      IP_BONDED_CONTACTS, IP_FIRST, IP_NREBUILD, IP_ONE_MATERIAL, IP_OVERLAP_POLICY, IP_PBLOCK,
                      IP_REBUILD, IP_REMOVE_ESCAPED, IP_RESUME_MID, IP_ROLLING_LIMIT, IP_SEED, IP_STAGES, IP_THREADS,
                      MOTION_LEAVING, MOTION_THROUGH, MOVED_NONFINITE, MOVED_OUTSIDE, NO_PARTNER, RB_BREAK_POS,
                      RB_BREAK_STRAIN, S_CAUSE, S_CODE, S_I, S_J, S_LOGN, S_NEED, S_NREMOVED, S_NTHROUGH, S_RESUME,
                      S_STEP, STAGE_BONDS, STAGE_CONTACTS, STAGE_INTEGRATE, ST_LOG_FULL, ST_OK, ST_UNSTABLE)
from .bodies import (gather_loads, integrate_particle, move_wall, own_load, put_loads, remove_particle,
                     set_wall_velocity, sum_wall_blocks)
from .bond_block import bond_block
from .contact_block import contact_block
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


# ---------------------------------------------------------------- the stages of one step
# Each stage of the step (numbered as in Simulation.run's pseudocode) is a helper inlined into
# run_steps; the sweep's parallel loops (stage 3) stay in run_steps itself.
@inline_kernel
def start_sweep(time, dt, nblk, W, blk_err, blk_broke):
    """Stage 2: the walls' velocities v_w(t − dt/2) (consistent with the particles' half-step
    velocities), and the per-block partial results of the sweep cleared."""
    nw = W.wkind.shape[0]
    tw = max(time - 0.5 * dt, 0.0)
    for k in range(nw):
        set_wall_velocity(k, W.wv, W.st, W.sv, W.sn, tw)
    for c in range(nblk):
        for k in range(nw):
            W.wf_blk[c, k, 0] = 0.0
            W.wf_blk[c, k, 1] = 0.0
            W.wf_blk[c, k, 2] = 0.0
        blk_err[c, E_CODE] = ERR_NONE
        blk_broke[c] = 0


@inline_kernel
def integrate_block(c, n, pb, kick, g, box, x, v, w, f, t, rad, mass, inertia, fixed, fext, nbr_off, nbr_j, res,
                    touch, rev_off, rev, adj_off, adj_b, bL, bstate, bres, xref, blk_err):
    """Stage 3(b), the end of block c: each of its particles gathers its loads (gravity ÷ mass
    scaling, external load, its elements' result slots), takes its leapfrog step (half kick on
    the very first step) and its checks — NaN/Inf (an error), pushed through a wall (marked by
    the contact stage: removed at the end of the step), outside the domain (removed at the end
    of the step, or an error).  ``kick`` = (stages, h, dt, remove_escaped,
    rolling_limit), ``g``: gravity (3), ``box``: the domain's low and high corners (6).  Returns
    the block's largest squared displacement since the last rebuild.

    It runs inside the sweep's parallel loop, so it takes every array as an argument (the
    locals of run_steps, unpacked once outside the loop), not through the bundles: a bundle's
    field read there is a new reference on every access (reference-count traffic in the
    particle loop: 2.5× its time, measured), and Numba's parallel-loop analysis drops stores
    into an array reached only through a bundle's field.  (At most 30 arguments: beyond that
    CPython passes them as a tuple, which Numba's inliner rejects.)"""
    stages, h, dt, remove_escaped, rolling_limit = kick
    dmax = 0.0
    blk_err[c, E_LEFT] = 0
    for i in range(c * pb, min(n, (c + 1) * pb)):
        fx, fy, fz = own_load(i, n, mass, fext, g[0], g[1], g[2])
        fx, fy, fz, tx, ty, tz, troll = gather_loads(i, fx, fy, fz, stages, nbr_off, nbr_j, res, touch, rev_off, rev,
                                                     adj_off, adj_b, bL, bstate, bres, rad, w)
        put_loads(i, f, t, fx, fy, fz, tx, ty, tz, troll)
        check, d2 = integrate_particle(i, stages, h, dt, fx, fy, fz, tx, ty, tz, troll, x, v, w, mass, inertia,
                                       fixed, rolling_limit, box[0], box[1], box[2], box[3], box[4], box[5], xref)
        if check == MOVED_NONFINITE:
            if blk_err[c, E_CODE] == ERR_NONE or blk_err[c, E_CODE] == ERR_OVERLAP:
                blk_err[c, E_CODE] = ERR_NAN
                blk_err[c, E_I] = i
                blk_err[c, E_J] = NO_PARTNER
        elif fixed[i] == MOTION_THROUGH:            # pushed through a wall (contact stage): removed in stage 7
            blk_err[c, E_LEFT] += 1
        elif check == MOVED_OUTSIDE:
            if remove_escaped:                      # removed at the end of this step (stage 7)
                fixed[i] = MOTION_LEAVING
                blk_err[c, E_LEFT] += 1
            elif blk_err[c, E_CODE] == ERR_NONE or blk_err[c, E_CODE] == ERR_OVERLAP:
                blk_err[c, E_CODE] = ERR_DOMAIN
                blk_err[c, E_I] = i
                blk_err[c, E_J] = NO_PARTNER
        if d2 > dmax:
            dmax = d2
    return dmax


@inline_kernel
def log_breaks(step, bonded_contacts, pid, B, LOG, ip, status):
    """Stage 4: the bonds broken in this step into the log (serial, bond order); a freed pair
    must enter the contact list (rebuild) when bonded contacts are off.  Returns -1, or the
    bond index where the log became full."""
    any_broke = False
    for ch in range(B.blk_broke.shape[0]):
        if B.blk_broke[ch] != 0:
            any_broke = True
            break
    if not any_broke:
        return -1
    if not bonded_contacts:
        ip[IP_REBUILD] = 1
    return collect_breaks(step, 0, pid, B, LOG, status)


@inline_kernel
def sum_walls(nblk, W):
    """Stage 5: each wall's reaction, its per-block partials summed in block order (last value
    and running sum over the output interval)."""
    for k in range(W.wkind.shape[0]):
        sum_wall_blocks(k, k, 0, nblk, W.wf_blk, W.wf_last, W.wf_sum)


@inline_kernel
def move_walls(time, dt, half2, W, ip):
    """Stage 6: the walls move with their schedule (midpoint velocity of the step); one that has
    moved more than skin/2 since the last rebuild sets the rebuild flag."""
    for k in range(W.wkind.shape[0]):
        if move_wall(k, W.wp, W.wref, W.st, W.sv, W.sn, time + 0.5 * dt, dt, half2):
            ip[IP_REBUILD] = 1


@inline_kernel
def remove_leaving(nblk, n, pb, P, blk_err, fp, ip, status):
    """Stage 7: the particles that left the domain or were pushed through a wall in this step
    are removed (serial, block order): their kinetic energy and momentum booked, rebuild; their
    bonds break with cause "left domain" in the next bond stage."""
    for c in range(nblk):
        if blk_err[c, E_LEFT] == 0:
            continue
        for i in range(c * pb, min(n, (c + 1) * pb)):
            if P.fixed[i] != MOTION_LEAVING and P.fixed[i] != MOTION_THROUGH:
                continue
            if P.fixed[i] == MOTION_THROUGH:
                status[S_NTHROUGH] += 1
            ke, px, py, pz = remove_particle(i, P.v, P.w, P.f, P.t, P.mass, P.inertia, P.fixed)
            fp[FP_REMOVED_KE] += ke
            fp[FP_REMOVED_P] += px
            fp[FP_REMOVED_P + 1] += py
            fp[FP_REMOVED_P + 2] += pz
            status[S_NREMOVED] += 1
        ip[IP_REBUILD] = 1


@inline_kernel
def check_blocks(step, nblk, half2, blk_err, blk_disp, ip, status):
    """Stage 8: the rebuild flag from the blocks' displacements; the first block's error in
    block order, if any, into ``status`` (unstable).  Returns True if the run must stop."""
    err = ERR_NONE
    for c in range(nblk):
        if blk_disp[c] > half2:
            ip[IP_REBUILD] = 1
        if err == ERR_NONE and blk_err[c, E_CODE] != ERR_NONE:
            err = blk_err[c, E_CODE]
            status[S_I] = blk_err[c, E_I]
            status[S_J] = blk_err[c, E_J]
    if err == ERR_NONE:
        return False
    status[S_CODE] = ST_UNSTABLE
    status[S_CAUSE] = err
    status[S_STEP] = step
    return True


@parallel_kernel
def run_steps(nsteps, step0, P, NB, B, W, T, S, LOG, fp, ip, status):
    """Advance up to ``nsteps`` steps from global step ``step0``; return the steps completed.
    The arrays come in the named bundles of :mod:`dembpm.engine.state`.  The loop runs the
    stages of :meth:`dembpm.engine.simulation.Simulation.run`'s pseudocode, numbered as there:
    1 ``rebuild``, 2 :func:`start_sweep`, 3 the sweep (here: :func:`contact_block`,
    :func:`bond_block`, :func:`integrate_block`), 4 :func:`log_breaks`, 5 :func:`sum_walls`,
    6 :func:`move_walls`, 7 :func:`remove_leaving`, 8 :func:`check_blocks`."""
    # the arrays the sweep (stage 3) takes, by name: unpacked here, outside its parallel loops
    # (see integrate_block)
    x, v, w, f, t, rad = P.x, P.v, P.w, P.f, P.t, P.rad
    mass, inertia, mat, fixed, fext, pid = P.mass, P.inertia, P.mat, P.fixed, P.fext, P.pid
    nbr_off, nbr_j, nbr_h, res, touch, xref = NB.nbr_off, NB.nbr_j, NB.nbr_h, NB.res, NB.touch, NB.xref
    rev_off, rev, adj_off, adj_b = NB.rev_off, NB.rev, NB.adj_off, NB.adj_b
    bL, bR, btype, bd, bL0, bxi = B.bL, B.bR, B.btype, B.bd, B.bL0, B.bxi
    bMn, bMt, bep, bstate, bbreak, bevents = B.bMn, B.bMt, B.bep, B.bstate, B.bbreak, B.bevents
    bid, blk_bond_off, blk_broke, bres = B.bid, B.blk_bond_off, B.blk_broke, B.bres
    wkind, wp, wa, wr, wmat, wv, wf_blk = W.wkind, W.wp, W.wa, W.wr, W.wmat, W.wv, W.wf_blk
    btab, ptab = T.btab, T.ptab
    blk_err, blk_disp = S.blk_err, S.blk_disp

    n = x.shape[0]
    pb = ip[IP_PBLOCK]
    nblk = (n + pb - 1) // pb
    dt = fp[FP_DT]
    grav = (fp[FP_GX], fp[FP_GY], fp[FP_GZ])
    skin = fp[FP_SKIN]
    guard = fp[FP_GUARD]
    box = (fp[FP_LO], fp[FP_LO + 1], fp[FP_LO + 2], fp[FP_HI], fp[FP_HI + 1], fp[FP_HI + 2])
    seed = ip[IP_SEED]
    bonded_contacts = ip[IP_BONDED_CONTACTS] != 0
    remove_escaped = ip[IP_REMOVE_ESCAPED] != 0
    rolling_limit = ip[IP_ROLLING_LIMIT] != 0
    one_mat = ip[IP_ONE_MATERIAL]
    policy = ip[IP_OVERLAP_POLICY]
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
        kick = (stages, h, dt, remove_escaped, rolling_limit)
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

            # 2. wall velocities, block partials cleared
            start_sweep(time, dt, nblk, W, blk_err, blk_broke)

            # 3. the sweep.  Particle blocks are split into one contiguous range per thread.  An
            #    element (contact (i, j > i), bond (L, R > L)) belongs to the block of i (of L);
            #    it is "boundary" if j (R) lies in a later range.  (a) all boundary elements,
            #    in parallel; (b) each range in parallel, its blocks in order: the block's other
            #    elements, then its particles gather their loads and integrate.  No element of a
            #    later block reads an earlier block's particles (j > i), so each particle is
            #    integrated only after every element that reads it; each element writes only its
            #    own result slots, and each particle sums them in one fixed order
            #    (gather_loads): no result depends on the ranges or the thread count.
            nt = max(1, min(ip[IP_THREADS], nblk))
            nlead = ((nt - 1) * nblk) // nt              # blocks of the ranges before the last
            # (the arguments of contact_block and bond_block are typed alike at both call sites:
            #  the prange index converted, no literal 0 / True / False — each distinct argument
            #  type would compile another copy of them, ~20–40 s of cold compile each)
            for cq in prange(nlead):                     # (a)
                c = np.int64(cq)
                rg = (c * nt) // nblk                    # the block's range
                while ((rg + 1) * nblk) // nt <= c:
                    rg += 1
                hi = min(n, (((rg + 1) * nblk) // nt) * pb)   # first particle of the next range
                if do_contacts:
                    contact_block(c, c * pb, min(n, (c + 1) * pb), hi, n, no_walls, x, v, w, rad, mass, mat, fixed,
                                  nbr_off, nbr_j, nbr_h, res, touch, wkind, wp, wa, wr, wmat, wv, wf_blk, blk_err,
                                  ptab, one_mat, dt, guard, policy)
                if do_bonds:
                    if bond_block(blk_bond_off[c], blk_bond_off[c + 1], hi, n, step, x, v, w, fixed, bL, bR, btype,
                                  bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak, bevents, bid, bres, btab, dt,
                                  seed) != 0:
                        blk_broke[c] = 1
            for rg in prange(nt):                        # (b)
                hi = min(n, (((rg + 1) * nblk) // nt) * pb)
                for c in range((rg * nblk) // nt, ((rg + 1) * nblk) // nt):
                    if do_contacts:
                        contact_block(c, c * pb, min(n, (c + 1) * pb), zero, hi, with_walls, x, v, w, rad, mass, mat,
                                      fixed, nbr_off, nbr_j, nbr_h, res, touch, wkind, wp, wa, wr, wmat, wv, wf_blk,
                                      blk_err, ptab, one_mat, dt, guard, policy)
                    if do_bonds:
                        if bond_block(blk_bond_off[c], blk_bond_off[c + 1], zero, hi, step, x, v, w, fixed, bL, bR,
                                      btype, bd, bL0, bxi, bMn, bMt, bep, bstate, bbreak, bevents, bid, bres, btab,
                                      dt, seed) != 0:
                            blk_broke[c] = 1
                    blk_disp[c] = integrate_block(c, n, pb, kick, grav, box, x, v, w, f, t, rad, mass, inertia,
                                                  fixed, fext, nbr_off, nbr_j, res, touch, rev_off, rev, adj_off,
                                                  adj_b, bL, bstate, bres, xref, blk_err)

            # 4. broken-bond log
            at = log_breaks(step, bonded_contacts, pid, B, LOG, ip, status)
            if at >= 0:
                status[S_CODE] = ST_LOG_FULL
                status[S_STEP] = step
                status[S_RESUME] = at
                return s

        # 5. wall reactions
        sum_walls(nblk, W)
        ip[IP_FIRST] = 0

        # 6. walls move
        half2 = 0.25 * skin * skin
        move_walls(time, dt, half2, W, ip)

        # 7. particles that left the domain or were pushed through a wall: removed
        if do_integrate:
            remove_leaving(nblk, n, pb, P, blk_err, fp, ip, status)

        # 8. rebuild flag, instability
        if check_blocks(step, nblk, half2, blk_err, blk_disp, ip, status):
            return s + 1
    return nsteps
