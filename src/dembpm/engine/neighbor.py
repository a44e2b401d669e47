"""Linked cells feeding a half Verlet list with a skin (theory.md (42)), and block colouring.

The Verlet list is a *half* list in CSR form: particle i holds the pairs (i, j) with j > i,
each with its tangential history; walls are entries too, encoded as j = −1 − wall.  Each pair
is computed once and its force added to both particles.  To make that race-free and
deterministic the particles are cut into fixed blocks of consecutive indices, and the blocks
are coloured (:func:`color_contact_blocks`) so that blocks of one colour touch no common
particle; colours run one after another, the blocks of a colour in parallel, each block
serially.  Bonds use the same scheme with blocks of consecutive bonds
(:func:`color_bond_blocks`).

Buffers are sized in Python.  :func:`rebuild` never writes past a buffer: it returns a
non-zero code and the size it needs, leaving the current list intact, and Python enlarges the
buffer and repeats (JAX MD's allocate/update split).  Tangential history survives a rebuild:
the non-zero histories are first copied to a compact "live" list, then looked up by pair
identity when the new list is filled.
"""
import math

import numpy as np
from numba import prange

from .._jit import inline_kernel, kernel, parallel_kernel
from ..layout import (CAUSE_NONE, MOTION_REMOVED, FP_CELL, FP_LO, FP_SKIN, IP_BONDED_CONTACTS, IP_NCELL, IP_NCOL, IP_PBLOCK, MAX_COLORS,
                      ST_COLOR_FAIL, ST_LIVE_OVERFLOW, ST_NBR_OVERFLOW, ST_OK)
from ..physics.walls import wall_gap


@inline_kernel
def cell_index(x, y, z, lo, cell, nc):
    cx = int(math.floor((x - lo[0]) / cell[0]))
    cy = int(math.floor((y - lo[1]) / cell[1]))
    cz = int(math.floor((z - lo[2]) / cell[2]))
    cx = min(max(cx, 0), nc[0] - 1)
    cy = min(max(cy, 0), nc[1] - 1)
    cz = min(max(cz, 0), nc[2] - 1)
    return cx, cy, cz


@inline_kernel
def bonded_active(i, j, adj_off, adj_b, bL, bR, bstate):
    for q in range(adj_off[i], adj_off[i + 1]):
        b = adj_b[q]
        if bstate[b] == CAUSE_NONE and (bL[b] == j or bR[b] == j):
            return True
    return False


@inline_kernel
def _scan(i, fill, start, x, rad, cell_start, order, lo, cell, nc, skin, exclude_bonded,
          adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr,
          nbr_j, nbr_h, live_off, live_j, live_h):
    """Count (fill = False) or write (fill = True, from index start) the entries of particle i
    (none for a removed particle, and none with one)."""
    if fixed[i] == MOTION_REMOVED:
        return 0
    xi = x[i, 0]
    yi = x[i, 1]
    zi = x[i, 2]
    ri = rad[i]
    cx, cy, cz = cell_index(xi, yi, zi, lo, cell, nc)
    k = start
    for dz in range(-1, 2):
        qz = cz + dz
        if qz < 0 or qz >= nc[2]:
            continue
        for dy in range(-1, 2):
            qy = cy + dy
            if qy < 0 or qy >= nc[1]:
                continue
            for dx in range(-1, 2):
                qx = cx + dx
                if qx < 0 or qx >= nc[0]:
                    continue
                c = (qz * nc[1] + qy) * nc[0] + qx
                for q in range(cell_start[c], cell_start[c + 1]):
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
                        _put(k, i, j, nbr_j, nbr_h, live_off, live_j, live_h)
                    k += 1
    for w in range(wkind.shape[0]):
        gap, nx, ny, nz = wall_gap(wkind[w], wp[w, 0], wp[w, 1], wp[w, 2], wa[w, 0], wa[w, 1], wa[w, 2],
                                   wr[w], xi, yi, zi, ri)
        if gap < skin:
            if fill:
                _put(k, i, -1 - w, nbr_j, nbr_h, live_off, live_j, live_h)
            k += 1
    return k - start


@inline_kernel
def _put(k, i, j, nbr_j, nbr_h, live_off, live_j, live_h):
    nbr_j[k] = j
    h0 = 0.0
    h1 = 0.0
    h2 = 0.0
    for q in range(live_off[i], live_off[i + 1]):
        if live_j[q] == j:
            h0 = live_h[q, 0]
            h1 = live_h[q, 1]
            h2 = live_h[q, 2]
            break
    nbr_h[k, 0] = h0
    nbr_h[k, 1] = h1
    nbr_h[k, 2] = h2


