"""The engine's state arrays in named bundles: what the compiled step loop, the neighbour
search and the diagnostics take from a :class:`~dembpm.engine.simulation.Simulation`
(``Simulation._bundles``), and what the CUDA backend reads from it.  A kernel reads a bundle's
arrays by name (``P.x``, ``B.bstate``), never by position.  The bundles are built afresh for each
call from the simulation's arrays (views, no copies) and never stored: a checkpoint holds the
arrays themselves."""
from collections import namedtuple

#: particles: state, properties, loads, user ids
ParticleArrays = namedtuple("ParticleArrays", "x v w f t rad mass inertia mat fixed fext pid")
#: the half Verlet list (CSR), its live histories, cells, reference positions, each particle's bond list, the partner index, the entries' result slots and in-contact flags
ContactArrays = namedtuple("ContactArrays", "nbr_off nbr_j nbr_h live_off live_j live_h cnt cell_of order cell_start xref adj_off adj_b rev_off rev res touch")
#: bonds: ends, type, geometry, stored state, break state, ids, each particle block's bonds and break flag, result slots
BondArrays = namedtuple("BondArrays", "bL bR btype bd bL0 bxi bMn bMt bep bstate bbreak bevents bid blk_bond_off blk_broke bres")
#: walls: geometry, material, velocity schedules, reference positions, velocities, reactions (last, running sum, per block)
WallArrays = namedtuple("WallArrays", "wkind wp wa wr wmat st sv sn wref wv wf_last wf_sum wf_blk")
#: the bond-type and pair tables
Tables = namedtuple("Tables", "btab ptab")
#: per-block error records and largest displacements
BlockResults = namedtuple("BlockResults", "blk_err blk_disp")
#: the broken-bond log: step, bond id, ends (user ids), midpoint, cause, strain
BreakLog = namedtuple("BreakLog", "lstep lbond lL lR lpos lcause lstrain")
#: all of a simulation's bundles (``Simulation._bundles()``: the one way the CUDA backend reads a
#: member's arrays)
Bundles = namedtuple("Bundles", "P NB B W T S")
