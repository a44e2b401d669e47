"""The CUDA backend: :class:`~dembpm.engine.simulation.Simulation` (``backend="cuda"``) hands
each stretch of steps between two outputs to :func:`run_steps`, which advances them on the GPU
with the kernels of :mod:`dembpm.engine.cuda_kernels` and leaves the simulation's host arrays
exactly as the CPU loop would: state, neighbour list with histories, bond state, walls,
parameters, status and the broken-bond log.

Between two outputs the state stays on the device; the host is entered once per step only to
launch that step's kernels and to read the step's two flags (rebuild, status) back — a few
bytes.  At the output the state comes back, so diagnostics, results, checkpoints and resume
are those of the CPU path unchanged.

One step on the device (launch order)::

    if rebuild flag:                        # neighbour list, on the device
        cell of each particle, counts       (integer atomics)
        exclusive scan -> cell starts; place; sort each cell ascending
        count entries per particle; scan -> offsets; total -> host (grow the buffers if short)
        fill entries (the CPU's order), carrying histories from the old list; swap old/new
        partner lists: count, scan, place, sort each ascending by entry
    contacts   one thread per entry  -> res[e], history in place, overlap error key
    bonds      one thread per bond   -> bres[b], state, break record
    particles  one thread per particle: gather (partner entries, own entries, bonds),
               kick, drift, NaN/domain/displacement checks; wall terms -> pwf[i]
    wall sums  one thread per (particle block, wall), slot order
    finish     one thread: wall reactions (block order), walls move, removals, first error,
               next step's wall velocities; flags -> ctl (read by the host)

Buffer overflow (neighbour entries) is found on the host right after the count, before the
list is touched: the buffers grow and the rebuild goes on — never silently.
"""
from __future__ import annotations

import numpy as np

from .. import layout as L


def unavailable_reason() -> str | None:
    """None if the CUDA backend can run here, else a one-line reason."""
    try:
        from numba import cuda
    except ImportError:
        return "backend 'cuda' needs numba-cuda: pip install \"dembpm[cuda]\""
    try:
        ok = cuda.is_available()
    except Exception as exc:          # a broken driver installation
        return f"backend 'cuda': the CUDA driver failed ({exc})"
    if not ok:
        return ("backend 'cuda': no CUDA GPU or driver found; use backend 'cpu' (or NUMBA_ENABLE_CUDASIM=1 "
                "to run the CUDA kernels in Numba's simulator)")
    return None


def particle_bonds(bL, bR, n):
    """CSR list of each particle's bonds, ascending bond slot: (offsets (n+1), bond slots)."""
    nb = bL.shape[0]
    ends = np.concatenate([bL, bR]).astype(np.int64)
    slots = np.concatenate([np.arange(nb), np.arange(nb)])
    o = np.lexsort((slots, ends))
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=off[1:])
    return off, slots[o].astype(np.int32)


