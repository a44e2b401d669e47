"""The buffers of a :class:`~dembpm.engine.simulation.Simulation`: what Python sizes for the
compiled code — the neighbour list and its per-entry slots, the cells, the break log — how it
allocates them, enlarges them when the compiled code reports an overflow (the allocate/update
split: the compiled code never writes past a buffer, it returns the size it needs), hands them
to the compiled code in named bundles (:mod:`dembpm.engine.state`) and counts their bytes.

:class:`Buffers` is a base class of :class:`~dembpm.engine.simulation.Simulation`, which holds
the arrays (``_x``, ``_nbr_j``, …); the accessors, the set-up and ``run`` are there."""
from __future__ import annotations

import logging

import numpy as np

from .. import layout as L
from .neighbor import partners
from .state import BlockResults, BondArrays, Bundles, ContactArrays, ParticleArrays, Tables, WallArrays

log = logging.getLogger("dembpm.engine.simulation")


class Buffers:
    """Allocation, growth, bundling and byte counts of a simulation's arrays."""

    def _alloc_buffers(self, ncell):
        """Neighbour-list (entries, their result slots, the partner index), cell and break-log
        buffers (enlarged on overflow)."""
        n = len(self._x)
        self._nbr_off = np.zeros(n + 1, dtype=np.int64)
        self._nbr_j = np.zeros(0, dtype=np.int32)
        self._nbr_h = np.zeros((0, 3))
        self._live_off = np.zeros(n + 1, dtype=np.int64)
        self._live_j = np.zeros(0, dtype=np.int32)
        self._live_h = np.zeros((0, 3))
        self._cnt = np.zeros(n, dtype=np.int32)
        self._cell_of = np.zeros(n, dtype=np.int32)
        self._order = np.zeros(n, dtype=np.int32)
        self._cell_start = np.zeros(int(np.prod(ncell)) + 1, dtype=np.int64)
        self._xref = self._x.copy()
        self._rev_off = np.zeros(n + 1, dtype=np.int64)
        self._entry_buffers(0)
        self._log_alloc(max(256, len(self._bL) // 64))

    def _n_particle_blocks(self) -> int:
        return (len(self._x) + self._pblock - 1) // self._pblock

    def _log_alloc(self, cap, keep=0):
        old = getattr(self, "_log", None)
        new = (np.zeros(cap, np.int64), np.zeros(cap, np.int32), np.zeros(cap, np.int32),
               np.zeros(cap, np.int32), np.zeros((cap, 3)), np.zeros(cap, np.int8), np.zeros(cap))
        if old is not None and keep:
            for a, b in zip(new, old):
                a[:keep] = b[:keep]
        self._log = new

    def _bundles(self):
        """The state arrays in the named bundles the compiled code takes (:mod:`dembpm.engine.state`)."""
        P = ParticleArrays(self._x, self._v, self._w, self._f, self._t, self._r, self._m, self._I, self._mat,
                           self._fixed, self._fext, self._pid)
        NB = ContactArrays(self._nbr_off, self._nbr_j, self._nbr_h, self._live_off, self._live_j, self._live_h,
                           self._cnt, self._cell_of, self._order, self._cell_start, self._xref, self._adj_off,
                           self._adj_b, self._rev_off, self._rev, self._res, self._touch)
        B = BondArrays(self._bL, self._bR, self._btype, self._bd, self._bL0, self._bxi, self._bMn, self._bMt,
                       self._bep, self._bstate, self._bbreak, self._bevents, self._bid, self._blk_bond_off,
                       self._blk_broke, self._bres)
        W = WallArrays(self._wkind, self._wp, self._wa, self._wr, self._wmat, self._st, self._sv, self._sn,
                       self._wref, self._wv, self._wf_last, self._wf_sum, self._wf_blk)
        T = Tables(self._btab, self._ptab)
        S = BlockResults(self._blk_err, self._blk_disp)
        return Bundles(P, NB, B, W, T, S)

    def _grow(self, name_j, name_h, need):
        cap = int(need * 1.1) + 64
        old_j, old_h = getattr(self, name_j), getattr(self, name_h)
        new_j = np.zeros(cap, dtype=np.int32)
        new_h = np.zeros((cap, 3))
        new_j[:old_j.shape[0]] = old_j
        new_h[:old_h.shape[0]] = old_h
        setattr(self, name_j, new_j)
        setattr(self, name_h, new_h)
        if name_j == "_nbr_j":
            self._entry_buffers(cap)
        log.debug("%s enlarged to %d entries", name_j.strip("_"), cap)

    def _entry_buffers(self, cap):
        """Per-entry buffers of the neighbour list, ``cap`` entries: result slots (``RC_*``), the
        in-contact flag, the partner index (contents valid after the next rebuild)."""
        self._res = np.zeros((cap, L.N_RC))
        self._touch = np.zeros(cap, dtype=np.int8)
        self._rev = np.zeros(cap, dtype=np.int32)

    def _replace_list(self, off, j, h):
        """The neighbour list replaced from outside the compiled loop (the CUDA backend's
        download: offsets ``off``, partners ``j``, histories ``h``): the per-entry buffers sized
        for it and its partner index rebuilt."""
        self._nbr_off[:] = off
        self._nbr_j = j
        self._nbr_h = h
        if self._res.shape[0] < self._nbr_j.shape[0]:
            self._entry_buffers(self._nbr_j.shape[0])
        partners(self._nbr_off, self._nbr_j, self._rev_off, self._rev)

    def _append_breaks(self, first_step, end_step, brec):
        """The bonds broken in steps ``first_step`` … ``end_step``-1 appended to the log in (step,
        bond slot) order — the CPU loop's —, their records (``RB_BREAK_*``) from ``brec`` (the
        bonds' result slots as a backend left them: the CUDA backend's download, the CPU batch's
        lanes)."""
        bb = self._bbreak
        sel = np.nonzero((self._bstate != L.CAUSE_NONE) & (bb >= first_step) & (bb < end_step))[0]
        if not len(sel):
            return
        sel = sel[np.lexsort((sel, bb[sel]))]
        rec = brec[sel]
        nlog = int(self._status[L.S_LOGN])
        need = nlog + len(sel)
        if need > self._log[0].shape[0]:
            self._log_alloc(max(2 * self._log[0].shape[0], need), keep=nlog)
        lstep, lbond, lL, lR, lpos, lcause, lstrain = self._log
        lstep[nlog:need] = bb[sel]
        lbond[nlog:need] = self._bid[sel]
        lL[nlog:need] = self._pid[self._bL[sel]]
        lR[nlog:need] = self._pid[self._bR[sel]]
        lpos[nlog:need] = rec[:, L.RB_BREAK_POS:L.RB_BREAK_POS + 3]
        lcause[nlog:need] = self._bstate[sel]
        lstrain[nlog:need] = rec[:, L.RB_BREAK_STRAIN]
        self._status[L.S_LOGN] = need

    def memory_bytes(self) -> dict:
        """Bytes held by the engine's arrays: particles, contact lists, bonds, walls."""
        part = sum(a.nbytes for a in (self._x, self._v, self._w, self._f, self._t, self._r, self._m, self._I,
                                      self._mat, self._fixed, self._fext, self._pid, self._xref, self._cnt,
                                      self._cell_of, self._order, self._nbr_off, self._live_off,
                                      self._blk_err, self._blk_disp, self._wf_blk, self._adj_off,
                                      self._perm, self._inv, self._rev_off))
        contacts = sum(a.nbytes for a in (self._nbr_j, self._nbr_h, self._live_j, self._live_h, self._cell_start,
                                          self._res, self._touch, self._rev))
        bonds = sum(a.nbytes for a in (self._bL, self._bR, self._btype, self._bd, self._bL0, self._bxi, self._bMn,
                                       self._bMt, self._bep, self._bstate, self._bbreak, self._bevents, self._bid,
                                       self._blk_bond_off, self._blk_broke, self._adj_b, self._bond_slot, self._bres))
        log_ = sum(a.nbytes for a in self._log)
        return dict(particles=part, contacts=contacts, bonds=bonds, log=log_,
                    total=part + contacts + bonds + log_)
