"""The consistency of a simulation's arrays, checked before any compiled code reads them: a
simulation rebuilt from a checkpoint file (which could have been edited, truncated by hand, or
assembled from two runs) must not be able to make a kernel read or write out of bounds.

:func:`check_state` tests the dtype and shape of every array the compiled code takes, every
index against the range it indexes (particles, bonds, walls, materials, bond types, entries),
every offset array (monotone, from 0, within its data), the parameter vectors and the break
log's count — and raises :class:`StateError` naming the first array that fails."""
from __future__ import annotations

import numpy as np

from .. import layout as L


class StateError(ValueError):
    """A simulation state whose arrays do not fit together."""


def _array(sim, name, dtype, shape):
    a = getattr(sim, name, None)
    if not isinstance(a, np.ndarray):
        raise StateError(f"{name.lstrip('_')} is missing or not an array")
    if a.dtype != np.dtype(dtype):
        raise StateError(f"{name.lstrip('_')} has dtype {a.dtype}, not {np.dtype(dtype)}")
    if len(shape) != a.ndim or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise StateError(f"{name.lstrip('_')} has shape {a.shape}, not {want}")
    if a.dtype.kind == "f" and name not in _MAY_BE_INFINITE and not np.all(np.isfinite(a)):
        raise StateError(f"{name.lstrip('_')} holds NaN or infinite values")
    return a


#: float arrays whose values may be infinite (strengths, breakage strains, open wall schedules)
_MAY_BE_INFINITE = {"_btab", "_st", "_fp", "_blk_disp"}


def _within(name, a, lo, hi):
    if a.size and (a.min() < lo or a.max() >= hi):
        raise StateError(f"{name} has values in [{a.min()}, {a.max()}], outside [{lo}, {hi})")


def _offsets(name, off, total):
    # compared element by element, not by np.diff: a difference of two int64 values can wrap
    # (an end of -2**63 after 82 would pass as a huge positive step)
    if off[0] != 0 or np.any(off[1:] < off[:-1]) or off[-1] > total:
        raise StateError(f"{name} is not an offset array: it must start at 0, never decrease and end within its "
                         f"{total} entries")


