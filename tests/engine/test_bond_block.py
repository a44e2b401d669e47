"""The vectorised bond stage (engine/bond_block.py) against bond_step applied bond by bond.

bond_block gathers sub-blocks of ``SIMD_BONDS`` bonds into scratch rows — each bond's bond-type
row too (filled in when the sub-block's bonds share a type, else gathered) — and evaluates
``bond_step`` across them in a vectorised loop: with the law id a constant when every bond of
the sub-block cracks, else the general loop.  Lane arithmetic is
per-bond IEEE arithmetic, so one call must give, bit for bit, what the plain Python
``bond_step`` gives bond by bond: the new stored state of every bond, its loads (result slots)
or, for a bond broken now, its cause and break record.  Checked on a crushed agglomerate
(bonds yielding, cracking and breaking) with each bond-type mix of ``MIXES`` — both loops, one
type and mixed — and with a removed particle (its bonds break "left domain").  Bonds whose
random draw is due this step (cracking) are recomputed one at a time with the draw: they are
checked too."""
import numpy as np
import pytest

from dembpm import layout as Lo
from dembpm.engine import BondModel, Bonds, Material, MaterialTable, PairProperties, Particles, PlaneWall, Simulation
from dembpm.engine import bond_block as K
from dembpm.physics.bond import bond_step
from factories import STEEL


MC = ("micro-cracking", 502e6, 0.30, 1.0, dict(yield_stress=2.5e6, breakage_strain=0.0033))
MC2 = ("micro-cracking", 420e6, 0.28, 0.9, dict(yield_stress=2.1e6, breakage_strain=0.0040))
EP = ("elasto-plastic", 400e6, 0.25, 0.9, dict(yield_stress=2.0e6, breakage_strain=0.004))
EL = ("elastic", 502e6, 0.30, 1.0, dict(normal_strength=4.0e6, shear_strength=4.0e6))
#: bond-type mixes: the vectorised loop with the law a constant (every bond of a sub-block
#: cracking: one type, or several cracking types mixed) and the general loop (another law, one
#: type or mixed with cracking)
MIXES = {"one cracking type": (MC,), "two cracking types mixed": (MC, MC2),
         "cracking and elasto-plastic mixed": (MC, EP), "cracking and elastic mixed": (MC, EL),
         "one elastic type": (EL,)}


def _granule(types):
    from dembpm.granules.bonds import gap_window_pairs
    from dembpm.granules.packing import pack_sphere
    d = 0.25e-3
    pk = pack_sphere(2.28e-3, d, 0.36, seed=2)
    i, j = gap_window_pairs(pk.position, pk.radius, -0.5 * d, 0.5 * d)
    grain = Material("poraver", 792.395, 502e6, 0.30)
    mats = MaterialTable((grain, STEEL), {("poraver", "poraver"): PairProperties(0.1, 0.87, 0.1),
                                          ("poraver", "steel"): PairProperties(0.1, 0.48, 0.1)})
    models = [BondModel(law, E, nu, f * d, **kw) for law, E, nu, f, kw in types]
    model = np.random.default_rng(4).integers(0, len(types), len(i))
    x = pk.position
    zlo, zhi = x[:, 2].min() - 0.5 * d, x[:, 2].max() + 0.5 * d
    walls = [PlaneWall((0, 0, zlo), (0, 0, 1), material="steel"),
             PlaneWall((0, 0, zhi), (0, 0, -1), material="steel", velocity=(0, 0, -3.0))]
    sim = Simulation(Particles(x, pk.radius, np.zeros(len(x), int)), mats, bond_models=models,
                     bonds=Bonds(i, j, model), walls=walls, dt=5e-8, mass_scaling=100.0, seed=1)
    sim.run(2500)                                   # crushed: bonds have yielded, cracked, broken
    return sim


