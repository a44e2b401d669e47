"""The CUDA backend: :class:`~dembpm.engine.simulation.Simulation` (``backend="cuda"``) hands
each stretch of steps between two outputs to :func:`run_steps`, which advances them on the GPU
with the kernels of :mod:`dembpm.engine.cuda_kernels` and leaves the simulation's host arrays
exactly as the CPU loop would: state, neighbour list with histories, bond state, walls,
parameters, status and the broken-bond log.

Between two outputs the state stays on the device.  The host launches the steps' kernels in
bursts, back to back without waiting for the device (numba-cuda launches kernels from Python),
and reads the control vector (a few bytes) once per burst: a step that finds a rebuild due or
an error halts the steps launched after it (they do nothing), and the host rebuilds the list
(reading its size: the one transfer inside a burst) and goes on from there.  At the output the
state comes back, so diagnostics, results, checkpoints and resume are those of the CPU path.

One step on the device, in launch order (the numbers are the stages of the step as
:meth:`~dembpm.engine.simulation.Simulation.run` describes it)::

    1  if rebuild flag:                     # neighbour list, on the device
         cell of each particle, counts      (integer atomics)
         exclusive scan -> cell starts; place; sort each cell ascending
         count entries per particle; scan -> offsets; total -> host (grow the buffers if short)
         fill entries (the CPU's order), carrying histories from the old list; each entry's
         owner; swap old/new
         partner lists: count, scan, place, sort each ascending by entry
    3  contacts   one thread per entry  -> res[e], history in place, overlap error key
    3  bonds      one thread per bond   -> bres[b], state, break record
    3  particles  one thread per particle: gather (partner entries, own entries, bonds),
                  kick, drift, NaN/domain/displacement checks; wall terms -> pwf[i]
    5  wall sums  one thread per (particle block, wall), slot order
    5-8, 2  finish  one thread: wall reactions (block order), walls move, removals, first
                  error, next step's wall velocities; flags -> ctl (read by the host once
                  per burst); a rebuild due or an error: halt the later steps of the burst
    4  the broken-bond log: from the break records, on the host at the output (download)

Buffer overflow (neighbour entries) is found on the host right after the count, before the
list is touched: the buffers grow and the rebuild goes on — never silently.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

from .. import layout as L
from .state import BondArrays


#: steps launched before the host reads the control vector: from BURST_MIN, doubled after a burst
#: that ran through (to BURST_MAX), halved after one that a rebuild or an error halted
BURST_MIN = 4
BURST_MAX = 256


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


#: the bond arrays on the device: a bond bundle's (engine.state.BondArrays) first 13, the merged members'
DeviceBonds = namedtuple("DeviceBonds", BondArrays._fields[:13])


def _cat(arrays, dtype=None):
    out = np.concatenate(arrays) if len(arrays) > 1 else np.asarray(arrays[0])
    return out.astype(dtype) if dtype is not None and out.dtype != dtype else out


def check_members(sims) -> None:
    """The systems a batch can advance together: same step, time step, gravity and switches."""
    from .._validate import ParameterError
    if not sims:
        raise ParameterError("a batch needs at least one simulation")
    a = sims[0]
    for k, s in enumerate(sims[1:], 1):
        for what, x, y in (("step", s.step, a.step), ("time step dt (s)", s._fp[L.FP_DT], a._fp[L.FP_DT]),
                           ("gravity / mass scaling (m/s^2)", tuple(s._fp[L.FP_GX:L.FP_GZ + 1]),
                            tuple(a._fp[L.FP_GX:L.FP_GZ + 1])),
                           ("contacts_between_bonded", s.contacts_between_bonded, a.contacts_between_bonded),
                           ("remove_escaped", s.remove_escaped, a.remove_escaped),
                           ("rolling_limit", s.rolling_limit, a.rolling_limit),
                           ("stages", s._ip[L.IP_STAGES], a._ip[L.IP_STAGES]), ("first-step flag", s._ip[L.IP_FIRST],
                                                                               a._ip[L.IP_FIRST])):
            if x != y:
                raise ParameterError(f"batch member {k}: {what} {x} differs from member 0's {y}: members advance "
                                     "together with one value")


class _Device:
    """The members' arrays merged on the device for one stretch of steps, and the step driver.
    Member k's particles, bonds, walls, materials, bond types and cells follow those of members
    0…k−1; its bond ends, material ids, bond types and wall entries are shifted accordingly, and
    the per-member values (domain, cells, skin, guard, seed, blocks, walls) sit in the tables
    ``mfp``/``mip`` (columns ``MF_*``/``MI_*``)."""

    def __init__(self, sims):
        from numba import cuda

        from . import cuda_kernels as G
        check_members(sims)
        self.cuda, self.G, self.sims = cuda, G, sims
        to = cuda.to_device
        M = len(sims)
        a = sims[0]
        np_ = [s.n_particles for s in sims]
        nb_ = [s.n_bonds for s in sims]
        nw_ = [len(s.walls) for s in sims]
        bund = [s._bundles() for s in sims]          # each member's arrays, by name (engine.state)
        nm_ = [b.T.ptab.shape[0] for b in bund]
        nt_ = [b.T.btab.shape[0] for b in bund]
        nc_ = [b.NB.cell_start.shape[0] - 1 for b in bund]
        pblk_ = [(n + s._pblock - 1) // s._pblock for n, s in zip(np_, sims)]
        self.p0 = np.concatenate([[0], np.cumsum(np_)]).astype(np.int64)
        self.b0 = np.concatenate([[0], np.cumsum(nb_)]).astype(np.int64)
        self.w0 = np.concatenate([[0], np.cumsum(nw_)]).astype(np.int64)
        m0 = np.concatenate([[0], np.cumsum(nm_)]).astype(np.int64)
        t0 = np.concatenate([[0], np.cumsum(nt_)]).astype(np.int64)
        c0 = np.concatenate([[0], np.cumsum(nc_)]).astype(np.int64)
        k0 = np.concatenate([[0], np.cumsum(pblk_)]).astype(np.int64)
        self.n = n = int(self.p0[-1])
        self.nb = int(self.b0[-1])
        self.nw = int(self.w0[-1])
        # member tables
        mfp = np.zeros((M, L.N_MF))
        mip = np.zeros((M, L.N_MI), dtype=np.int64)
        for k, s in enumerate(sims):
            mfp[k, L.MF_LO:L.MF_LO + 3] = s._fp[L.FP_LO:L.FP_LO + 3]
            mfp[k, L.MF_HI:L.MF_HI + 3] = s._fp[L.FP_HI:L.FP_HI + 3]
            mfp[k, L.MF_CELL:L.MF_CELL + 3] = s._fp[L.FP_CELL:L.FP_CELL + 3]
            mfp[k, L.MF_SKIN] = s._fp[L.FP_SKIN]
            mfp[k, L.MF_GUARD] = s._fp[L.FP_GUARD]
            mfp[k, L.MF_REMOVED_KE] = s._fp[L.FP_REMOVED_KE]
            mfp[k, L.MF_REMOVED_P:L.MF_REMOVED_P + 3] = s._fp[L.FP_REMOVED_P:L.FP_REMOVED_P + 3]
            mip[k, L.MI_NCELL:L.MI_NCELL + 3] = s._ip[L.IP_NCELL:L.IP_NCELL + 3]
            mip[k, L.MI_CELL0] = c0[k]
            mip[k, L.MI_P0] = self.p0[k]
            mip[k, L.MI_WALL0] = self.w0[k]
            mip[k, L.MI_NWALL] = nw_[k]
            mip[k, L.MI_PBLOCK] = s._pblock
            mip[k, L.MI_BLOCK0] = k0[k]
            mip[k, L.MI_NBLOCK] = pblk_[k]
            mip[k, L.MI_SEED] = s._ip[L.IP_SEED]
            mip[k, L.MI_NREMOVED] = s._status[L.S_NREMOVED]
            mip[k, L.MI_NTHROUGH] = s._status[L.S_NTHROUGH]
            mip[k, L.MI_OVERLAP_POLICY] = s._ip[L.IP_OVERLAP_POLICY]
        self.mfp, self.mip = to(mfp), to(mip)
        self.psys = to(np.repeat(np.arange(M), np_).astype(np.int32))
        # state, properties, parameters (global ones from member 0: checked equal)
        def cat(group, field, dtype=None):
            """A field of a bundle (``"P"``, ``"B"``, …), the members' arrays one after the other."""
            return _cat([getattr(getattr(b, group), field) for b in bund], dtype)

        self.x, self.v, self.w, self.f, self.t = (to(cat("P", k)) for k in ("x", "v", "w", "f", "t"))
        self.rad, self.mass, self.inertia = (to(cat("P", k)) for k in ("rad", "mass", "inertia"))
        self.mat = to(_cat([b.P.mat + m0[k] for k, b in enumerate(bund)], np.int32))
        self.fixed, self.xref = to(cat("P", "fixed")), to(cat("NB", "xref"))
        if any(b.P.fext.shape[0] for b in bund):
            self.fext = to(_cat([b.P.fext if b.P.fext.shape[0] else np.zeros((s.n_particles, 3))
                                 for b, s in zip(bund, sims)]))
        else:
            self.fext = to(np.zeros((0, 3)))
        self.fp, self.ip = to(a._fp), to(a._ip)
        self.status = to(a._status)
        self.btab = to(cat("T", "btab"))
        ptab = np.zeros((int(m0[-1]), int(m0[-1]), L.N_PAIR_COLUMNS))
        for k, b in enumerate(bund):
            ptab[m0[k]:m0[k + 1], m0[k]:m0[k + 1]] = b.T.ptab
        self.ptab = to(ptab)
        # walls
        kmax = max(b.W.st.shape[1] for b in bund)
        self.wkind, self.wp, self.wa, self.wr = (to(cat("W", k)) for k in ("wkind", "wp", "wa", "wr"))
        self.wmat = to(_cat([b.W.wmat + m0[k] for k, b in enumerate(bund)], np.int32))
        self.st = to(_cat([_pad_cols(b.W.st, kmax) for b in bund]))
        self.sv = to(_cat([_pad_cols(b.W.sv, kmax) for b in bund]))
        self.sn, self.wref, self.wv = (to(cat("W", k)) for k in ("sn", "wref", "wv"))
        self.wf_last, self.wf_sum = to(cat("W", "wf_last")), to(cat("W", "wf_sum"))
        self.wsys = to(np.repeat(np.arange(M), nw_).astype(np.int32))
        self.pwf = cuda.device_array((n, max(nw_), 3))
        self.nblk = int(k0[-1])
        self.wblk = cuda.device_array((self.nblk, max(nw_), 3))
        bs = np.concatenate([np.minimum(self.p0[k] + np.arange(pblk_[k] + 1) * s._pblock, self.p0[k + 1])[:-1]
                             for k, s in enumerate(sims)] + [[n]]).astype(np.int64)
        self.blk_start = to(bs)
        self.blk_member = to(np.repeat(np.arange(M), pblk_).astype(np.int32))
        # bonds
        bL = _cat([b.B.bL + self.p0[k] for k, b in enumerate(bund)], np.int32)
        bR = _cat([b.B.bR + self.p0[k] for k, b in enumerate(bund)], np.int32)
        btype = _cat([b.B.btype + t0[k] for k, b in enumerate(bund)], np.int32)
        self.bonds = DeviceBonds(to(bL), to(bR), to(btype), *(to(cat("B", k)) for k in DeviceBonds._fields[3:]))
        self.bsys = to(np.repeat(np.arange(M), nb_).astype(np.int32))
        # each particle's bonds, ascending slot (the gather order; also the exclusion list)
        self.badj_off = to(np.concatenate([[0]] + [b.NB.adj_off[1:] + 2 * self.b0[k] for k, b in enumerate(bund)])
                           .astype(np.int64))
        self.badj = to(_cat([b.NB.adj_b + self.b0[k] for k, b in enumerate(bund)], np.int32))
        self.adj_off, self.adj_b = self.badj_off, self.badj
        self.bres = cuda.device_array((max(self.nb, 1), L.N_RB))
        # cells
        self.ncell = int(c0[-1])
        self.cell_of = cuda.device_array(n, np.int32)
        self.order = cuda.device_array(n, np.int32)
        self.cell_start = cuda.device_array(self.ncell + 1, np.int64)
        self.cell_cnt = cuda.device_array(self.ncell, np.int32)
        self.cnt = cuda.device_array(n, np.int32)
        # neighbour list (current and spare) and its per-entry buffers
        offs, js, hs = [np.zeros(1, np.int64)], [], []
        for k, b in enumerate(bund):
            tot = int(b.NB.nbr_off[-1])
            offs.append(b.NB.nbr_off[1:] + offs[-1][-1])
            j = b.NB.nbr_j[:tot].astype(np.int64)
            js.append(np.where(j >= 0, j + self.p0[k], j - self.w0[k]).astype(np.int32))
            hs.append(b.NB.nbr_h[:tot])
        off = np.concatenate(offs).astype(np.int64)
        self.total = int(off[-1])
        cap = max(self.total, sum(int(b.NB.nbr_j.shape[0]) for b in bund), 1)
        self.off = to(off)
        self.nj = to(_pad(np.concatenate(js) if js else np.zeros(0, np.int32), cap))
        self.nh = to(_pad(np.concatenate(hs) if hs else np.zeros((0, 3)), cap))
        self.ni = cuda.device_array(cap, np.int32)
        self.spare = None
        self.roff = cuda.device_array(n + 1, np.int64)
        self.rcnt = cuda.device_array(n, np.int32)
        self._entry_buffers(cap)
        ctl = np.zeros(L.N_CTL, dtype=np.int64)
        ctl[L.CTL_ERRKEY] = L.NO_ERROR_KEY
        self.rebuild_first = any(s._ip[L.IP_REBUILD] != 0 for s in sims)
        ctl[L.CTL_REBUILD] = int(self.rebuild_first)
        self.ctl = to(ctl)
        if self.total:
            G.k_owner[G.grid(n)](self.off, self.ni)
            self._partners()

    # ---------------------------------------------------------------- buffers
    def _entry_buffers(self, cap):
        cuda, G = self.cuda, self.G
        self.res = cuda.device_array((cap, L.N_RC))
        self.touch = cuda.device_array(cap, np.int8)
        self.rev = cuda.device_array(cap, np.int32)

    def _spare(self, need):
        """The spare list, large enough for ``need`` entries (grown with a 10 % margin)."""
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
        seg = (n + nparts - 1) // nparts if n else 1
        nparts = max(1, (n + seg - 1) // seg)
        part = self.cuda.device_array(nparts, np.int64)
        G.k_scan_parts[G.grid(nparts)](src, n, seg, part)
        G.k_scan_top[1, 1](part)
        G.k_scan_out[G.grid(nparts)](src, n, seg, part, out)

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
        G.k_cells[G.grid(n)](self.x, self.psys, self.mfp, self.mip, self.cell_of, self.cell_cnt)
        self._scan(self.cell_cnt, self.ncell, self.cell_start)
        G.k_fill[G.grid(self.ncell)](self.cell_cnt, 0)
        G.k_cell_place[G.grid(n)](self.cell_of, self.cell_start, self.cell_cnt, self.order)
        G.k_cell_sort[G.grid(self.ncell)](self.cell_start, self.order)
        common = (self.x, self.rad, self.fixed, self.psys, self.mfp, self.mip, self.cell_start, self.order, self.ip,
                  self.adj_off, self.adj_b, b.bL, b.bR, b.bstate, self.wkind, self.wp, self.wa, self.wr, self.off, self.nj,
                  self.nh)
        G.k_count[G.grid(n)](*common, self.cnt)
        noff = self._spare(0)[0]
        self._scan(self.cnt, n, noff)
        total = int(noff[n:n + 1].copy_to_host()[0])
        noff, nj, nh, ni = self._spare(total)                 # grown if short: never written past
        G.k_fill_list[G.grid(n)](*common, noff, nj, nh, self.xref)
        if total:
            G.k_owner[G.grid(n)](noff, ni)
        self.spare = (self.off, self.nj, self.nh, self.ni)
        self.off, self.nj, self.nh, self.ni = noff, nj, nh, ni
        self.total = total
        if total:
            self._partners()
        G.k_rebuilt[1, 1](self.ip, self.wp, self.wref)

    # ---------------------------------------------------------------- steps
    def run(self, nsteps, step0):
        """Advance ``nsteps`` steps from ``step0``: bursts of steps launched back to back; the
        host reads the control vector once per burst (and the list size at a rebuild)."""
        G = self.G
        a = self.sims[0]
        stages = int(a._ip[L.IP_STAGES])
        dt = float(a._fp[L.FP_DT])
        G.k_wall_velocity[1, 1](step0, dt, self.st, self.sv, self.sn, self.wv)
        rebuild = self.rebuild_first
        if rebuild:
            G.k_fill[1, 1](self.ip[L.IP_REBUILD:L.IP_REBUILD + 1], 1)
        halt = self.ctl[L.CTL_HALT:L.CTL_HALT + 1]
        done, burst = 0, BURST_MIN
        while done < nsteps:
            if rebuild:
                self.rebuild()
                G.k_fill[1, 1](halt, 0)
            k = min(burst, nsteps - done)
            for q in range(k):                  # launched without waiting; a halted step does nothing
                self._step(step0 + done + q, stages, dt)
            ctl = self.ctl.copy_to_host()       # the burst's one transfer
            ran = int(ctl[L.CTL_DONE]) - done
            done += ran
            if ctl[L.CTL_CODE] != L.ST_OK:
                break
            rebuild = ctl[L.CTL_REBUILD] != 0
            # launches past a halt are wasted: shorter bursts after one, longer without
            burst = max(BURST_MIN, burst // 2) if ran < k else min(BURST_MAX, 2 * burst)
        return done

    def _step(self, step, stages, dt):
        """Launch one step's kernels (see the module docstring)."""
        G, n, b = self.G, self.n, self.bonds
        if stages & L.STAGE_CONTACTS and self.total:
            G.k_contacts[G.grid(self.total)](self.total, self.ni, self.nj, self.nh, self.x, self.v, self.w,
                                             self.rad, self.mass, self.mat, self.fixed, self.psys, self.mfp,
                                             self.mip,
                                             self.ptab, self.wkind, self.wp, self.wa, self.wr, self.wmat, self.wv,
                                             self.fp, self.res, self.touch, self.ctl)
        if stages & L.STAGE_BONDS and self.nb:
            G.k_bonds[G.grid(self.nb)](step, self.x, self.v, self.w, self.fixed, *b, self.bsys, self.mip,
                                       self.btab, dt, self.bres, self.ctl)
        G.k_particles[G.grid(n)](stages, self.x, self.v, self.w, self.f, self.t, self.rad, self.mass, self.inertia,
                                 self.fixed, self.fext, self.off, self.nj, self.res, self.touch, self.roff,
                                 self.rev, self.badj_off, self.badj, b.bL, b.bstate, self.bres, self.pwf,
                                 self.xref, self.psys, self.mfp, self.mip, self.fp, self.ip, self.ctl)
        if self.nw:
            G.k_wall_blocks[G.grid(self.nblk * self.pwf.shape[1])](self.pwf, self.blk_start, self.blk_member,
                                                                    self.mip, self.wblk, self.ctl)
        G.k_finish[1, 1](step, self.x, self.v, self.w, self.f, self.t, self.mass, self.inertia, self.fixed,
                         self.psys, self.mfp, self.mip, self.ni, self.nj, self.wblk, self.wsys, self.st, self.sv,
                         self.sn, self.wp, self.wref, self.wv, self.wf_last, self.wf_sum, self.fp, self.ip,
                         self.status, self.ctl)

    # ---------------------------------------------------------------- back to the host
    def download(self, step0, done):
        """Each member's arrays back from the merged ones (shifts undone), its log extended."""
        b = self.bonds
        # (bundle, field) of each member's arrays the steps changed, from the merged device array
        get = {key: dev.copy_to_host() for key, dev in (
            (("P", "x"), self.x), (("P", "v"), self.v), (("P", "w"), self.w), (("P", "f"), self.f),
            (("P", "t"), self.t), (("P", "fixed"), self.fixed), (("NB", "xref"), self.xref), (("W", "wp"), self.wp),
            (("W", "wv"), self.wv), (("W", "wref"), self.wref), (("W", "wf_last"), self.wf_last),
            (("W", "wf_sum"), self.wf_sum), (("B", "bxi"), b.bxi), (("B", "bMn"), b.bMn), (("B", "bMt"), b.bMt),
            (("B", "bep"), b.bep), (("B", "bstate"), b.bstate), (("B", "bbreak"), b.bbreak),
            (("B", "bevents"), b.bevents))}
        fp, ip, status = self.fp.copy_to_host(), self.ip.copy_to_host(), self.status.copy_to_host()
        mfp, mip = self.mfp.copy_to_host(), self.mip.copy_to_host()
        off, nj, nh = self.off.copy_to_host(), self.nj.copy_to_host(), self.nh.copy_to_host()
        brec = self.bres.copy_to_host() if self.nb else None     # broken bonds: their records
        ranges = {"P": self.p0, "NB": self.p0, "W": self.w0, "B": self.b0}
        mem = self.memory()
        failed = self._member_of_error(status)
        for k, s in enumerate(self.sims):
            bund = s._bundles()
            for (group, field), arr in get.items():
                r = ranges[group]
                getattr(getattr(bund, group), field)[:] = arr[r[k]:r[k + 1]]     # in place: the member's own arrays
            for slot in (L.IP_FIRST, L.IP_REBUILD, L.IP_NREBUILD):
                s._ip[slot] = ip[slot]
            s._fp[L.FP_REMOVED_KE] = mfp[k, L.MF_REMOVED_KE]
            s._fp[L.FP_REMOVED_P:L.FP_REMOVED_P + 3] = mfp[k, L.MF_REMOVED_P:L.MF_REMOVED_P + 3]
            s._status[L.S_NREMOVED] = mip[k, L.MI_NREMOVED]
            s._status[L.S_NTHROUGH] = mip[k, L.MI_NTHROUGH]
            for slot in (L.S_CODE, L.S_STEP, L.S_CAUSE):
                s._status[slot] = status[slot] if failed == k else L.ST_OK
            if failed == k:
                i, j = int(status[L.S_I]), int(status[L.S_J])
                s._status[L.S_I] = i - self.p0[k]
                s._status[L.S_J] = j - self.p0[k] if j >= 0 else (j + self.w0[k] if j != L.NO_PARTNER else j)
            e0, e1 = off[self.p0[k]], off[self.p0[k + 1]]
            j = nj[e0:e1].astype(np.int64)
            s._replace_list(off[self.p0[k]:self.p0[k + 1] + 1] - e0,
                            np.where(j >= 0, j - self.p0[k], j + self.w0[k]).astype(np.int32), nh[e0:e1].copy())
            s._append_breaks(step0, step0 + done, brec[self.b0[k]:self.b0[k + 1]] if brec is not None else None)
            s._device_bytes = mem

    def _member_of_error(self, status):
        if status[L.S_CODE] == L.ST_OK:
            return -1
        return int(np.searchsorted(self.p0, status[L.S_I], side="right") - 1)

    def memory(self) -> dict:
        """Bytes of the device arrays, by what they scale with."""
        def size(*arrays):
            return int(sum(a.size * a.dtype.itemsize for a in arrays if a is not None))
        part = size(self.x, self.v, self.w, self.f, self.t, self.rad, self.mass, self.inertia, self.mat, self.fixed,
                    self.fext, self.xref, self.pwf, self.badj_off, self.cell_of, self.order, self.cnt,
                    self.roff, self.rcnt, self.off, self.psys, *(self.spare or ())[:1])
        contacts = size(self.nj, self.nh, self.ni, self.res, self.touch, self.rev, self.cell_start, self.cell_cnt,
                        *(self.spare or ())[1:])
        bonds = size(*self.bonds, self.badj, self.bres, self.bsys)
        return dict(particles=part, contacts=contacts, bonds=bonds, total=part + contacts + bonds)


def _pad_cols(a, kmax):
    """Velocity-schedule knots padded to kmax columns."""
    if a.shape[1] == kmax:
        return a
    out = np.zeros((a.shape[0], kmax) + a.shape[2:], dtype=a.dtype)
    out[:, :a.shape[1]] = a
    return out


def _pad(a, cap):
    if a.shape[0] >= cap:
        return a
    out = np.zeros((cap,) + a.shape[1:], dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


def run_steps(sims, nsteps: int) -> int:
    """Advance the simulation ``sims`` (or a list of them, a batch: all advanced together in one
    set of launches) by up to ``nsteps`` steps on the GPU; return the steps completed (fewer only
    when a run became unstable: then that member's status holds the error, as on the CPU)."""
    sims = list(sims) if isinstance(sims, (list, tuple)) else [sims]
    step0 = int(sims[0].step)
    dev = _Device(sims)
    done = dev.run(nsteps, step0)
    dev.download(step0, done)
    return done