@parallel_kernel
def rebuild(x, rad, NB, bonds, walls, fp, ip):
    """Rebuild the half Verlet list and colour its blocks. Returns (status code, needed size)."""
    (nbr_off, nbr_j, nbr_h, live_off, live_j, live_h, cnt, cell_of, order, cell_start, xref,
     adj_off, adj_b, used, color_of, color_off, color_blocks) = NB
    bL, bR, bstate, fixed = bonds
    wkind, wp, wa, wr, wref = walls
    n = x.shape[0]
    skin = fp[FP_SKIN]
    lo = fp[FP_LO:FP_LO + 3]
    cell = fp[FP_CELL:FP_CELL + 3]
    nc = ip[IP_NCELL:IP_NCELL + 3]
    exclude_bonded = ip[IP_BONDED_CONTACTS] == 0

    # 1. keep the non-zero tangential histories (pair identity -> history)
    for i in prange(n):
        c = 0
        for e in range(nbr_off[i], nbr_off[i + 1]):
            if nbr_h[e, 0] != 0.0 or nbr_h[e, 1] != 0.0 or nbr_h[e, 2] != 0.0:
                c += 1
        cnt[i] = c
    live_off[0] = 0
    for i in range(n):
        live_off[i + 1] = live_off[i] + cnt[i]
    if live_off[n] > live_j.shape[0]:
        return ST_LIVE_OVERFLOW, live_off[n]
    for i in prange(n):
        q = live_off[i]
        for e in range(nbr_off[i], nbr_off[i + 1]):
            if nbr_h[e, 0] != 0.0 or nbr_h[e, 1] != 0.0 or nbr_h[e, 2] != 0.0:
                live_j[q] = nbr_j[e]
                live_h[q, 0] = nbr_h[e, 0]
                live_h[q, 1] = nbr_h[e, 1]
                live_h[q, 2] = nbr_h[e, 2]
                q += 1

    # 2. linked cells: counting sort of particles by cell (serial, stable)
    ncell = cell_start.shape[0] - 1
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        cx, cy, cz = cell_index(x[i, 0], x[i, 1], x[i, 2], lo, cell, nc)
        c = (cz * nc[1] + cy) * nc[0] + cx
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    for i in range(n):
        c = cell_of[i]
        order[cell_start[c]] = i
        cell_start[c] += 1
    for c in range(ncell, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0

    # 3. count entries; check capacity before touching the current list
    for i in prange(n):
        cnt[i] = _scan(i, False, 0, x, rad, cell_start, order, lo, cell, nc, skin, exclude_bonded,
                       adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr,
                       nbr_j, nbr_h, live_off, live_j, live_h)
    total = 0
    for i in range(n):
        total += cnt[i]
    if total > nbr_j.shape[0]:
        return ST_NBR_OVERFLOW, total
    nbr_off[0] = 0
    for i in range(n):
        nbr_off[i + 1] = nbr_off[i] + cnt[i]

    # 4. fill, carrying history by pair identity
    for i in prange(n):
        _scan(i, True, nbr_off[i], x, rad, cell_start, order, lo, cell, nc, skin, exclude_bonded,
              adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr,
              nbr_j, nbr_h, live_off, live_j, live_h)
        xref[i, 0] = x[i, 0]
        xref[i, 1] = x[i, 1]
        xref[i, 2] = x[i, 2]
    for w in range(wp.shape[0]):
        wref[w, 0] = wp[w, 0]
        wref[w, 1] = wp[w, 1]
        wref[w, 2] = wp[w, 2]
    # 5. colour the particle blocks for race-free scatter of pair forces
    ncol = color_contact_blocks(nbr_off, nbr_j, ip[IP_PBLOCK], used, color_of, color_off, color_blocks)
    if ncol < 0:
        return ST_COLOR_FAIL, 0
    ip[IP_NCOL] = ncol
    return ST_OK, total


@kernel
def _first_free(mask):
    for bit in range(MAX_COLORS):
        if (mask >> np.uint64(bit)) & np.uint64(1) == np.uint64(0):
            return bit
    return -1


@kernel
def color_contact_blocks(nbr_off, nbr_j, block_size, used, color_of, color_off, color_blocks):
    """Greedy colouring of particle blocks [k·block_size, (k+1)·block_size): a block touches its
    particles and their partners j.  ``used`` (n, uint64) is scratch.  Fills color_off /
    color_blocks (blocks grouped by colour, ascending) and returns the number of colours, or
    -1 if MAX_COLORS colours do not suffice."""
    n = used.shape[0]
    nblk = color_of.shape[0]
    one = np.uint64(1)
    for i in range(n):
        used[i] = np.uint64(0)
    ncol = 0
    for k in range(nblk):
        m = np.uint64(0)
        for i in range(k * block_size, min(n, (k + 1) * block_size)):
            m |= used[i]
            for e in range(nbr_off[i], nbr_off[i + 1]):
                j = nbr_j[e]
                if j >= 0:
                    m |= used[j]
        c = _first_free(m)
        if c < 0:
            return -1
        color_of[k] = c
        bit = one << np.uint64(c)
        for i in range(k * block_size, min(n, (k + 1) * block_size)):
            used[i] |= bit
            for e in range(nbr_off[i], nbr_off[i + 1]):
                j = nbr_j[e]
                if j >= 0:
                    used[j] |= bit
        if c + 1 > ncol:
            ncol = c + 1
    _group_by_color(color_of, ncol, color_off, color_blocks)
    return ncol


@kernel
def _group_by_color(color_of, ncol, color_off, color_blocks):
    for c in range(ncol + 1):
        color_off[c] = 0
    for k in range(color_of.shape[0]):
        color_off[color_of[k] + 1] += 1
    for c in range(ncol):
        color_off[c + 1] += color_off[c]
    q = 0
    for c in range(ncol):
        for k in range(color_of.shape[0]):
            if color_of[k] == c:
                color_blocks[q] = k
                q += 1


@kernel
def color_bond_blocks(bL, bR, block_start, n):
    """Greedy colouring of bond blocks [block_start[k], block_start[k+1]): blocks of one colour
    share no particle. Returns the colour of each block (-1 everywhere if MAX_COLORS do not suffice)."""
    nblk = block_start.shape[0] - 1
    used = np.zeros(n, dtype=np.uint64)
    col = np.empty(nblk, dtype=np.int64)
    one = np.uint64(1)
    for k in range(nblk):
        m = np.uint64(0)
        for b in range(block_start[k], block_start[k + 1]):
            m |= used[bL[b]] | used[bR[b]]
        c = _first_free(m)
        if c < 0:
            col[:] = -1
            return col
        col[k] = c
        bit = one << np.uint64(c)
        for b in range(block_start[k], block_start[k + 1]):
            used[bL[b]] |= bit
            used[bR[b]] |= bit
    return col