class _Device:
    """The simulation's arrays on the device for one stretch of steps, and the step driver."""

    def __init__(self, sim):
        from numba import cuda

        from . import cuda_kernels as G
        self.cuda, self.G, self.sim = cuda, G, sim
        to = cuda.to_device
        self.n = n = sim.n_particles
        self.nb = sim.n_bonds
        self.nw = len(sim.walls)
        self.pblock = int(sim._pblock)
        self.npch = (n + self.pblock - 1) // self.pblock
        # state, properties, parameters
        self.x, self.v, self.w, self.f, self.t = (to(a) for a in (sim._x, sim._v, sim._w, sim._f, sim._t))
        self.rad, self.mass, self.inertia, self.mat = (to(a) for a in (sim._r, sim._m, sim._I, sim._mat))
        self.fixed, self.fext, self.xref = to(sim._fixed), to(sim._fext), to(sim._xref)
        self.fp, self.ip, self.status = to(sim._fp), to(sim._ip), to(sim._status)
        self.btab, self.ptab = to(sim._btab), to(sim._ptab)
        # walls
        self.wkind, self.wp, self.wa, self.wr, self.wmat = (to(a) for a in (sim._wkind, sim._wp, sim._wa, sim._wr,
                                                                             sim._wmat))
        self.st, self.sv, self.sn, self.wref, self.wv = (to(a) for a in (sim._st, sim._sv, sim._sn, sim._wref,
                                                                          sim._wv))
        self.wf_last, self.wf_sum = to(sim._wf_last), to(sim._wf_sum)
        self.pwf = cuda.device_array((n, self.nw, 3))
        self.wblk = cuda.device_array((self.npch, self.nw, 3))
        # bonds
        self.bonds = tuple(to(a) for a in (sim._bL, sim._bR, sim._btype, sim._bd, sim._bL0, sim._bxi, sim._bMn,
                                           sim._bMt, sim._bep, sim._bstate, sim._bbreak, sim._bevents, sim._bid))
        boff, badj = particle_bonds(sim._bL, sim._bR, n)
        self.badj_off, self.badj = to(boff), to(badj)
        self.adj_off, self.adj_b = to(sim._adj_off), to(sim._adj_b)
        self.bres = cuda.device_array((max(self.nb, 1), G.N_RB))
        self.brec = cuda.device_array((max(self.nb, 1), G.N_BR))
        # cells
        self.ncell = sim._cell_start.shape[0] - 1
        self.cell_of = cuda.device_array(n, np.int32)
        self.order = cuda.device_array(n, np.int32)
        self.cell_start = cuda.device_array(self.ncell + 1, np.int64)
        self.cell_cnt = cuda.device_array(self.ncell, np.int32)
        self.cnt = cuda.device_array(n, np.int32)
        # neighbour list (current and spare) and its per-entry buffers
        self.total = int(sim._nbr_off[n])
        cap = max(int(sim._nbr_j.shape[0]), 1)
        self.off, self.nj, self.nh = to(sim._nbr_off), to(_pad(sim._nbr_j, cap)), to(_pad(sim._nbr_h, cap))
        self.ni = cuda.device_array(cap, np.int32)
        self.spare = None
        self.roff = cuda.device_array(n + 1, np.int64)
        self.rcnt = cuda.device_array(n, np.int32)
        self._entry_buffers(cap)
        ctl = np.zeros(L.N_CTL, dtype=np.int64)
        ctl[L.G_ERRKEY] = L.NO_ERROR_KEY
        ctl[L.G_REBUILD] = sim._ip[L.IP_REBUILD]
        ctl[L.G_CODE] = sim._status[L.S_CODE]
        self.ctl = to(ctl)
        if self.total:
            G.k_owner[G.grid(n)](self.off, self.ni)
            self._partners()

    # ---------------------------------------------------------------- buffers
    def _entry_buffers(self, cap):
        cuda, G = self.cuda, self.G
        self.res = cuda.device_array((cap, G.N_RC))
        self.touch = cuda.device_array(cap, np.int8)
        self.rev = cuda.device_array(cap, np.int32)

    def _spare(self, need):
        """The spare list, large enough for ``need`` entries."""
        cuda = self.cuda
        if self.spare is None or self.spare[1].shape[0] < need:
            cap = max(int(need * 1.1) + 64 if need > self.nj.shape[0] else 0, self.nj.shape[0])
            off = cuda.device_array(self.n + 1, np.int64) if self.spare is None else self.spare[0]
            self.spare = (off, cuda.device_array(cap, np.int32), cuda.device_array((cap, 3)),
                          cuda.device_array(cap, np.int32))
        if self.res.shape[0] < need:
            self._entry_buffers(self.spare[1].shape[0])
        return self.spare

    def _scan(self, src, n, out):
        """out[0] = 0, out[k+1] = src[0] + … + src[k] on the device."""
        G = self.G
        nparts = min(1024, max(n, 1))
        chunk = (n + nparts - 1) // nparts if n else 1
        nparts = max(1, (n + chunk - 1) // chunk)
        part = self.cuda.device_array(nparts, np.int64)
        G.k_scan_parts[G.grid(nparts)](src, n, chunk, part)
        G.k_scan_top[1, 1](part)
        G.k_scan_out[G.grid(nparts)](src, n, chunk, part, out)

    def _partners(self):
        """For each particle, the entries it is the partner j of, ascending."""
        G, n = self.G, self.n
        G.k_fill[G.grid(n)](self.rcnt, 0)
        G.k_rev_count[G.grid(self.total)](self.nj, self.total, self.rcnt)
        self._scan(self.rcnt, n, self.roff)
        G.k_fill[G.grid(n)](self.rcnt, 0)
        G.k_rev_place[G.grid(self.total)](self.nj, self.total, self.roff, self.rcnt, self.rev)
        G.k_rev_sort[G.grid(n)](self.roff, self.rev)

    def rebuild(self):
        """The neighbour list on the device (see the module docstring)."""
        G, n = self.G, self.n
        b = self.bonds
        G.k_fill[G.grid(self.ncell)](self.cell_cnt, 0)
        G.k_cells[G.grid(n)](self.x, self.fp, self.ip, self.cell_of, self.cell_cnt)
        self._scan(self.cell_cnt, self.ncell, self.cell_start)
        G.k_fill[G.grid(self.ncell)](self.cell_cnt, 0)
        G.k_cell_place[G.grid(n)](self.cell_of, self.cell_start, self.cell_cnt, self.order)
        G.k_cell_sort[G.grid(self.ncell)](self.cell_start, self.order)
        common = (self.x, self.rad, self.fixed, self.cell_start, self.order, self.fp, self.ip, self.adj_off,
                  self.adj_b, b[0], b[1], b[9], self.wkind, self.wp, self.wa, self.wr, self.off, self.nj, self.nh)
        G.k_count[G.grid(n)](*common, self.cnt)
        noff = self._spare(0)[0]
        self._scan(self.cnt, n, noff)
        total = int(noff[n:n + 1].copy_to_host()[0])
        noff, nj, nh, ni = self._spare(total)                 # grown if short: never written past
        G.k_fill_list[G.grid(n)](*common, noff, nj, nh, ni, self.xref)
        self.spare = (self.off, self.nj, self.nh, self.ni)
        self.off, self.nj, self.nh, self.ni = noff, nj, nh, ni
        self.total = total
        if total:
            self._partners()
        G.k_rebuilt[1, 1](self.ip, self.wp, self.wref)

    # ---------------------------------------------------------------- steps
    def run(self, nsteps, step0):
        G, n, b = self.G, self.n, self.bonds
        stages = int(self.sim._ip[L.IP_STAGES])
        dt = float(self.sim._fp[L.FP_DT])
        seed = int(self.sim._ip[L.IP_SEED])
        G.k_wall_velocity[1, 1](step0, dt, self.st, self.sv, self.sn, self.wv)
        rebuild = self.sim._ip[L.IP_REBUILD] != 0
        for s in range(nsteps):
            step = step0 + s
            if rebuild:
                self.rebuild()
            if stages & L.STAGE_CONTACTS and self.total:
                G.k_contacts[G.grid(self.total)](self.total, self.ni, self.nj, self.nh, self.x, self.v, self.w,
                                                 self.rad, self.mass, self.mat, self.ptab, self.wkind, self.wp,
                                                 self.wa, self.wr, self.wmat, self.wv, self.fp, self.pblock,
                                                 self.res, self.touch, self.ctl)
            if stages & L.STAGE_BONDS and self.nb:
                G.k_bonds[G.grid(self.nb)](step, self.x, self.v, self.w, self.fixed, *b, self.btab, dt, seed,
                                           self.bres, self.brec, self.ctl)
            G.k_particles[G.grid(n)](stages, self.x, self.v, self.w, self.f, self.t, self.mass, self.inertia,
                                     self.fixed, self.fext, self.off, self.nj, self.res, self.touch, self.roff,
                                     self.rev, self.badj_off, self.badj, b[0], b[9], self.bres, self.pwf,
                                     self.xref, self.fp, self.ip, self.pblock, self.ctl)
            if self.nw:
                G.k_wall_blocks[G.grid(self.npch * self.nw)](self.pwf, self.pblock, self.wblk)
            G.k_finish[1, 1](step, self.x, self.v, self.w, self.f, self.t, self.mass, self.inertia, self.fixed,
                             self.ni, self.nj, self.wblk, self.st, self.sv, self.sn, self.wp, self.wref, self.wv,
                             self.wf_last, self.wf_sum, self.fp, self.ip, self.status, self.ctl)
            ctl = self.ctl.copy_to_host()
            if ctl[L.G_CODE] != L.ST_OK:
                break
            rebuild = ctl[L.G_REBUILD] != 0
        return int(self.ctl.copy_to_host()[L.G_DONE])

    # ---------------------------------------------------------------- back to the host
    def download(self, step0, done):
        sim, b = self.sim, self.bonds
        for dev, host in ((self.x, sim._x), (self.v, sim._v), (self.w, sim._w), (self.f, sim._f), (self.t, sim._t),
                          (self.fixed, sim._fixed), (self.xref, sim._xref), (self.fp, sim._fp), (self.ip, sim._ip),
                          (self.status, sim._status), (self.wp, sim._wp), (self.wv, sim._wv), (self.wref, sim._wref),
                          (self.wf_last, sim._wf_last), (self.wf_sum, sim._wf_sum), (self.off, sim._nbr_off)):
            dev.copy_to_host(host)
        for k, name in ((5, "_bxi"), (6, "_bMn"), (7, "_bMt"), (8, "_bep"), (9, "_bstate"), (10, "_bbreak"),
                        (11, "_bevents")):
            b[k].copy_to_host(getattr(sim, name))
        sim._nbr_j = self.nj.copy_to_host()
        sim._nbr_h = self.nh.copy_to_host()
        sim._ip[L.IP_NCOL] = 0                  # no block colouring of this list (the CPU loop rebuilds)
        self._log_breaks(step0, done)
        sim._device_bytes = self.memory()

    def _log_breaks(self, step0, done):
        """Append the bonds broken in these steps to the log, in (step, bond slot) order — the CPU's."""
        sim = self.sim
        bb = sim._bbreak
        sel = np.nonzero((sim._bstate != L.CAUSE_NONE) & (bb >= step0) & (bb < step0 + done))[0]
        if not len(sel):
            return
        sel = sel[np.lexsort((sel, bb[sel]))]
        rec = self.brec.copy_to_host()[sel]
        G = self.G
        nlog = int(sim._status[L.S_LOGN])
        need = nlog + len(sel)
        if need > sim._log[0].shape[0]:
            sim._log_alloc(max(2 * sim._log[0].shape[0], need), keep=nlog)
        lstep, lbond, lL, lR, lpos, lcause, lstrain = sim._log
        lstep[nlog:need] = bb[sel]
        lbond[nlog:need] = sim._bid[sel]
        lL[nlog:need] = sim._pid[sim._bL[sel]]
        lR[nlog:need] = sim._pid[sim._bR[sel]]
        lpos[nlog:need] = rec[:, G.BR_POS:G.BR_POS + 3]
        lcause[nlog:need] = sim._bstate[sel]
        lstrain[nlog:need] = rec[:, G.BR_STRAIN]
        sim._status[L.S_LOGN] = need

    def memory(self) -> dict:
        """Bytes of the device arrays, by what they scale with."""
        def size(*arrays):
            return int(sum(a.size * a.dtype.itemsize for a in arrays if a is not None))
        part = size(self.x, self.v, self.w, self.f, self.t, self.rad, self.mass, self.inertia, self.mat, self.fixed,
                    self.fext, self.xref, self.pwf, self.badj_off, self.adj_off, self.cell_of, self.order, self.cnt,
                    self.roff, self.rcnt, self.off)
        spare = self.spare or ()
        contacts = size(self.nj, self.nh, self.ni, self.res, self.touch, self.rev, self.cell_start, self.cell_cnt,
                        *spare)
        bonds = size(*self.bonds, self.badj, self.adj_b, self.bres, self.brec)
        return dict(particles=part, contacts=contacts, bonds=bonds, total=part + contacts + bonds)


def _pad(a, cap):
    if a.shape[0] >= cap:
        return a
    out = np.zeros((cap,) + a.shape[1:], dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


def run_steps(sim, nsteps: int) -> int:
    """Advance ``sim`` by up to ``nsteps`` steps on the GPU; return the steps completed (fewer
    only when the run became unstable: then the status holds the error, as on the CPU)."""
    step0 = int(sim.step)
    dev = _Device(sim)
    done = dev.run(nsteps, step0)
    dev.download(step0, done)
    return done
