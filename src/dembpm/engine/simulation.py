"""Python API of the engine: set up a system, run it, read its state and diagnostics.

Python owns configuration, validation and buffer sizes; the compiled loop
(:func:`dembpm.engine.kernels.run_steps`) owns the time steps.  See ARCHITECTURE.md.
"""
from __future__ import annotations

import logging
import math
import time as _time
import warnings
from dataclasses import dataclass

import numpy as np

from .. import _validate as V
from .. import layout as L
from .._jit import set_threads
from . import kernels as K
from .buffers import Buffers
from .consistency import check_state
from .diagnostics import diagnostics
from .materials import CONTACT_MODELS, BondModel, MaterialTable
from .neighbor import particle_bonds
from .state import BreakLog
from .timestep import PARTICLES, TimeStepWarning, advise, rayleigh_time
from .walls import CylinderWall, PlaneWall

log = logging.getLogger(__name__)


class SimulationError(RuntimeError):
    """The run became unstable. Attributes: step, particles (user ids), cause, outputs."""

    def __init__(self, message, step, particles, cause, outputs):
        super().__init__(message)
        self.step = step
        self.particles = particles
        self.cause = cause
        self.outputs = outputs


@dataclass(frozen=True)
class Particles:
    """Spheres: position [m] (N×3), radius [m] (N), material ids (N); optional velocity [m/s],
    angular_velocity [rad/s], fixed (N bool: moves with its prescribed velocity, ignores forces)
    and external_force [N] (N×3, constant load)."""
    position: np.ndarray
    radius: np.ndarray
    material: np.ndarray
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    fixed: np.ndarray | None = None
    external_force: np.ndarray | None = None

    def __post_init__(self):
        x = V.array("particles.position", self.position, "m", (-1, 3))
        n = x.shape[0]
        if n == 0:
            raise V.ParameterError("particles.position must hold at least one particle")
        object.__setattr__(self, "position", x)
        object.__setattr__(self, "radius", V.array("particles.radius", self.radius, "m", (n,), lo=0.0,
                                                   lo_open=True))
        object.__setattr__(self, "material", V.array("particles.material", self.material, "id", (n,),
                                                     dtype=np.int64, lo=0))
        for name, unit in (("velocity", "m/s"), ("angular_velocity", "rad/s"), ("external_force", "N")):
            val = getattr(self, name)
            object.__setattr__(self, name, np.zeros((n, 3)) if val is None and name != "external_force"
                               else None if val is None else V.array(f"particles.{name}", val, unit, (n, 3)))
        fixed = np.zeros(n, dtype=bool) if self.fixed is None else np.asarray(self.fixed, dtype=bool)
        if fixed.shape != (n,):
            raise V.ParameterError(f"particles.fixed must have shape ({n},), got {fixed.shape}")
        object.__setattr__(self, "fixed", fixed)

    def __len__(self):
        return self.position.shape[0]


@dataclass(frozen=True)
class Bonds:
    """Bonds between particles i and j (user particle ids) of bond type ``model`` (index into
    the simulation's bond models).  diameter [m]: default the model's diameter, capped at the
    smaller particle's diameter; length [m] (L0): default the current centre distance."""
    i: np.ndarray
    j: np.ndarray
    model: np.ndarray
    diameter: np.ndarray | None = None
    length: np.ndarray | None = None

    def __post_init__(self):
        i = V.array("bonds.i", self.i, "id", (-1,), dtype=np.int64, lo=0)
        nb = i.shape[0]
        object.__setattr__(self, "i", i)
        object.__setattr__(self, "j", V.array("bonds.j", self.j, "id", (nb,), dtype=np.int64, lo=0))
        model = np.full(nb, self.model) if np.ndim(self.model) == 0 else self.model
        object.__setattr__(self, "model", V.array("bonds.model", model, "id", (nb,), dtype=np.int64, lo=0))
        if self.diameter is not None:
            object.__setattr__(self, "diameter", V.array("bonds.diameter", self.diameter, "m", (nb,), lo=0.0,
                                                         lo_open=True))
        if self.length is not None:
            object.__setattr__(self, "length", V.array("bonds.length", self.length, "m", (nb,), lo=0.0,
                                                       lo_open=True))
        if np.any(self.i == self.j):
            raise V.ParameterError("bonds.i and bonds.j must differ (a bond joins two particles)")

    def __len__(self):
        return self.i.shape[0]


@dataclass
class Output:
    """Diagnostics at one output step (SI units)."""
    step: int
    time: float
    kinetic_energy: float            # translational + rotational [J]
    kinetic_energy_rotational: float
    bond_energy: float               # elastic energy in active bonds [J]
    contact_energy: float            # normal elastic energy stored in the contacts (each its model's law) [J]
    active_bonds: int
    contacts: int                    # particle–particle contacts (overlapping pairs)
    wall_contacts: int
    overlap_mean: float              # mean contact overlap [m]
    overlap_max: float               # largest contact overlap [m]
    overlap_mean_rel: float          # relative to the largest particle diameter [-]
    overlap_max_rel: float
    momentum: np.ndarray             # total linear momentum [kg m/s]
    angular_momentum: np.ndarray     # about the origin [kg m²/s]
    wall_position: np.ndarray        # W×3 [m]
    wall_displacement: np.ndarray    # W×3 since the start [m]
    wall_force: np.ndarray           # W×3 reaction on each wall at the last step [N]
    wall_force_mean: np.ndarray      # W×3 mean over the output interval [N]
    broken_bonds: int                # bonds broken since the start
    rebuilds: int                    # neighbour-list rebuilds since the start
    removed_particles: int = 0       # particles removed since the start (left the domain or pushed through a wall)
    through_wall: int = 0            # of those, the particles pushed through a wall (overlap_policy "continue")
    removed_kinetic_energy: float = 0.0   # kinetic energy they carried off [J]
    removed_momentum: np.ndarray = None   # momentum they carried off [kg m/s]


