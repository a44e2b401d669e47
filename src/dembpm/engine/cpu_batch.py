"""The CPU batch backend's driver: :class:`Lanes` holds M simulations of one granule in
member-innermost arrays and advances them with :func:`dembpm.engine.lane_kernels.lane_steps`
(one compiled step loop for all of them); :func:`check_lanes` says whether simulations can share
lanes.

The members must be the same system — the same spheres (radii, materials, order), bonds (ends,
types, diameters, initial lengths), walls (kinds, axes, radii, materials), domain, cells, skin,
overlap guard and policy, time step and switches — and may differ in everything a calibration,
a sensitivity study or an ensemble of settings varies: the state (positions, velocities, bond
states), the materials' densities, stiffnesses and friction (the pair table, the masses), the
bond parameters (the bond-type table), the seed, gravity and the walls' motion.

At each output of a member its lanes are copied back into its own
:class:`~dembpm.engine.simulation.Simulation` — state, bond state and records, walls, counters,
its part of the union neighbour list with its histories, its broken-bond log — so that its
outputs, results, diagnostics and checkpoints are those of a lone run, and it can go on alone.
"""
from __future__ import annotations

import numpy as np

from .. import _validate as V
from .. import layout as L
from ..layout import (FP_CELL, FP_DT, FP_GUARD, FP_HI, FP_LO, FP_SKIN, IP_BONDED_CONTACTS, IP_NCELL,
                      IP_OVERLAP_POLICY, IP_REMOVE_ESCAPED, IP_ROLLING_LIMIT, IP_STAGES)
from .lane_kernels import LaneBonds, LaneContacts, LaneMembers, LaneParticles, LaneTables, LaneWalls, lane_steps

#: what every member must share, by the name a user knows it by: (simulation array, its name)
_SHARED_ARRAYS = (("_r", "radii"), ("_mat", "materials"), ("_pid", "particle order"), ("_bL", "bond ends"),
                  ("_bR", "bond ends"), ("_btype", "bond types"), ("_bd", "bond diameters"),
                  ("_bL0", "bond initial lengths"), ("_bid", "bond ids"), ("_wkind", "wall kinds"),
                  ("_wa", "wall axes"), ("_wr", "wall radii"), ("_wmat", "wall materials"))
_SHARED_FP = ((FP_DT, "time step"), (FP_SKIN, "skin"), (FP_GUARD, "overlap guard"), (FP_LO, "domain"),
              (FP_LO + 1, "domain"), (FP_LO + 2, "domain"), (FP_HI, "domain"), (FP_HI + 1, "domain"),
              (FP_HI + 2, "domain"), (FP_CELL, "cells"), (FP_CELL + 1, "cells"), (FP_CELL + 2, "cells"))
_SHARED_IP = ((IP_BONDED_CONTACTS, "contacts_between_bonded"), (IP_OVERLAP_POLICY, "overlap_policy"),
              (IP_REMOVE_ESCAPED, "remove_escaped"), (IP_ROLLING_LIMIT, "rolling_limit"), (IP_NCELL, "cells"),
              (IP_NCELL + 1, "cells"), (IP_NCELL + 2, "cells"), (IP_STAGES, "stages"))