def _reference(sim, B, x, v, w, fixed, step):
    """bond_step (plain Python) bond by bond on copies: new state, loads, causes, records."""
    C = type(B)(*(a.copy() for a in B))
    bL, bR, btype, bd, bL0, bxi, bMn, bMt = C.bL, C.bR, C.btype, C.bd, C.bL0, C.bxi, C.bMn, C.bMt
    bep, bstate, bbreak, bevents, bid, bres = C.bep, C.bstate, C.bbreak, C.bevents, C.bid, C.bres
    btab = sim._btab
    dt = sim.dt
    seed = int(sim._ip[Lo.IP_SEED])
    for b in range(len(bL)):
        if bstate[b] != Lo.CAUSE_NONE:
            continue
        L, R = bL[b], bR[b]
        xL, xR = x[L], x[R]
        if fixed[L] == Lo.MOTION_REMOVED or fixed[R] == Lo.MOTION_REMOVED:
            cause = float(Lo.CAUSE_LEFT_DOMAIN)
        else:
            out = bond_step.py_func(*(xL - xR), *v[L], *v[R], *w[L], *w[R], dt, bd[b], bL0[b],
                                    tuple(float(c) for c in btab[btype[b]]),
                                    (*bxi[b], bMn[b], *bMt[b], bep[b], float(bevents[b])), seed, int(bid[b]),
                                    True)
            cause = out[0]
            bxi[b], bMn[b], bMt[b], bep[b], bevents[b] = out[11:14], out[14], out[15:18], out[18], int(out[19])
            if cause == Lo.CAUSE_NONE:
                bres[b, Lo.RB_FL:Lo.RB_FL + 3] = out[2:5]
                bres[b, Lo.RB_TL:Lo.RB_TL + 3] = out[5:8]
                bres[b, Lo.RB_TR:Lo.RB_TR + 3] = out[8:11]
        if cause != Lo.CAUSE_NONE:
            bstate[b] = int(cause)
            bbreak[b] = step
            l = np.sqrt(np.sum((xL - xR) ** 2))
            bres[b, Lo.RB_BREAK_POS:Lo.RB_BREAK_POS + 3] = 0.5 * (xL + xR)
            bres[b, Lo.RB_BREAK_STRAIN] = (l - bL0[b]) / bL0[b]
    return bxi, bMn, bMt, bep, bevents, bstate, bbreak, bres


@pytest.mark.parametrize("mix", list(MIXES))
def test_bond_stage_is_bond_step_bond_by_bond_bit_for_bit(mix):
    types = MIXES[mix]
    sim = _granule(types)
    P, NB, B, W, T, S = sim._bundles()
    x, v, w, fixed = P.x, P.v, P.w, P.fixed.copy()
    fixed[sim._bL[np.flatnonzero(sim._bstate == Lo.CAUSE_NONE)[0]]] = Lo.MOTION_REMOVED   # a removed end
    bstate = sim._bstate
    active = bstate == Lo.CAUSE_NONE
    nb = len(bstate)
    assert nb > 4 * K.SIMD_BONDS and active.sum() > 3 * K.SIMD_BONDS        # several sub-blocks
    if any(t[0] == "micro-cracking" for t in types):
        assert sim.bond_state()["events"].sum() > 0                         # cracked bonds (draws)
    if len(types) == 2:
        t = sim._btype[active]
        assert 0.3 < t.mean() < 0.7                                         # sub-blocks are mixed
    step = 10 ** 6
    events_before = sim._bevents.copy()
    with np.errstate(over="ignore"):                   # uint64 wrap-around of the draws, on purpose
        ref = _reference(sim, B, x, v, w, fixed, step)
    bL, bR, btype, bd, bL0, bxi, bMn, bMt = B.bL, B.bR, B.btype, B.bd, B.bL0, B.bxi, B.bMn, B.bMt
    bep, bstate, bbreak, bevents, bid, bres = B.bep, B.bstate, B.bbreak, B.bevents, B.bid, B.bres
    broke = K.bond_block(0, nb, 0, len(x), step, x, v, w, fixed, bL, bR, btype, bd, bL0, bxi, bMn, bMt, bep,
                         bstate, bbreak, bevents, bid, bres, sim._btab, sim.dt, int(sim._ip[Lo.IP_SEED]))
    assert broke == 1
    if any(t[0] == "micro-cracking" for t in types):
        assert np.any(bevents != events_before)         # random draws were due in this call
    assert (bstate == Lo.CAUSE_LEFT_DOMAIN).sum() >= 1
    for got, want in zip((bxi, bMn, bMt, bep, bevents, bstate, bbreak), ref[:7]):
        assert np.array_equal(got, want)
    slots = np.flatnonzero(active)                      # result slots of the bonds computed now
    assert np.array_equal(bres[slots], ref[7][slots])