def check_state(sim) -> None:
    """Raise :class:`StateError` if ``sim``'s arrays do not fit together (see the module docstring)."""
    x = _array(sim, "_x", np.float64, (None, 3))
    n = x.shape[0]
    for name in ("_v", "_w", "_f", "_xref"):
        _array(sim, name, np.float64, (n, 3))
    _array(sim, "_t", np.float64, (n, L.N_TORQUE))
    for name in ("_r", "_m", "_I"):
        a = _array(sim, name, np.float64, (n,))
        if n and not np.all(a > 0):
            raise StateError(f"{name.lstrip('_')} must be positive")
    fext = _array(sim, "_fext", np.float64, (None, 3))
    if fext.shape[0] not in (0, n):
        raise StateError(f"fext has {fext.shape[0]} rows, not 0 or {n}")
    fixed = _array(sim, "_fixed", np.int8, (n,))
    _within("fixed", fixed, L.MOTION_FREE, L.MOTION_LEAVING)        # LEAVING is only transient within a step
    pid = _array(sim, "_pid", np.int32, (n,))
    if np.unique(pid).size != n:
        raise StateError("pid has repeated particle ids")
    for name in ("_perm", "_inv"):
        _within(name.lstrip("_"), _array(sim, name, np.int64, (n,)), 0, n)
    for name in ("_cnt", "_cell_of", "_order"):
        _array(sim, name, np.int32, (n,))
    ptab = _array(sim, "_ptab", np.float64, (None, None, L.N_PAIR_COLUMNS))
    nmat = ptab.shape[0]
    if ptab.shape[1] != nmat:
        raise StateError(f"ptab has shape {ptab.shape}: not square in its materials")
    _within("mat", _array(sim, "_mat", np.int32, (n,)), 0, nmat)
    btab = _array(sim, "_btab", np.float64, (None, L.N_TYPE_COLUMNS))

    # walls
    wkind = _array(sim, "_wkind", np.int32, (None,))
    nw = wkind.shape[0]
    _within("wkind", wkind, 0, 2)
    _within("wmat", _array(sim, "_wmat", np.int32, (nw,)), 0, nmat)
    for name in ("_wp", "_wp0", "_wa", "_wref", "_wv", "_wf_last", "_wf_sum"):
        _array(sim, name, np.float64, (nw, 3))
    _array(sim, "gravity", np.float64, (3,))
    dom = getattr(sim, "domain", None)
    if (not isinstance(dom, tuple) or len(dom) != 2
            or not all(isinstance(c, np.ndarray) and c.shape == (3,) and c.dtype == np.float64 for c in dom)
            or not np.all(np.isfinite(dom[0]) & np.isfinite(dom[1]) & (dom[0] < dom[1]))):
        raise StateError("domain is not two finite corners (lo < hi) of 3 numbers")
    _array(sim, "_wr", np.float64, (nw,))
    sn = _array(sim, "_sn", np.int32, (nw,))
    st = _array(sim, "_st", np.float64, (nw, None))
    _array(sim, "_sv", np.float64, (nw, st.shape[1], 3))
    _within("sn", sn, 0, st.shape[1] + 1)

    # bonds
    bL = _array(sim, "_bL", np.int32, (None,))
    nb = bL.shape[0]
    _within("bL", bL, 0, n)
    _within("bR", _array(sim, "_bR", np.int32, (nb,)), 0, n)
    _within("btype", _array(sim, "_btype", np.int32, (nb,)), 0, btab.shape[0])
    for name in ("_bd", "_bL0", "_bMn", "_bep"):
        _array(sim, name, np.float64, (nb,))
    for name in ("_bxi", "_bMt"):
        _array(sim, name, np.float64, (nb, 3))
    _array(sim, "_bres", np.float64, (nb, L.N_RB))
    _within("bstate", _array(sim, "_bstate", np.int8, (nb,)), L.CAUSE_NONE, max(L.CAUSE_NAMES) + 1)
    _array(sim, "_bbreak", np.int64, (nb,))
    _array(sim, "_bevents", np.int32, (nb,))
    bid = _array(sim, "_bid", np.int32, (nb,))
    _within("bid", bid, 0, nb)
    if np.unique(bid).size != nb:
        raise StateError("bid has repeated bond ids")
    _within("bond_slot", _array(sim, "_bond_slot", np.int64, (nb,)), 0, nb)
    adj_off = _array(sim, "_adj_off", np.int64, (n + 1,))
    adj_b = _array(sim, "_adj_b", np.int32, (None,))
    _offsets("adj_off", adj_off, adj_b.shape[0])
    _within("adj_b", adj_b[:adj_off[-1]], 0, nb)

    # parameters, blocks
    fp = _array(sim, "_fp", np.float64, (L.N_FP,))
    ip = _array(sim, "_ip", np.int64, (L.N_IP,))
    status = _array(sim, "_status", np.int64, (L.N_STATUS,))
    if not np.isfinite(fp[L.FP_DT]) or fp[L.FP_DT] <= 0:
        raise StateError("the time step in fp is not a positive number")
    pb = ip[L.IP_PBLOCK]
    if pb < 1:
        raise StateError("the particle block size in ip is not positive")
    nblk = (n + pb - 1) // pb
    blk_bond_off = _array(sim, "_blk_bond_off", np.int64, (nblk + 1,))
    _offsets("blk_bond_off", blk_bond_off, nb)
    if blk_bond_off[-1] != nb:
        raise StateError(f"blk_bond_off ends at {blk_bond_off[-1]}, not at the {nb} bonds")
    _array(sim, "_blk_broke", np.int8, (nblk,))
    _array(sim, "_blk_disp", np.float64, (nblk,))
    _array(sim, "_blk_err", np.int64, (nblk, L.N_ERR))
    _array(sim, "_wf_blk", np.float64, (nblk, nw, 3))
    _within("one-material flag", ip[L.IP_ONE_MATERIAL:L.IP_ONE_MATERIAL + 1], -1, nmat)
    _within("overlap policy", ip[L.IP_OVERLAP_POLICY:L.IP_OVERLAP_POLICY + 1], 0, len(L.OVERLAP_POLICIES))

    # the neighbour list: entries (i, j > i), walls as -1 - wall; live histories; partner index
    for off_name, j_name, h_name in (("_nbr_off", "_nbr_j", "_nbr_h"), ("_live_off", "_live_j", "_live_h")):
        off = _array(sim, off_name, np.int64, (n + 1,))
        j = _array(sim, j_name, np.int32, (None,))
        _array(sim, h_name, np.float64, (j.shape[0], 3))
        _offsets(off_name.lstrip("_"), off, j.shape[0])
        _within(j_name.lstrip("_"), j[:off[-1]], -nw, n)
    cap = sim._nbr_j.shape[0]
    _array(sim, "_res", np.float64, (None, L.N_RC))
    if sim._res.shape[0] < sim._nbr_off[-1]:
        raise StateError("res has fewer rows than the neighbour list has entries")
    _array(sim, "_touch", np.int8, (sim._res.shape[0],))
    rev_off = _array(sim, "_rev_off", np.int64, (n + 1,))
    rev = _array(sim, "_rev", np.int32, (sim._res.shape[0],))
    _offsets("rev_off", rev_off, rev.shape[0])
    _within("rev", rev[:rev_off[-1]], 0, max(cap, 1))
    _array(sim, "_cell_start", np.int64, (None,))

    # the break log
    log = getattr(sim, "_log", None)
    kinds = (np.int64, np.int32, np.int32, np.int32, np.float64, np.int8, np.float64)
    if not isinstance(log, tuple) or len(log) != len(kinds):
        raise StateError("the break log is not the engine's tuple of arrays")
    cap_log = log[0].shape[0] if isinstance(log[0], np.ndarray) else -1
    for k, (a, kind) in enumerate(zip(log, kinds)):
        shape = (cap_log, 3) if k == 4 else (cap_log,)
        if not isinstance(a, np.ndarray) or a.dtype != np.dtype(kind) or a.shape != shape:
            raise StateError(f"break-log array {k} does not match the log's other arrays")
    if not 0 <= status[L.S_LOGN] <= cap_log:
        raise StateError(f"the status holds {status[L.S_LOGN]} logged breaks, outside the log's {cap_log}")