def check_lanes(sims) -> None:
    """A one-line :class:`~dembpm.errors.ParameterError` unless the simulations ``sims`` can run as
    lanes of one batch (module docstring: what they must share)."""
    from .lane_kernels import LANE_WIDTH
    if not sims:
        raise V.ParameterError("backend 'cpu-batch': a batch needs at least one member")
    if len(sims) > LANE_WIDTH:
        raise V.ParameterError(f"backend 'cpu-batch': at most {LANE_WIDTH} members share lanes, got {len(sims)}")
    s0 = sims[0]
    for k, s in enumerate(sims):
        if s.backend != "cpu":
            raise V.ParameterError(f"backend 'cpu-batch': member {k} was built for backend {s.backend!r}; "
                                   "build its simulation with backend 'cpu'")
        if s._fext.shape[0]:
            raise V.ParameterError(f"backend 'cpu-batch': member {k} has external loads on its particles, "
                                   "which the batch does not carry; run it with backend 'cpu'")
        if s._ip[IP_STAGES] != L.ALL_STAGES:
            raise V.ParameterError(f"backend 'cpu-batch': member {k} has stages switched off (set_stages); "
                                   "the batch runs every stage")
        if k == 0:
            continue
        if s.n_particles != s0.n_particles or s.n_bonds != s0.n_bonds or len(s.walls) != len(s0.walls):
            raise V.ParameterError(f"backend 'cpu-batch': member {k} is not the same system as member 0 "
                                   f"({s.n_particles} particles, {s.n_bonds} bonds, {len(s.walls)} walls against "
                                   f"{s0.n_particles}, {s0.n_bonds}, {len(s0.walls)}); batch SPTs of one granule")
        for name, what in _SHARED_ARRAYS:
            if not np.array_equal(getattr(s, name), getattr(s0, name)):
                raise V.ParameterError(f"backend 'cpu-batch': member {k} differs from member 0 in its {what}; "
                                       "the members must be one granule with the same walls")
        for slot, what in _SHARED_FP:
            if s._fp[slot] != s0._fp[slot]:
                raise V.ParameterError(f"backend 'cpu-batch': member {k} differs from member 0 in its {what} "
                                       f"({s._fp[slot]:.6g} against {s0._fp[slot]:.6g}); the members share it")
        for slot, what in _SHARED_IP:
            if s._ip[slot] != s0._ip[slot]:
                raise V.ParameterError(f"backend 'cpu-batch': member {k} differs from member 0 in {what}; "
                                       "the members share it")
        if s._ptab.shape != s0._ptab.shape or s._btab.shape != s0._btab.shape:
            raise V.ParameterError(f"backend 'cpu-batch': member {k} has other materials or bond types "
                                   "than member 0 (only their values may differ)")


def _signature(s) -> str:
    """A digest of what members must share (module docstring)."""
    import hashlib
    h = hashlib.sha256()
    for name, _ in _SHARED_ARRAYS:
        a = np.ascontiguousarray(getattr(s, name))
        h.update(str((name, a.dtype.str, a.shape)).encode())
        h.update(a.tobytes())
    h.update(np.array([s._fp[slot] for slot, _ in _SHARED_FP]).tobytes())
    h.update(np.array([s._ip[slot] for slot, _ in _SHARED_IP]).tobytes())
    h.update(str((s._ptab.shape, s._btab.shape, s._cell_start.shape)).encode())
    return h.hexdigest()


def lane_groups(sims) -> list[list[int]]:
    """The members ``sims`` in groups that can share lanes (the same system; at most
    ``LANE_WIDTH`` members a group), in order of their first member; each group checked by :func:`check_lanes` (a member the batch cannot carry is
    refused in one line)."""
    groups: dict[str, list[int]] = {}
    for k, s in enumerate(sims):
        groups.setdefault(_signature(s), []).append(k)
    from .lane_kernels import LANE_WIDTH
    out = [g[a:a + LANE_WIDTH] for g in groups.values() for a in range(0, len(g), LANE_WIDTH)]
    for g in out:
        check_lanes([sims[k] for k in g])
    return out


#: the fewest members that a group of lanes is run with (benchmarks/bench_batch.py, 2-core AMD
#: EPYC Zen 3, AVX2, one core: 8 members as lanes ran at 0.96–1.16× their speed one by one, 4 at
#: 0.57×: an idle lane costs as much as a busy one); fewer run, or go on, one by one
MIN_LANES = 8


def worth_lanes(members: int) -> bool:
    """Whether ``members`` members of one granule are run as lanes (else one by one)."""
    from .lane_kernels import LANE_WIDTH
    return members >= min(MIN_LANES, LANE_WIDTH)


