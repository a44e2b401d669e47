"""Linked cells feeding a half Verlet list with a skin (theory.md (42)), and its partner index.

The Verlet list is a *half* list in CSR form: particle i holds the pairs (i, j) with j > i,
each with its tangential history; walls are entries too, encoded as j = −1 − wall.  Each pair
is computed once, its loads written to the entry's own result slots; each particle then
gathers the entries it owns (``nbr_off``) and those it is the partner of (the partner index
``rev_off``/``rev``, built here: entry indices ascending) — race-free and in a fixed order
(:func:`dembpm.engine.bodies.gather_loads`; the scan of one particle:
:func:`dembpm.engine.bodies.scan_particle`, shared with the CUDA backend).

Buffers are sized in Python.  :func:`rebuild` never writes past a buffer: it returns a
non-zero code and the size it needs, leaving the current list intact, and Python enlarges the
buffer and repeats (JAX MD's allocate/update split).  Tangential history survives a rebuild:
the non-zero histories are first copied to a compact "live" list, then looked up by pair
identity when the new list is filled.
"""
from numba import prange

from .._jit import kernel, parallel_kernel
from ..layout import FP_CELL, FP_LO, FP_SKIN, IP_BONDED_CONTACTS, IP_NCELL, ST_LIVE_OVERFLOW, ST_NBR_OVERFLOW, ST_OK
from .bodies import cell_index, scan_particle


@parallel_kernel
def rebuild(P, NB, B, W, fp, ip):
    """Rebuild the half Verlet list and its partner index (bundles of :mod:`dembpm.engine.state`).
    Returns (status code, needed size)."""
    x, rad, fixed = P.x, P.rad, P.fixed
    nbr_off, nbr_j, nbr_h, live_off, live_j, live_h = NB.nbr_off, NB.nbr_j, NB.nbr_h, NB.live_off, NB.live_j, NB.live_h
    cnt, cell_of, order, cell_start, xref, adj_off = NB.cnt, NB.cell_of, NB.order, NB.cell_start, NB.xref, NB.adj_off
    adj_b, rev_off, rev = NB.adj_b, NB.rev_off, NB.rev
    bL, bR, bstate = B.bL, B.bR, B.bstate
    wkind, wp, wa, wr, wref = W.wkind, W.wp, W.wa, W.wr, W.wref
    n = x.shape[0]
    nw = wkind.shape[0]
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
        cnt[i] = scan_particle(i, False, 0, x, rad, cell_start, order, lo, cell, nc, 0, skin, exclude_bonded,
                               adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr, 0, nw,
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
        scan_particle(i, True, nbr_off[i], x, rad, cell_start, order, lo, cell, nc, 0, skin, exclude_bonded,
                      adj_off, adj_b, bL, bR, bstate, fixed, wkind, wp, wa, wr, 0, nw,
                      nbr_j, nbr_h, live_off, live_j, live_h)
        xref[i, 0] = x[i, 0]
        xref[i, 1] = x[i, 1]
        xref[i, 2] = x[i, 2]
    for w in range(wp.shape[0]):
        wref[w, 0] = wp[w, 0]
        wref[w, 1] = wp[w, 1]
        wref[w, 2] = wp[w, 2]
    # 5. the partner index
    partners(nbr_off, nbr_j, rev_off, rev)
    return ST_OK, total


@kernel
def partners(nbr_off, nbr_j, rev_off, rev):
    """The partner index of a half list: for each particle j, the entries (i, j) of lower
    owners, entry indices ascending (``rev[rev_off[j]:rev_off[j + 1]]``).  Serial: the
    counting fill in entry order makes each particle's list ascending without a sort."""
    n = rev_off.shape[0] - 1
    total = nbr_off[n]
    for i in range(n + 1):
        rev_off[i] = 0
    for e in range(total):
        j = nbr_j[e]
        if j >= 0:
            rev_off[j + 1] += 1
    for i in range(n):
        rev_off[i + 1] += rev_off[i]
    for e in range(total):
        j = nbr_j[e]
        if j >= 0:
            rev[rev_off[j]] = e
            rev_off[j] += 1
    for i in range(n, 0, -1):
        rev_off[i] = rev_off[i - 1]
    rev_off[0] = 0


@kernel
def particle_bonds(bL, bR, n, off, adj):
    """Each particle's bonds, bond slots ascending (CSR: ``adj[off[p]:off[p + 1]]``; ``off``
    (n + 1), ``adj`` (2 bonds)); serial counting fill in slot order."""
    for p in range(n + 1):
        off[p] = 0
    for b in range(bL.shape[0]):
        off[bL[b] + 1] += 1
        off[bR[b] + 1] += 1
    for p in range(n):
        off[p + 1] += off[p]
    for b in range(bL.shape[0]):
        adj[off[bL[b]]] = b
        off[bL[b]] += 1
        adj[off[bR[b]]] = b
        off[bR[b]] += 1
    for p in range(n, 0, -1):
        off[p] = off[p - 1]
    off[0] = 0