def morton_key(x, lo, h):
    """Z-order (Morton) key of the cells of size h [m] holding the points x: sorting by it puts
    spatial neighbours close in memory."""
    c = np.clip(((x - lo) / h).astype(np.int64), 0, 2 ** 21 - 1).astype(np.uint64)
    key = np.zeros(len(x), dtype=np.uint64)
    for bit in range(21):
        for ax in range(3):
            key |= ((c[:, ax] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + ax)
    return key


BACKENDS = ("cpu", "cuda")


def check_backend(backend) -> str:
    """The backend name, checked: ``"cpu"``, or ``"cuda"`` where numba-cuda and a GPU (or Numba's
    CUDA simulator) are there — else a one-line :class:`ParameterError` saying what is missing."""
    if backend not in BACKENDS:
        raise V.ParameterError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "cuda":
        from .cuda_backend import unavailable_reason
        reason = unavailable_reason()
        if reason:
            raise V.ParameterError(reason)
    return backend


def _as_walls(walls):
    out = []
    for w in walls:
        if not isinstance(w, (PlaneWall, CylinderWall)):
            raise V.ParameterError(f"walls must be PlaneWall or CylinderWall, got {type(w).__name__}")
        out.append(w)
    return out


class Simulation(Buffers):
    """A DEM-BPM system: particles, bonds, walls and materials, advanced by a compiled loop.

    Parameters (SI units): ``dt`` [s] (``None`` = the advisor's value), ``gravity`` [m/s²]
    (before mass scaling), ``mass_scaling`` s ≥ 1 (densities ×s, gravity ÷s), ``seed`` (fixes
    every random draw), ``skin`` [m] (Verlet skin, default 0.2 × the smallest radius),
    ``domain`` ((lo, hi) corners [m]), ``remove_escaped`` (a particle that leaves the domain is
    removed with its bonds, cause "left domain", and the run goes on, as in MUSEN — default; False:
    the run stops with a :class:`SimulationError`), ``rolling_limit`` (the rolling-friction torque
    resists a spin but never reverses it within a step, theory.md (22a) — default; False: applied
    in full, as MUSEN does), ``overlap_guard`` (a fraction of the smaller radius) and
    ``overlap_policy`` — ``"stop"`` (default): a contact overlap beyond the guard stops the run;
    ``"continue"`` (as MUSEN, which has no guard): pair overlaps beyond it go on (their largest is
    in the outputs), and a particle pushed into a wall beyond it is pushed through: removed with
    its bonds and counted (:attr:`n_through`, theory.md (48c)); NaN and a particle leaving the
    domain still stop or remove as above —, ``threads``, ``backend`` (``"cpu"``: the compiled
    CPU loop; ``"cuda"``: the same physics on an NVIDIA GPU, :mod:`dembpm.engine.cuda_backend`).

    Set-up runs in named steps (each a method below): check the inputs, choose the domain and
    the linked cells, place the particles (Morton order), bonds (sorted, grouped by particle block),
    walls, tables and parameters, neighbour buffers, time step.
    """

    def __init__(self, particles: Particles, materials: MaterialTable, *, bond_models=(), bonds=None,
                 walls=(), dt=None, gravity=(0.0, 0.0, -9.81), mass_scaling=1.0, seed=0, skin=None,
                 domain=None, contacts_between_bonded=True, overlap_guard=0.5, overlap_policy="stop", threads=1,
                 sort_particles=True, advisor_factor=0.1, remove_escaped=True, rolling_limit=True, backend="cpu"):
        self.backend = check_backend(backend)
        bonds = self._check_inputs(particles, materials, bond_models, bonds, walls)
        self._check_settings(gravity, mass_scaling, seed, overlap_guard, threads, contacts_between_bonded)
        self.overlap_policy = V.choice("overlap_policy", overlap_policy, tuple(L.OVERLAP_POLICIES))
        self.remove_escaped = bool(remove_escaped)
        self.rolling_limit = bool(rolling_limit)
        rmin = float(particles.radius.min())
        self.skin = 0.2 * rmin if skin is None else V.number("skin", skin, "m", 0.0, math.inf,
                                                              lo_open=True, hi_open=True)
        self.domain = self._choose_domain(particles, domain)
        cell, ncell = self._choose_cells(len(particles), float(particles.radius.max()))
        self._place_particles(particles, sort_particles)
        self._pblock = K.block_size(len(particles))
        self._init_bonds(bonds)
        self._init_walls()
        self._init_tables()
        self._pack_parameters(cell, ncell)
        self._alloc_buffers(ncell)
        self._choose_time_step(dt, advisor_factor)
        self.step = 0
        self.outputs: list[Output] = []
        self._interval_steps = 0
        self.wall_time_s = 0.0
        log.debug("simulation: %d particles, %d bonds, %d walls, dt %.4e s, %d cells", self.n_particles,
                  self.n_bonds, len(self.walls), self.dt, int(np.prod(ncell)))

    # ------------------------------------------------------------------ set-up steps
    def _check_inputs(self, particles, materials, bond_models, bonds, walls) -> Bonds:
        """Types, ids and counts of the inputs; sets materials, bond models and walls."""
        if not isinstance(particles, Particles):
            raise V.ParameterError("particles must be a dembpm.engine.Particles")
        if not isinstance(materials, MaterialTable):
            raise V.ParameterError("materials must be a dembpm.engine.MaterialTable")
        self.materials = materials
        self.bond_models = tuple(bond_models)
        for k, bm in enumerate(self.bond_models):
            if not isinstance(bm, BondModel):
                raise V.ParameterError(f"bond_models[{k}] must be a BondModel")
        bonds = Bonds(np.zeros(0, int), np.zeros(0, int), np.zeros(0, int)) if bonds is None else bonds
        if not isinstance(bonds, Bonds):
            raise V.ParameterError("bonds must be a dembpm.engine.Bonds")
        self.walls = _as_walls(walls)
        n = len(particles)
        nm = len(materials.materials)
        if particles.material.max() >= nm:
            raise V.ParameterError(f"particles.material has id {particles.material.max()}, but only {nm} "
                                   "materials are defined")
        self._wall_material_ids = [materials.index(w.material) for w in self.walls]
        if len(bonds):
            if max(bonds.i.max(), bonds.j.max()) >= n:
                raise V.ParameterError(f"bonds refer to particle ids up to {max(bonds.i.max(), bonds.j.max())}"
                                       f", but there are {n} particles (ids 0..{n - 1})")
            if bonds.model.max() >= len(self.bond_models):
                raise V.ParameterError(f"bonds.model has id {bonds.model.max()}, but {len(self.bond_models)} "
                                       "bond models are defined")
        return bonds

    def _check_settings(self, gravity, mass_scaling, seed, overlap_guard, threads, contacts_between_bonded):
        self.mass_scaling = V.number("mass_scaling", mass_scaling, "-", 1.0, math.inf, hi_open=True)
        self.gravity = np.asarray(V.vector("gravity", gravity, "m/s^2"))
        self.seed = V.integer("seed", seed, 0, 2 ** 63 - 1)
        self.overlap_guard = V.number("overlap_guard", overlap_guard, "fraction of radius", 0.0, 1.0,
                                      lo_open=True)
        self.threads = V.integer("threads", threads, 1)
        self.contacts_between_bonded = bool(contacts_between_bonded)

    def _choose_domain(self, particles, domain) -> tuple:
        """The (lo, hi) corners [m]: given, or the particles' box padded by half its size or 10
        diameters (whichever is larger), widened to hold every cylinder wall."""
        x0 = particles.position
        rmax = float(particles.radius.max())
        lo, hi = x0.min(axis=0), x0.max(axis=0)
        if domain is None:
            pad = np.maximum(0.5 * (hi - lo), 10.0 * 2 * rmax)
            dlo, dhi = lo - pad, hi + pad
            for w in self.walls:
                if isinstance(w, CylinderWall):
                    c = np.asarray(w.point)
                    dlo = np.minimum(dlo, c - w.radius - 2 * rmax)
                    dhi = np.maximum(dhi, c + w.radius + 2 * rmax)
            return dlo, dhi
        try:
            dlo, dhi = (np.asarray(V.vector("domain corner", c, "m")) for c in domain)
        except (TypeError, ValueError):
            raise V.ParameterError("domain must be ((xlo, ylo, zlo), (xhi, yhi, zhi)) in m") from None
        if np.any(dhi <= dlo):
            raise V.ParameterError(f"domain upper corner {dhi.tolist()} m must exceed the lower {dlo.tolist()} m")
        if np.any(x0 < dlo) or np.any(x0 > dhi):
            raise V.ParameterError("every particle must start inside the domain (m)")
        return dlo, dhi

    def _choose_cells(self, n: int, rmax: float) -> tuple:
        """Linked cells of edge ≥ 2 R_max + skin, coarsened until there are at most max(2N, 4096)."""
        dlo, dhi = self.domain
        extent = dhi - dlo
        cell = np.array([2.0 * rmax + self.skin] * 3)
        ncell = np.maximum(1, np.floor(extent / cell)).astype(np.int64)
        while np.prod(ncell) > max(2 * n, 4096):
            cell *= 1.25
            ncell = np.maximum(1, np.floor(extent / cell)).astype(np.int64)
        return extent / ncell, ncell

    def _place_particles(self, particles, sort_particles):
        """Particle arrays in Morton order of their starting cells (slot -> user id: ``_perm``)."""
        n = len(particles)
        rmax = float(particles.radius.max())
        x0 = particles.position
        perm = (np.argsort(morton_key(x0, self.domain[0], 2.0 * rmax), kind="stable") if sort_particles
                else np.arange(n))
        self._perm = perm                      # internal slot -> user id
        self._inv = np.empty(n, dtype=np.int64)
        self._inv[perm] = np.arange(n)         # user id -> internal slot
        dens = np.array([m.density for m in self.materials.materials]) * self.mass_scaling
        r = particles.radius[perm].copy()
        mat = particles.material[perm].astype(np.int32)
        mass = dens[mat] * 4.0 / 3.0 * math.pi * r ** 3                # theory.md (1)
        self._x = particles.position[perm].copy()
        self._v = particles.velocity[perm].copy()
        self._w = particles.angular_velocity[perm].copy()
        self._f = np.zeros((n, 3))
        self._t = np.zeros((n, L.N_TORQUE))       # columns TQ_*: torque, rolling part's size
        self._r = r
        self._m = mass
        self._I = 0.4 * mass * r ** 2
        self._mat = mat
        self._fixed = particles.fixed[perm].astype(np.int8)
        self._fext = (particles.external_force[perm].copy() if particles.external_force is not None
                      else np.zeros((0, 3)))
        self._pid = perm.astype(np.int32)

    def _init_bonds(self, bonds: Bonds):
        """Bonds with L < R (internal slots), sorted by (L, R) and grouped by the particle block of
        L; each particle's bonds listed by ascending slot (``_adj_off``/``_adj_b``: the
        gather order of its bond loads, and the bonded pairs the neighbour search may exclude)."""
        nb = len(bonds)
        lft = self._inv[bonds.i]
        rgt = self._inv[bonds.j]
        swap = lft > rgt
        lft, rgt = np.where(swap, rgt, lft), np.where(swap, lft, rgt)
        xu = self._x
        dist = np.linalg.norm(xu[lft] - xu[rgt], axis=1) if nb else np.zeros(0)
        model = bonds.model
        if bonds.diameter is not None:
            d = bonds.diameter.copy()
        else:
            dmod = np.array([bm.diameter for bm in self.bond_models])[model] if nb else np.zeros(0)
            d = np.minimum(dmod, 2.0 * np.minimum(self._r[lft], self._r[rgt]))
        L0 = bonds.length.copy() if bonds.length is not None else dist
        if nb and np.any(L0 <= 0):
            raise V.ParameterError("bond length L0 (m) must be positive: two bonded particles coincide")
        ids = np.arange(nb, dtype=np.int64)
        o = np.lexsort((rgt, lft))
        self._bL = lft[o].astype(np.int32)
        self._bR = rgt[o].astype(np.int32)
        self._btype = model[o].astype(np.int32)
        self._bd = d[o]
        self._bL0 = L0[o]
        self._bid = ids[o].astype(np.int32)
        # the bonds of particle block c (those whose L lies in it): blk_bond_off[c] … blk_bond_off[c+1]-1
        nblk = self._n_particle_blocks()
        self._blk_bond_off = np.searchsorted(self._bL, np.arange(nblk + 1) * self._pblock).astype(np.int64)
        self._blk_broke = np.zeros(nblk, dtype=np.int8)     # 1: a bond of the block broke this step
        self._bond_slot = np.empty(nb, dtype=np.int64)
        self._bond_slot[self._bid] = np.arange(nb)     # user bond id -> slot
        self._bxi = np.zeros((nb, 3))
        self._bMn = np.zeros(nb)
        self._bMt = np.zeros((nb, 3))
        self._bep = np.zeros(nb)
        self._bstate = np.zeros(nb, dtype=np.int8)
        self._bbreak = np.full(nb, -1, dtype=np.int64)
        self._bevents = np.zeros(nb, dtype=np.int32)
        self._bres = np.zeros((nb, L.N_RB))            # each bond's loads of the current step (RB_*)
        n = len(self._x)
        self._adj_off = np.zeros(n + 1, dtype=np.int64)
        self._adj_b = np.zeros(2 * nb, dtype=np.int32)
        particle_bonds(self._bL, self._bR, n, self._adj_off, self._adj_b)

    def _init_walls(self):
        """Wall geometry, materials, velocity-schedule knots and reaction accumulators."""
        nw = len(self.walls)
        kmax = max([len(w.velocity.times) for w in self.walls] + [1])
        self._wkind = np.array([w.kind for w in self.walls], dtype=np.int32)
        self._wp = np.array([w.point for w in self.walls], dtype=float).reshape(nw, 3)
        self._wp0 = self._wp.copy()
        self._wa = np.array([w.axis for w in self.walls], dtype=float).reshape(nw, 3)
        self._wr = np.array([w.radius for w in self.walls], dtype=float)
        self._wmat = np.array(self._wall_material_ids, dtype=np.int32)
        self._st = np.zeros((nw, kmax))
        self._sv = np.zeros((nw, kmax, 3))
        self._sn = np.zeros(nw, dtype=np.int32)
        for k, w in enumerate(self.walls):
            m = len(w.velocity.times)
            self._st[k, :m] = w.velocity.times
            self._sv[k, :m] = w.velocity.velocities
            self._sn[k] = m
        self._wref = self._wp.copy()
        self._wv = np.zeros((nw, 3))
        self._wf_last = np.zeros((nw, 3))
        self._wf_sum = np.zeros((nw, 3))
        nblk = self._n_particle_blocks()
        self._wf_blk = np.zeros((nblk, nw, 3))
        self._blk_err = np.zeros((nblk, L.N_ERR), dtype=np.int64)
        self._blk_disp = np.zeros(nblk)

    def _init_tables(self):
        """The bond-type table (columns ``T_*``) and the pair table (columns ``P_*``)."""
        self._btab = (np.array([bm.table_row() for bm in self.bond_models]) if self.bond_models
                      else np.zeros((1, L.N_TYPE_COLUMNS)))
        self._ptab = self.materials.pair_table()

    def _pack_parameters(self, cell, ncell):
        """Float parameters ``fp`` (slots ``FP_*``), integer parameters ``ip`` (``IP_*``), status."""
        dlo, dhi = self.domain
        self._fp = np.zeros(L.N_FP)
        self._fp[L.FP_GX:L.FP_GZ + 1] = self.gravity / self.mass_scaling        # theory.md (3)
        self._fp[L.FP_SKIN] = self.skin
        self._fp[L.FP_GUARD] = self.overlap_guard
        self._fp[L.FP_LO:L.FP_LO + 3] = dlo
        self._fp[L.FP_HI:L.FP_HI + 3] = dhi
        self._fp[L.FP_CELL:L.FP_CELL + 3] = cell
        self._ip = np.zeros(L.N_IP, dtype=np.int64)
        self._ip[L.IP_SEED] = self.seed
        self._ip[L.IP_BONDED_CONTACTS] = int(self.contacts_between_bonded)
        self._ip[L.IP_OVERLAP_POLICY] = L.OVERLAP_POLICIES[self.overlap_policy]
        self._ip[L.IP_FIRST] = 1
        self._ip[L.IP_NCELL:L.IP_NCELL + 3] = ncell
        self._ip[L.IP_REBUILD] = 1
        self._ip[L.IP_STAGES] = L.ALL_STAGES
        self._ip[L.IP_PBLOCK] = self._pblock
        self._ip[L.IP_REMOVE_ESCAPED] = int(self.remove_escaped)
        self._ip[L.IP_ROLLING_LIMIT] = int(self.rolling_limit)
        one = self._mat.size > 0 and bool(np.all(self._mat == self._mat[0]))   # materials never change
        self._ip[L.IP_ONE_MATERIAL] = int(self._mat[0]) if one else -1
        self._status = np.zeros(L.N_STATUS, dtype=np.int64)

    def _choose_time_step(self, dt, advisor_factor):
        """The advisor's step (theory.md (8)) or the given one, with a warning if it is larger."""
        self.advice = self.time_step_advice(advisor_factor)
        if dt is None:
            self.dt = self.advice.advised_s
        else:
            self.dt = V.number("dt", dt, "s", 0.0, math.inf, lo_open=True, hi_open=True)
            if self.dt > self.advice.advised_s:
                warnings.warn(f"dt = {self.dt:.3e} s exceeds the {self.advice}", TimeStepWarning, stacklevel=3)
        self._fp[L.FP_DT] = self.dt

    def set_time_step(self, dt) -> None:
        """Change the time step [s] before the first step (e.g. the members of a batch, which
        share one); a warning if it exceeds the advisor's."""
        if self.step != 0:
            raise V.ParameterError(f"set_time_step: only before the first step (this run is at step {self.step})")
        self.dt = V.number("dt", dt, "s", 0.0, math.inf, lo_open=True, hi_open=True)
        if self.dt > self.advice.advised_s:
            warnings.warn(f"dt = {self.dt:.3e} s exceeds the {self.advice}", TimeStepWarning, stacklevel=2)
        self._fp[L.FP_DT] = self.dt

    def time_step_advice(self, factor=0.1):
        """The advisor of theory.md (5)–(8) for this system (uses mass-scaled densities)."""
        mats = self.materials.materials
        rho = np.array([m.density for m in mats])[self._mat] * self.mass_scaling
        E = np.array([m.youngs_modulus for m in mats])[self._mat]
        nu = np.array([m.poisson_ratio for m in mats])[self._mat]
        present = np.unique(self._mat).tolist()
        mmin = {k: float(self._m[self._mat == k].min()) for k in present}
        t_r = {k: rayleigh_time(self._r[self._mat == k], rho[self._mat == k], E[self._mat == k], nu[self._mat == k])
               for k in present}            # the Rayleigh time of each particle material's particles
        contact = {}        # model name -> its smallest critical time over its contacts that can occur
        for p, q, wall in self._possible_contacts():
            model = CONTACT_MODELS[self.materials.pair(p, q).model]
            ms = mmin[p] if wall else mmin[p] * mmin[q] / (mmin[p] + mmin[q])
            tr = t_r[p] if wall else min(t_r[p], t_r[q])
            ks = tuple(self._ptab[p, q, L.P_COEF:L.P_COEF + len(model.coefficient_names)].tolist())
            contact[model.name] = min(contact.get(model.name, math.inf), model.critical_time(ks, ms, tr))
        bonds = {}
        if len(self._bL):
            area = math.pi * self._bd ** 2 / 4
            bonds = dict(bond_m_min=np.minimum(self._m[self._bL], self._m[self._bR]),
                         bond_E=np.array([bm.youngs_modulus for bm in self.bond_models])[self._btype],
                         bond_G=np.array([bm.shear_modulus for bm in self.bond_models])[self._btype],
                         bond_area=area, bond_L0=self._bL0)
        if not contact and not bonds:        # nothing can touch: the particles' own Rayleigh time
            contact[PARTICLES] = rayleigh_time(self._r, rho, E, nu)
        return advise(contact, **bonds, factor=factor)

    def _possible_contacts(self) -> list:
        """(p, q, wall) for every material pair whose contact can occur: two particles of materials
        p ≤ q (two of them for a like pair), or a particle of material p and a wall of material q."""
        ids, counts = np.unique(self._mat, return_counts=True)
        count = dict(zip(ids.tolist(), counts.tolist()))
        out = [(p, q, False) for p in count for q in count if p < q or (p == q and count[p] > 1)]
        out += [(p, q, True) for p in count for q in sorted(set(self._wall_material_ids))]
        return out

    # ------------------------------------------------------------------ running
    def run(self, steps: int, output_interval: int | None = None, callback=None) -> list[Output]:
        """Advance ``steps`` time steps, recording an :class:`Output` every ``output_interval``
        steps (and at the end); ``callback(sim, output)`` is called at each output.

        One time step, as the compiled loop runs it (the stages are numbered as the helpers of
        ``kernels.run_steps``; ARCHITECTURE.md shows this same text)::

            1. neighbour list, if the rebuild flag is set (first step; a particle or wall moved
               more than skin/2; a bond broke while bonded contacts are off): live histories ->
               cells -> count (overflow? return: Python enlarges the buffer, the step is
               repeated) -> fill with history by pair identity, each particle's pairs in
               ascending partner order, then its walls -> partner index (the entries
               (i, j) of each j, ascending)
            2. wall velocities v_w(t − dt/2); the blocks' partial results cleared
            3. the sweep over particle blocks (an element — entry (i, j > i) or wall of i,
               bond (L, R > L) — belongs to the block of i or L; the blocks are split into
               one contiguous range per thread):
               (a) parallel over the blocks of all ranges but the last: their "boundary"
                   elements, whose j or R lies in a later range
               (b) parallel over ranges, each range's blocks in order; for block c:
                   its other entries, SIMD_PAIRS at a time (touching pairs gathered, their
                   geometry and contact_force vectorised across them; one loop-invariant
                   pair-table row when the pairs share one, else each pair's row gathered):
                     if overlap: contact_force(the material pair's row: dispatch on its
                                 model id) -> res[e] = (F, n × F_t, μ_r |F_n,el|),
                                 touch[e] = 1, history updated
                     else: history = 0, touch[e] = 0      # forgotten on separation
                     wall entries alike; their reactions summed per block (entry order)
                     an overlap beyond the guard: an error (policy "stop"), or (policy
                       "continue") a pair goes on and a particle in a wall is marked
                       MOTION_THROUGH (pushed through it)
                   its other bonds, SIMD_BONDS at a time: the active ones gathered (an end
                     removed? break, "left domain"), bond_step (kinematics, law, breakage)
                     vectorised across them without random draws (the law id a constant
                     when all of them crack); in bond order: a draw due? bond_step again
                     for this bond, with it; bres[b] = (F_L, T_L, T_R), or the break
                     record (midpoint, strain)
                   each particle i of c (integrate_block):
                     F_i = m_i g / s + F_ext,i; gather_loads: − the entries it is the
                       partner of (ascending), + the sum of its own entries, ± its active
                       bonds (ascending slot); T_i = r_i ΣC − r_i Σm_r ω̂_i
                       (body_torque: (22), (23))
                     v += h F/m, x += dt v              # h = dt/2 on the first step
                     ω ← limited_spin(ω, h T/I, h ΣM_r/I): rolling never reverses ω (22a)
                     NaN/Inf and domain checks (a marked one counted for removal);
                       displacement since the last rebuild
                   (no later block's element reads block c's particles: j > i, R > L)
            4. the bonds broken in this step into the log (serial, bond order; log full?
               return: Python enlarges it and resumes after stage 3)
            5. wall reactions: the blocks' partials summed in block order (last value,
               running sum over the output interval)
            6. walls: p += dt v_w(t + dt/2); rebuild flag if one moved > skin/2
            7. particles that left the domain (remove_escaped, default) or were pushed
               through a wall: removed in block order — v = ω = 0, kinetic energy and
               momentum booked, counted, state MOTION_REMOVED, rebuild; their bonds break
               ("left domain") in the next step
            8. rebuild flag from the displacements; instability (NaN, domain if removal is
               off, overlap guard under policy "stop")? return: Python records, calls
               back, raises

        Python is entered only at output intervals and on buffer overflow.  With
        ``backend="cuda"`` the same step runs as the kernels listed (in launch order) in
        :mod:`dembpm.engine.cuda_backend`: Python launches them once per step and reads two
        flags back; the arrays come back at the output.
        """
        steps = V.integer("steps", steps, 0)
        interval = steps if output_interval is None else V.integer("output_interval", output_interval, 1)
        set_threads(self.threads)
        self._ip[L.IP_THREADS] = self.threads
        target = self.step + steps
        t_start = _time.perf_counter()
        while self.step < target:
            to_output = interval - (self._interval_steps % interval) if interval else target - self.step
            nrun = min(target - self.step, to_output)
            if self.backend == "cuda":
                from . import cuda_backend
                done = cuda_backend.run_steps(self, nrun)
            else:
                done = K.run_steps(*self._step_args(nrun))
            self.step += done
            self._interval_steps += done
            code = self._status[L.S_CODE]
            self._status[L.S_CODE] = L.ST_OK
            if code == L.ST_NBR_OVERFLOW:
                self._grow("_nbr_j", "_nbr_h", self._status[L.S_NEED])
                continue
            if code == L.ST_LIVE_OVERFLOW:
                self._grow("_live_j", "_live_h", self._status[L.S_NEED])
                continue
            if code == L.ST_LOG_FULL:
                at = self._status[L.S_RESUME]
                while at >= 0:
                    n = self._status[L.S_LOGN]
                    self._log_alloc(2 * self._log[0].shape[0], keep=n)
                    P, NB, B, W, T, S = self._bundles()
                    at = K.collect_breaks(self.step, at, self._pid, B, BreakLog(*self._log), self._status)
                self._ip[L.IP_RESUME_MID] = 1
                continue
            if code == L.ST_UNSTABLE:
                self.wall_time_s += _time.perf_counter() - t_start
                self._raise_unstable(callback)
            if self._interval_steps % interval == 0 or self.step == target:
                out = self._record()
                if callback is not None:
                    callback(self, out)
        self.wall_time_s += _time.perf_counter() - t_start
        return self.outputs

    def _raise_unstable(self, callback):
        out = self._record()
        if callback is not None:
            callback(self, out)
        i, j = int(self._status[L.S_I]), int(self._status[L.S_J])
        cause = L.ERR_NAMES[int(self._status[L.S_CAUSE])]
        parts = [int(self._pid[i])]
        desc = f"particle {parts[0]}"
        if j >= 0:
            parts.append(int(self._pid[j]))
            desc += f" and particle {parts[1]}"
        elif j != L.NO_PARTNER:
            desc += f" and wall {-1 - j} ({self.walls[-1 - j].name})"
        step = int(self._status[L.S_STEP])
        msg = f"unstable at step {step} (t = {step * self.dt:.6e} s): {cause}: {desc}"
        log.error(msg)
        raise SimulationError(msg, step, parts, cause, list(self.outputs))

    def _diagnostics(self) -> Output:
        P, NB, B, W, T, S = self._bundles()
        d = np.zeros(L.N_DIAG)
        diagnostics(P, NB, B, W, T, d)
        nc = d[L.D_N_PP] + d[L.D_N_PW]
        dmax = 2.0 * float(self._r.max())
        ov_mean = d[L.D_OV_SUM] / nc if nc else 0.0
        ns = max(self._interval_steps, 1)
        return Output(
            step=self.step, time=self.step * self.dt,
            kinetic_energy=d[L.D_KE_TRANS] + d[L.D_KE_ROT], kinetic_energy_rotational=d[L.D_KE_ROT],
            bond_energy=d[L.D_E_BOND], contact_energy=d[L.D_E_CONTACT], active_bonds=int(d[L.D_N_BONDS]),
            contacts=int(d[L.D_N_PP]), wall_contacts=int(d[L.D_N_PW]), overlap_mean=ov_mean,
            overlap_max=d[L.D_OV_MAX], overlap_mean_rel=ov_mean / dmax, overlap_max_rel=d[L.D_OV_MAX] / dmax,
            momentum=d[L.D_PX:L.D_PZ + 1].copy(), angular_momentum=d[L.D_LX:L.D_LZ + 1].copy(),
            wall_position=self._wp.copy(), wall_displacement=self._wp - self._wp0,
            wall_force=self._wf_last.copy(), wall_force_mean=self._wf_sum / ns,
            broken_bonds=int(self._status[L.S_LOGN]), rebuilds=int(self._ip[L.IP_NREBUILD]),
            removed_particles=int(self._status[L.S_NREMOVED]), through_wall=int(self._status[L.S_NTHROUGH]),
            removed_kinetic_energy=float(self._fp[L.FP_REMOVED_KE]),
            removed_momentum=self._fp[L.FP_REMOVED_P:L.FP_REMOVED_P + 3].copy())

    def _record(self) -> Output:
        out = self._diagnostics()
        before = self.outputs[-1].removed_particles if self.outputs else 0
        if out.removed_particles > before:
            log.info("step %d: %d particle(s) left the domain and were removed (%d in all)", self.step,
                     out.removed_particles - before, out.removed_particles)
        self._wf_sum[:] = 0.0
        self._interval_steps = 0
        self.outputs.append(out)
        return out

    def compile(self) -> None:
        """Compile the CPU step loop for this simulation's arrays now, or load it from the cache
        (a no-op when this process has it): what the first :meth:`run` would do first.  The runner
        calls it before its stop handler is in place, so that a Ctrl-C during a first compile
        (about a minute on a fresh install) stops at once instead of at the end of the first chunk.
        Nothing of the state changes.  The CUDA backend compiles at its first launch."""
        if self.backend == "cuda":
            return
        import numba
        K.run_steps.compile(tuple(numba.typeof(a) for a in self._step_args(0)))

    def _step_args(self, nsteps: int) -> tuple:
        """The arguments of ``kernels.run_steps`` for ``nsteps`` steps from now (one place, so that
        :meth:`compile` compiles the very signature :meth:`run` calls)."""
        P, NB, B, W, T, S = self._bundles()
        return (nsteps, self.step, P, NB, B, W, T, S, BreakLog(*self._log), self._fp, self._ip, self._status)

    def current_output(self) -> Output:
        """The diagnostics of the current state, without recording them (the running wall-force
        mean is that of the steps since the last output)."""
        return self._diagnostics()

    def set_stages(self, contacts: bool = True, bonds: bool = True, integrate: bool = True) -> None:
        """Profiling only: switch stages of the step off (a normal run has all on).  With
        integration off the positions are frozen."""
        self._ip[L.IP_STAGES] = ((L.STAGE_CONTACTS if contacts else 0) | (L.STAGE_BONDS if bonds else 0)
                                 | (L.STAGE_INTEGRATE if integrate else 0))

    # ------------------------------------------------------------------ counts and materials
    @property
    def n_particles(self) -> int:
        return int(self._x.shape[0])

    @property
    def n_bonds(self) -> int:
        """Bonds created (active or broken)."""
        return int(self._bL.shape[0])

    @property
    def block_count(self) -> int:
        """Particle blocks: the units of work of a step (a block's contacts and bonds, then its
        particles' gather and integration)."""
        return self._n_particle_blocks()

    @property
    def n_active_bonds(self) -> int:
        return int(np.count_nonzero(self._bstate == L.CAUSE_NONE))

    @property
    def n_broken_bonds(self) -> int:
        return int(self._status[L.S_LOGN])

    @property
    def n_removed(self) -> int:
        """Particles removed so far (they left the domain or were pushed through a wall)."""
        return int(self._status[L.S_NREMOVED])

    @property
    def n_through(self) -> int:
        """Of the removed particles, those pushed through a wall (``overlap_policy="continue"``)."""
        return int(self._status[L.S_NTHROUGH])

    @property
    def removed(self) -> np.ndarray:
        """True for each particle (user order) that was removed."""
        return self._user(self._fixed == L.MOTION_REMOVED)

    @property
    def rebuilds(self) -> int:
        """Neighbour-list rebuilds so far."""
        return int(self._ip[L.IP_NREBUILD])

    @property
    def neighbour_entries(self) -> int:
        """Entries of the current half Verlet list (pairs within the skin, and wall entries)."""
        return int(self._nbr_off[-1])

    @property
    def material(self) -> np.ndarray:
        """Material id of each particle (user order)."""
        return self._user(self._mat)

    # ------------------------------------------------------------------ walls
    @property
    def wall_position(self) -> np.ndarray:
        """Current reference point of each wall [m] (W×3)."""
        return self._wp.copy()

    @property
    def wall_initial_position(self) -> np.ndarray:
        """Reference point of each wall at the start [m] (W×3)."""
        return self._wp0.copy()

    @property
    def wall_velocity(self) -> np.ndarray:
        """Velocity of each wall [m/s] at the current time (W×3), from its schedule (the compiled
        loop's rule)."""
        from ..physics.walls import schedule_velocity
        return np.array([schedule_velocity(self._st[k], self._sv[k], self._sn[k], self.time)
                         for k in range(len(self.walls))], dtype=float).reshape(len(self.walls), 3)

    def set_wall_motion(self, k: int, point=None, velocity=None, reset_reference: bool = True) -> None:
        """Move wall ``k`` to ``point`` [m] and/or give it a constant ``velocity`` [m/s] from now on
        (e.g. the punch after a bed has settled); ``reset_reference``: displacements count from
        here.  The neighbour list is rebuilt next step."""
        k = V.integer("wall index", k, 0, len(self.walls) - 1)
        if point is not None:
            self._wp[k] = V.vector(f"{self.walls[k].name}.point", point, "m")
        if velocity is not None:
            v = V.vector(f"{self.walls[k].name}.velocity", velocity, "m/s")
            self._st[k, :] = 0.0
            self._sv[k, :] = 0.0
            self._sv[k, 0] = v
            self._sn[k] = 1
        if reset_reference:
            self._wp0[k] = self._wp[k]
        self._ip[L.IP_REBUILD] = 1

    def set_gravity(self, gravity) -> None:
        """Gravity [m/s²] (before mass scaling: the loop applies gravity / mass_scaling) from the
        next step on."""
        self.gravity = np.asarray(V.vector("gravity", gravity, "m/s^2"))
        self._fp[L.FP_GX:L.FP_GZ + 1] = self.gravity / self.mass_scaling        # theory.md (3)

    def wall_force(self):
        """Reaction force [N] on each wall at the last step (W×3)."""
        return self._wf_last.copy()

    # ------------------------------------------------------------------ state, user order
    @property
    def time(self) -> float:
        return self.step * self.dt

    def _user(self, a):
        out = np.empty_like(a)
        out[self._perm] = a
        return out

    @property
    def position(self):
        return self._user(self._x)

    @property
    def velocity(self):
        """Velocities [m/s] at the last half step (leapfrog)."""
        return self._user(self._v)

    @property
    def angular_velocity(self):
        """Angular velocities [rad/s] at the last half step."""
        return self._user(self._w)

    @property
    def force(self):
        """Total force [N] on each particle in the last step (gravity included)."""
        return self._user(self._f)

    @property
    def torque(self):
        return self._user(self._t[:, L.TQ_X:L.TQ_X + 3])

    @property
    def radius(self):
        return self._user(self._r)

    @property
    def mass(self):
        """Mass [kg] (mass-scaled)."""
        return self._user(self._m)

    @property
    def inertia(self):
        return self._user(self._I)

    def set_position(self, position):
        """Overwrite positions [m] (user order, N×3); the neighbour list is rebuilt next step."""
        n = len(self._x)
        x = V.array("position", position, "m", (n, 3))
        lo, hi = self.domain
        if np.any(x < lo) or np.any(x > hi):
            raise V.ParameterError("position: every particle must stay inside the domain (m)")
        self._x[:] = x[self._perm]
        self._ip[L.IP_REBUILD] = 1

    def set_velocity(self, velocity=None, angular_velocity=None):
        """Overwrite velocities [m/s] / angular velocities [rad/s] (user order, N×3)."""
        n = len(self._x)
        if velocity is not None:
            self._v[:] = V.array("velocity", velocity, "m/s", (n, 3))[self._perm]
        if angular_velocity is not None:
            self._w[:] = V.array("angular_velocity", angular_velocity, "rad/s", (n, 3))[self._perm]

    def set_external_force(self, force):
        """Overwrite the constant external loads [N] (user order, N×3)."""
        n = len(self._x)
        self._fext = V.array("external_force", force, "N", (n, 3))[self._perm].copy()

    def bond_state(self) -> dict:
        """Bond arrays in user bond order (SI units)."""
        s = self._bond_slot
        d = self._bd[s]
        A = math.pi * d ** 2 / 4
        I = math.pi * d ** 4 / 64
        n = self._x[self._bL] - self._x[self._bR]
        n = (n / np.linalg.norm(n, axis=1, keepdims=True))[s] if len(s) else np.zeros((0, 3))
        E = self._btab[self._btype, L.T_E][s] if len(s) else np.zeros(0)
        G = self._btab[self._btype, L.T_G][s] if len(s) else np.zeros(0)
        return dict(i=self._pid[self._bL][s], j=self._pid[self._bR][s], model=self._btype[s], diameter=d,
                    area=A, I=I, J=2 * I, L0=self._bL0[s], E=E, G=G, shear_displacement=self._bxi[s],
                    normal_moment=self._bMn[s][:, None] * n, tangential_moment=self._bMt[s],
                    plastic_strain=self._bep[s], events=self._bevents[s], active=self._bstate[s] == L.CAUSE_NONE,
                    break_step=self._bbreak[s], break_cause=self._bstate[s].astype(np.int64))

    @property
    def broken_bonds(self) -> dict:
        """The broken-bond log: step, time [s], bond id, particles i and j (bond's ends, L/R),
        midpoint position [m], cause (text), strain at break [-]."""
        n = int(self._status[L.S_LOGN])
        lstep, lbond, lL, lR, lpos, lcause, lstrain = (a[:n].copy() for a in self._log)
        return dict(step=lstep, time=lstep * self.dt, bond=lbond, i=lL, j=lR, position=lpos,
                    cause=np.array([L.CAUSE_NAMES[int(c)] for c in lcause], dtype=object),
                    strain=lstrain)

    def contact_pairs(self) -> set:
        """Set of overlapping particle pairs (user ids, i < j) from the engine's neighbour list
        (a half list: each pair once, under its lower internal index)."""
        pairs = set()
        x, r = self._x, self._r
        for i in range(len(x)):
            for e in range(self._nbr_off[i], self._nbr_off[i + 1]):
                j = int(self._nbr_j[e])
                if j > i and np.linalg.norm(x[j] - x[i]) < r[i] + r[j]:
                    a, b = int(self._pid[i]), int(self._pid[j])
                    pairs.add((min(a, b), max(a, b)))
        return pairs

    def check_state(self) -> None:
        """Raise :class:`~dembpm.engine.consistency.StateError` naming the first array that does
        not fit the others (dtype, shape, index ranges, offsets, parameters, break log): the
        check a simulation rebuilt from a file passes before any compiled code reads it."""
        check_state(self)

    def device_memory_bytes(self) -> dict | None:
        """CUDA backend: bytes of the device arrays at the last run (particles, contacts, bonds,
        total); None before a CUDA run."""
        return dict(self._device_bytes) if getattr(self, "_device_bytes", None) else None