def _stack(arrays):
    """Member-innermost: the members' arrays stacked along a new last axis of ``LANE_WIDTH`` lanes
    (the lanes beyond the members: copies of the first, never active)."""
    from .lane_kernels import LANE_WIDTH
    arrays = list(arrays)
    arrays += [arrays[0]] * (LANE_WIDTH - len(arrays))
    return np.ascontiguousarray(np.stack(arrays, axis=-1))


class Lanes:
    """The simulations ``sims`` (checked by :func:`check_lanes`) in member-innermost arrays."""

    def __init__(self, sims):
        sims = list(sims)
        check_lanes(sims)
        self.sims = sims
        s0 = sims[0]
        from .lane_kernels import LANE_WIDTH
        M = LANE_WIDTH                       # lanes (the members, then inactive copies of the first)
        pad = sims + [s0] * (M - len(sims))
        n = s0.n_particles

        def stack(name):
            return _stack([getattr(s, name) for s in sims])

        self.P = LaneParticles(x=stack("_x"), v=stack("_v"), w=stack("_w"), f=stack("_f"), t=stack("_t"),
                               rad=s0._r, mass=stack("_m"), inertia=stack("_I"), mat=s0._mat, fixed=stack("_fixed"),
                               xref=stack("_xref"))
        self.B = LaneBonds(bL=s0._bL, bR=s0._bR, btype=s0._btype, bd=s0._bd, bL0=s0._bL0, bid=s0._bid,
                           bxi=stack("_bxi"), bMn=stack("_bMn"), bMt=stack("_bMt"), bep=stack("_bep"),
                           bstate=stack("_bstate"), bbreak=stack("_bbreak"), bevents=stack("_bevents"),
                           bres=stack("_bres"))
        kmax = max(s._st.shape[1] for s in sims)
        nw = len(s0.walls)
        st = np.zeros((M, nw, kmax))
        sv = np.zeros((M, nw, kmax, 3))
        for k, s in enumerate(pad):
            st[k, :, :s._st.shape[1]] = s._st
            sv[k, :, :s._sv.shape[1]] = s._sv
        self.W = LaneWalls(wkind=s0._wkind, wa=s0._wa, wr=s0._wr, wmat=s0._wmat, wp=stack("_wp"), wref=stack("_wref"),
                           wv=stack("_wv"), st=st, sv=sv, sn=np.stack([s._sn for s in pad]),
                           wf_acc=np.zeros((nw, 3, M)), wf_last=stack("_wf_last"), wf_sum=stack("_wf_sum"))
        btab = stack("_btab")
        self.T = LaneTables(ptab=stack("_ptab"), btab=btab,
                            cracking=np.all(btab[:, L.T_LAW, :] == L.MICRO_CRACKING, axis=1).astype(np.int8))
        li = np.zeros((M, L.N_LI), dtype=np.int64)
        for k, s in enumerate(sims):
            li[k, L.LI_ACTIVE] = 1
            li[k, L.LI_STEP] = s.step
            li[k, L.LI_FIRST] = s._ip[L.IP_FIRST]
            li[k, L.LI_SEED] = s._ip[L.IP_SEED]
        self.MB = LaneMembers(li=li, lf=np.stack([s._fp for s in pad]), status=np.stack([s._status for s in pad]),
                              err=np.zeros((M, L.N_ERR), dtype=np.int64), dmax=np.zeros(M))
        self.fp = s0._fp.copy()
        self.ip = s0._ip.copy()
        self.ip[L.IP_REBUILD] = 1
        self._rebuilds0 = [int(s._ip[L.IP_NREBUILD]) for s in sims]
        self._logged_to = [int(s.step) for s in sims]
        self._initial_list(n, nw, s0._cell_start.shape[0], s0._adj_off, s0._adj_b)

    # ---------------------------------------------------------------- the union list
    def _initial_list(self, n, nw, ncell1, adj_off, adj_b):
        """The members' live histories as one list in lane form (the first step's rebuild carries
        them over by pair identity), and buffers for the union list."""
        K = n + nw + 1
        keys, hist = [], []
        for s in self.sims:
            E = int(s._nbr_off[n])
            owner = np.repeat(np.arange(n), np.diff(s._nbr_off))
            h = s._nbr_h[:E]
            live = np.any(h != 0.0, axis=1)
            keys.append(owner[live] * K + s._nbr_j[:E][live].astype(np.int64) + nw + 1)
            hist.append(h[live])
        ukeys = np.unique(np.concatenate(keys)) if keys else np.zeros(0, np.int64)
        E0 = len(ukeys)
        cap = max(E0, int(1.25 * max(int(s._nbr_off[n]) for s in self.sims)) + 64, 8 * n)
        self._alloc_entries(cap, n, ncell1, adj_off, adj_b)
        NB = self.NB
        NB.nbr_off[:] = np.concatenate([[0], np.cumsum(np.bincount(ukeys // K, minlength=n))])
        NB.nbr_j[:E0] = (ukeys % K - nw - 1).astype(np.int32)
        for m, (k, h) in enumerate(zip(keys, hist)):
            NB.nbr_h[np.searchsorted(ukeys, k), :, m] = h

    def _alloc_entries(self, cap, n, ncell1, adj_off, adj_b, keep=None):
        from .lane_kernels import LANE_WIDTH
        M = LANE_WIDTH
        old = keep
        nbr_j = np.zeros(cap, np.int32)
        nbr_h = np.zeros((cap, 3, M))
        if old is not None:
            e = old.nbr_j.shape[0]
            nbr_j[:e] = old.nbr_j
            nbr_h[:e] = old.nbr_h
        self.NB = LaneContacts(
            nbr_off=old.nbr_off if old is not None else np.zeros(n + 1, np.int64), nbr_j=nbr_j, nbr_h=nbr_h,
            res=np.zeros((cap, L.N_RC, M)), touch=np.zeros((cap, M), np.int8), elig=np.zeros((cap, M), np.int8),
            rev_off=np.zeros(n + 1, np.int64), rev=np.zeros(cap, np.int32), live_off=np.zeros(n + 1, np.int64),
            live_j=np.zeros(cap, np.int32), live_h=np.zeros((cap, 3, M)), cnt=np.zeros(n, np.int64),
            mark=np.zeros(n, np.int64), cell_start=np.zeros((M, ncell1), np.int64), order=np.zeros((M, n), np.int32),
            adj_off=adj_off, adj_b=adj_b)

    @property
    def entries(self) -> int:
        """Entries of the union list."""
        return int(self.NB.nbr_off[-1])

    def union_ratio(self) -> float:
        """Entries of the union list per entry of the largest of the active members' own lists
        (the pairs within r_i + r_j + skin, and the walls, at the positions of the last build):
        1 while the members' states are alike; it grows as their fragments drift apart — each
        member then computes entries that are apart in it (masked lanes)."""
        E = self.entries
        n = self.P.x.shape[0]
        if not E:
            return 1.0
        owner = np.repeat(np.arange(n), np.diff(self.NB.nbr_off))
        j = self.NB.nbr_j[:E].astype(np.int64)
        pair = j >= 0
        oi, oj = owner[pair], j[pair]
        cut = (self.P.rad[oi] + self.P.rad[oj] + self.fp[L.FP_SKIN]) ** 2
        own = []
        for m in range(len(self.sims)):
            if self.MB.li[m, L.LI_ACTIVE] == 0:
                continue
            xr = self.P.xref[:, :, m]
            d2 = np.sum((xr[oj] - xr[oi]) ** 2, axis=1)
            own.append(int(np.count_nonzero(d2 < cut)) + int(np.count_nonzero(~pair)))
        return float(E / max(max(own), 1)) if own else 1.0

    # ---------------------------------------------------------------- running
    def set_active(self, members) -> None:
        """Only ``members`` step from now on (the others have finished or failed); the list is
        rebuilt without the others' spheres."""
        on = np.zeros(self.MB.li.shape[0], np.int64)
        on[list(members)] = 1
        if np.any((self.MB.li[:, L.LI_ACTIVE] != 0) & (on == 0)):
            self.ip[L.IP_REBUILD] = 1
        self.MB.li[:, L.LI_ACTIVE] = on

    def run(self, nsteps: int) -> None:
        """Advance the active members by ``nsteps`` steps (a member that becomes unstable stops
        there: :meth:`failed`)."""
        left = int(nsteps)
        while left > 0:
            done, code, need = lane_steps(left, self.P, self.NB, self.B, self.W, self.T, self.MB, self.fp, self.ip)
            left -= done
            if code == L.ST_OK:                      # all steps done, or no member active
                return
            cap = int(need * 1.1) + 64
            self._alloc_entries(cap, self.P.x.shape[0], self.NB.cell_start.shape[1], self.NB.adj_off,
                                self.NB.adj_b, keep=self.NB)

    def failed(self, k: int) -> bool:
        return int(self.MB.status[k, L.S_CODE]) == L.ST_UNSTABLE

    def step_of(self, k: int) -> int:
        return int(self.MB.li[k, L.LI_STEP])

    # ---------------------------------------------------------------- back to the members
    def scatter(self, k: int) -> None:
        """Member k's lanes into its own simulation (module docstring), its broken bonds since the
        last scatter appended to its log."""
        s = self.sims[k]
        P, B, W, NB, MB = self.P, self.B, self.W, self.NB, self.MB
        for name, arr in (("_x", P.x), ("_v", P.v), ("_w", P.w), ("_f", P.f), ("_t", P.t), ("_fixed", P.fixed),
                          ("_xref", P.xref), ("_bxi", B.bxi), ("_bMn", B.bMn), ("_bMt", B.bMt), ("_bep", B.bep),
                          ("_bstate", B.bstate), ("_bbreak", B.bbreak), ("_bevents", B.bevents), ("_bres", B.bres),
                          ("_wp", W.wp), ("_wref", W.wref), ("_wv", W.wv), ("_wf_last", W.wf_last),
                          ("_wf_sum", W.wf_sum)):
            getattr(s, name)[...] = arr[..., k]
        s._fp[L.FP_REMOVED_KE] = MB.lf[k, L.FP_REMOVED_KE]
        s._fp[L.FP_REMOVED_P:L.FP_REMOVED_P + 3] = MB.lf[k, L.FP_REMOVED_P:L.FP_REMOVED_P + 3]
        for slot in (L.S_NREMOVED, L.S_NTHROUGH, L.S_CODE, L.S_STEP, L.S_CAUSE, L.S_I, L.S_J):
            s._status[slot] = MB.status[k, slot]
        s._ip[L.IP_FIRST] = MB.li[k, L.LI_FIRST]
        s._ip[L.IP_NREBUILD] = self._rebuilds0[k] + MB.li[k, L.LI_NREBUILD]
        s._ip[L.IP_REBUILD] = 1                      # its own list is rebuilt before it runs alone
        n = s.n_particles
        E = self.entries
        mine = NB.elig[:E, k] != 0
        owner = np.repeat(np.arange(n), np.diff(NB.nbr_off))[mine]
        off = np.concatenate([[0], np.cumsum(np.bincount(owner, minlength=n))]).astype(np.int64)
        s._replace_list(off, NB.nbr_j[:E][mine].copy(), np.ascontiguousarray(NB.nbr_h[:E, :, k][mine]))
        e = int(off[-1])
        s._touch[:e] = NB.touch[:E, k][mine]
        s._res[:e] = NB.res[:E, :, k][mine]
        step = self.step_of(k)
        s._append_breaks(self._logged_to[k], step, B.bres[:, :, k])
        self._logged_to[k] = step
        s.step = step

    def recorded(self, k: int) -> None:
        """Member k recorded an output: its running wall-force sum starts again."""
        self.W.wf_sum[:, :, k] = 0.0
