"""Diagnostics computed at output intervals (serial, deterministic, outside the step loop): energies
(theory.md (19), (20), (36)), momenta, counts and overlaps into the vector named by ``D_*``
(:mod:`dembpm.layout`)."""
import math

from .._jit import kernel
from ..layout import (CAUSE_NONE, D_E_BOND, D_E_CONTACT, D_KE_ROT, D_KE_TRANS, D_LX, D_LY, D_LZ, D_N_BONDS,
                      D_N_PP, D_N_PW, D_OV_MAX, D_OV_SUM, D_PX, D_PY, D_PZ, ELASTIC, T_E, T_G, T_LAW)
from ..physics.bond import bond_energy
from ..physics.contact import contact_energy
from ..physics.walls import wall_gap
from .bodies import pair_row


@kernel
def diagnostics(P, NB, B, W, T, out):
    """The diagnostics of the state (bundles of :mod:`dembpm.engine.state`; the neighbour list is
    a half list: each pair once) into ``out`` (slots ``D_*``)."""
    x, v, w, rad, mass, inertia = P.x, P.v, P.w, P.rad, P.mass, P.inertia
    mat = P.mat
    nbr_off, nbr_j = NB.nbr_off, NB.nbr_j
    bL, bR, btype, bd, bL0, bxi = B.bL, B.bR, B.btype, B.bd, B.bL0, B.bxi
    bMn, bMt, bep, bstate = B.bMn, B.bMt, B.bep, B.bstate
    wkind, wp, wa, wr, wmat = W.wkind, W.wp, W.wa, W.wr, W.wmat
    btab, ptab = T.btab, T.ptab
    for k in range(out.shape[0]):
        out[k] = 0.0
    n = x.shape[0]
    ov_max = 0.0
    for i in range(n):
        m = mass[i]
        out[D_KE_TRANS] += 0.5 * m * (v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2)
        out[D_KE_ROT] += 0.5 * inertia[i] * (w[i, 0] ** 2 + w[i, 1] ** 2 + w[i, 2] ** 2)
        out[D_PX] += m * v[i, 0]
        out[D_PY] += m * v[i, 1]
        out[D_PZ] += m * v[i, 2]
        # angular momentum about the origin: x × m v + I ω
        out[D_LX] += m * (x[i, 1] * v[i, 2] - x[i, 2] * v[i, 1]) + inertia[i] * w[i, 0]
        out[D_LY] += m * (x[i, 2] * v[i, 0] - x[i, 0] * v[i, 2]) + inertia[i] * w[i, 1]
        out[D_LZ] += m * (x[i, 0] * v[i, 1] - x[i, 1] * v[i, 0]) + inertia[i] * w[i, 2]
        for e in range(nbr_off[i], nbr_off[i + 1]):
            j = nbr_j[e]
            if j >= 0:
                dx = x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                dz = x[j, 2] - x[i, 2]
                ov = rad[i] + rad[j] - math.sqrt(dx * dx + dy * dy + dz * dz)
                if ov <= 0.0:
                    continue
                out[D_N_PP] += 1.0
                out[D_E_CONTACT] += contact_energy(ov, rad[i] * rad[j] / (rad[i] + rad[j]), pair_row(ptab, mat[i], mat[j]))
            else:
                k = -1 - j
                gap, nx, ny, nz = wall_gap(wkind[k], wp[k, 0], wp[k, 1], wp[k, 2], wa[k, 0], wa[k, 1],
                                           wa[k, 2], wr[k], x[i, 0], x[i, 1], x[i, 2], rad[i])
                if gap >= 0.0:
                    continue
                ov = -gap
                out[D_N_PW] += 1.0
                out[D_E_CONTACT] += contact_energy(ov, rad[i], pair_row(ptab, mat[i], wmat[k]))
            out[D_OV_SUM] += ov
            if ov > ov_max:
                ov_max = ov
    out[D_OV_MAX] = ov_max
    for b in range(bL.shape[0]):
        if bstate[b] != CAUSE_NONE:
            continue
        out[D_N_BONDS] += 1.0
        L = bL[b]
        R = bR[b]
        dx = x[L, 0] - x[R, 0]
        dy = x[L, 1] - x[R, 1]
        dz = x[L, 2] - x[R, 2]
        eps = (math.sqrt(dx * dx + dy * dy + dz * dz) - bL0[b]) / bL0[b]
        ty = btype[b]
        E = btab[ty, T_E]
        sig = E * (eps - bep[b]) if btab[ty, T_LAW] != ELASTIC else E * eps
        out[D_E_BOND] += bond_energy(sig, E, btab[ty, T_G], bd[b], bL0[b], bxi[b, 0], bxi[b, 1], bxi[b, 2],
                                     bMn[b], bMt[b, 0], bMt[b, 1], bMt[b, 2])
