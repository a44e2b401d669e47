"""Agglomerates (granules) of bonded spheres: LF / uncoated (core only) and HF (core + coating
shell), their bonds by material pair, a summary, templates on disk, and engine objects.

Generation (theory.md, section 7; the study's Table 2):

1. core: N = round((1 − φ)(D_core/d)³) spheres packed in the core sphere (granules/packing.py);
2. HF only — shell: N_s = round((1 − φ_s)(D³ − D_core³)/d_s³) coating spheres placed at random
   fully inside the shell volume (between the core sphere D_core and the outer sphere D) and
   relaxed against each other and the (fixed) core, confined to that volume;
3. the packing (``relax_mode``, default the preset's ``structure.packing``):
   ``"force-biased"`` (default of every study preset) — MUSEN's force-biased generator
   (granules/force_biased.py), stopped by its iteration limit with small overlaps over many pairs
   (LF: ~1650 overlapping pairs, mean 1.9 %, max ~7–9 % of d); the bonds are made on that packing
   as generated (pre-stressed), as the study did;
   ``"free"`` — overlap relaxation, then the whole granule relaxes without confinement until the
   largest overlap is below 0.1 % of the smallest diameter, so that bonds are created at rest
   (a deviation from the study: the LF granule grows to ~2.40 mm, ~6 % fewer bonds);
   ``"confined"`` keeps the confined overlap-relaxed packing with its residual overlaps
   (~3 % mean, ~15 % max of d): few but deep overlaps, most bonds break on release;
4. bonds: every pair whose surface gap lies in the window of its material pair (core–core:
   core window; pairs with a coating sphere: coating window), diameter = the pair's bond
   diameter capped at the smaller particle's diameter, L0 = centre distance.
"""
from __future__ import annotations

import json
import logging
import math
import zipfile
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .. import _validate as V
from ..engine.simulation import Bonds, Particles
from ..io.atomic import atomic_write
from . import checks
from .bonds import gap_window_pairs
from .force_biased import force_biased
from .packing import pack_sphere, particle_count, relax
from .presets import PACKINGS, PAIR_KINDS, Preset

CORE_ID, COATING_ID = 0, 1
TYPE_NAMES = PAIR_KINDS           # bond type ids: 0 core-core, 1 core-coating, 2 coating-coating
FORMAT = "dembpm-agglomerate-1"
RELAX_MODES = PACKINGS          # see presets.PACKINGS
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Agglomerate:
    """One granule, centred on its centroid. SI units."""
    position: np.ndarray        # N×3 [m]
    radius: np.ndarray          # N [m]
    material: np.ndarray        # N: 0 core, 1 coating
    bond_i: np.ndarray
    bond_j: np.ndarray
    bond_type: np.ndarray       # 0 core-core, 1 core-coating, 2 coating-coating
    bond_diameter: np.ndarray   # [m]
    bond_length: np.ndarray     # L0 [m]
    preset: str = ""
    seed: int = 0
    relax: str = "force-biased"

    def __len__(self):
        return len(self.radius)

    @property
    def n_bonds(self) -> int:
        return len(self.bond_i)

    @property
    def height(self) -> float:
        """Height [m]: from the lowest sphere's bottom to the highest one's top (the plates' gap
        of an SPT)."""
        return float(np.max(self.position[:, 2] + self.radius) - np.min(self.position[:, 2] - self.radius))

    @property
    def diameter(self) -> float:
        """Outer diameter [m]: twice the largest distance of a sphere's surface from the centroid."""
        c = self.position.mean(axis=0)
        return 2.0 * float(np.max(np.linalg.norm(self.position - c, axis=1) + self.radius))

    def mass(self, preset: Preset, scaled: bool = False) -> float:
        """Mass [kg] from the preset's densities (unscaled unless ``scaled``)."""
        rho = np.array([preset.core.density, preset.coating.density if preset.coating else 0.0])[self.material]
        m = float(np.sum(rho * 4.0 / 3.0 * math.pi * self.radius ** 3))
        return m * preset.mass_scaling if scaled else m

    def summary(self) -> dict:
        """Counts per type, porosity, coordination, overlaps (relative to the largest diameter)."""
        D = self.diameter
        x, r = self.position, self.radius
        pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
        ov = (r[pairs[:, 0]] + r[pairs[:, 1]] - np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
              if len(pairs) else np.zeros(0))
        ov = ov[ov > 0]
        dmax = 2.0 * float(r.max())
        vs = float(np.sum(4.0 / 3.0 * math.pi * r ** 3))
        return {
            "preset": self.preset, "seed": self.seed, "relax": self.relax,
            "n_particles": int(len(r)),
            "n_core": int(np.sum(self.material == CORE_ID)), "n_coating": int(np.sum(self.material == COATING_ID)),
            "n_bonds": int(self.n_bonds),
            "n_bonds_by_type": {TYPE_NAMES[k]: int(np.sum(self.bond_type == k)) for k in range(3)},
            "diameter_m": D,
            "porosity": 1.0 - vs / (math.pi / 6.0 * D ** 3),
            "coordination": 2.0 * self.n_bonds / len(r),
            "contacts": int(len(ov)),
            "overlap_mean_rel": float(ov.mean() / dmax) if len(ov) else 0.0,
            "overlap_p90_rel": float(np.percentile(ov, 90) / dmax) if len(ov) else 0.0,
            "overlap_p99_rel": float(np.percentile(ov, 99) / dmax) if len(ov) else 0.0,
            "overlap_max_rel": float(ov.max() / dmax) if len(ov) else 0.0,
        }

    # ------------------------------------------------------------------ engine objects
    def particles(self, material_ids=(0, 1)) -> Particles:
        """Engine particles; ``material_ids`` maps core/coating to ids of the material table."""
        return Particles(self.position, self.radius, np.asarray(material_ids)[self.material])

    def bonds(self) -> Bonds:
        return Bonds(self.bond_i, self.bond_j, self.bond_type, diameter=self.bond_diameter,
                     length=self.bond_length)

    # ------------------------------------------------------------------ templates
    def save(self, path: str) -> str:
        """Write the granule to ``path`` (.npz), atomically. Returns the path."""
        meta = json.dumps({"format": FORMAT, "preset": self.preset, "seed": self.seed, "relax": self.relax})

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez(fh, position=self.position, radius=self.radius, material=self.material,
                         bond_i=self.bond_i, bond_j=self.bond_j, bond_type=self.bond_type,
                         bond_diameter=self.bond_diameter, bond_length=self.bond_length, meta=np.array(meta))
        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str) -> "Agglomerate":
        """The template written by :meth:`save`, its arrays checked (kinds, shapes, ranges, bond ends:
        :mod:`dembpm.granules.checks`); anything else is one :class:`ParameterError` naming the file."""
        what = "not a readable dembpm agglomerate template (.npz)"
        try:
            with open(path, "rb") as fh:
                z = np.load(fh, allow_pickle=False)
                if not isinstance(z, np.lib.npyio.NpzFile):
                    raise V.ParameterError(f"{path}: {what}: a single array, not an .npz archive")
                with z:
                    if "meta" not in z.files:
                        raise V.ParameterError(f"{path}: {what}: no 'meta' entry")
                    meta = json.loads(str(z["meta"]))
                    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
                        raise V.ParameterError(f"{path}: not a dembpm agglomerate template (format "
                                               f"{meta.get('format') if isinstance(meta, dict) else None!r})")
                    a = checks.arrays(path, {n: z[n] for n, *_ in checks.ARRAYS if n in z.files})
        except V.ParameterError:
            raise
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
            raise V.ParameterError(f"{path}: {what}: {type(e).__name__}: {e}"[:400]) from None
        labels = {k: meta.get(k) for k in ("preset", "seed", "relax")}
        if not (isinstance(labels["preset"], str) and isinstance(labels["relax"], str)
                and isinstance(labels["seed"], int) and not isinstance(labels["seed"], bool)):
            raise V.ParameterError(f"{path}: its 'meta' entry must give preset and relax as text and seed as an "
                                   f"integer, got {labels}"[:400])
        checks.check(path, **a)
        return cls(**a, **labels)


def bond_type_of(material_i, material_j) -> np.ndarray:
    """The bond type ids (:data:`TYPE_NAMES`) of bonds between spheres of these material ids."""
    mi, mj = np.asarray(material_i), np.asarray(material_j)
    return np.where((mi == CORE_ID) & (mj == CORE_ID), 0, np.where((mi == COATING_ID) & (mj == COATING_ID), 2, 1))


def make_bonds(position, radius, material, preset: Preset):
    """Bonds by material pair (see module doc). Returns i, j, type, diameter, L0 (sorted by i, j)."""
    st = preset.structure
    lo = min(st.core_gap[0], st.coating_gap[0]) if st.coated else st.core_gap[0]
    hi = max(st.core_gap[1], st.coating_gap[1]) if st.coated else st.core_gap[1]
    i, j = gap_window_pairs(position, radius, lo, hi)
    mi, mj = material[i], material[j]
    btype = bond_type_of(mi, mj)
    gap = np.linalg.norm(position[i] - position[j], axis=1) - radius[i] - radius[j]
    win_lo = np.where(btype == 0, st.core_gap[0], st.coating_gap[0])
    win_hi = np.where(btype == 0, st.core_gap[1], st.coating_gap[1])
    keep = (gap >= win_lo) & (gap <= win_hi)
    i, j, btype = i[keep], j[keep], btype[keep]
    dmodel = np.where(btype == 0, st.core_bond_diameter, st.coating_bond_diameter)
    d = np.minimum(dmodel, 2.0 * np.minimum(radius[i], radius[j]))
    L0 = np.linalg.norm(position[i] - position[j], axis=1)
    return i, j, btype.astype(np.int64), d, L0


#: bonds per sphere, an upper estimate for the study's granules (LF 6.5, HF-A 4.1) before building
BONDS_PER_SPHERE = 7.5
#: a granule of more spheres than this takes minutes to build: the CLI says so first
LARGE_GRANULE = 20_000


def _structure(preset: Preset, outer_diameter=None, shell_thickness=None):
    if outer_diameter is None and shell_thickness is None:
        return preset.structure
    return preset.override(**{k: v for k, v in (("structure.outer_diameter", outer_diameter),
                                                ("structure.shell_thickness", shell_thickness))
                              if v is not None}).structure


def size_estimate(preset: Preset, outer_diameter: float | None = None,
                  shell_thickness: float | None = None) -> tuple[int, int]:
    """(spheres, bonds) a granule of ``preset`` will have, from Table 2's counts (theory.md,
    section 7) and :data:`BONDS_PER_SPHERE`, without building it."""
    st = _structure(preset, outer_diameter, shell_thickness)
    n = particle_count(st.core_diameter, st.core_particle_diameter, st.core_porosity)
    if st.coated:
        n += (particle_count(st.outer_diameter, st.coating_particle_diameter, st.coating_porosity)
              - particle_count(st.core_diameter, st.coating_particle_diameter, st.coating_porosity))
    return n, int(BONDS_PER_SPHERE * n)


def checked_size(preset: Preset, outer_diameter: float | None = None,
                 shell_thickness: float | None = None) -> tuple[int, int]:
    """:func:`size_estimate`, refused (naming --diameter) if it needs more memory than the
    machine has available now."""
    st = _structure(preset, outer_diameter, shell_thickness)
    spheres, bonds = size_estimate(preset, outer_diameter, shell_thickness)
    checks.check_memory(spheres, bonds, f"outer_diameter = {st.outer_diameter:g} m: the granule would",
                        "give a smaller --diameter (outer diameter [m])")
    return spheres, bonds


def generate(preset: Preset, seed: int = 0, relax_mode: str | None = None, outer_diameter: float | None = None,
             shell_thickness: float | None = None) -> Agglomerate:
    """Build one granule of ``preset`` (diameter and shell thickness overridable) with ``seed``;
    refused before anything is built if its estimated size (:func:`size_estimate`) needs more
    memory than the machine has available."""
    if relax_mode is None:
        relax_mode = preset.structure.packing
    if relax_mode not in RELAX_MODES:
        raise V.ParameterError(f"relax must be one of {RELAX_MODES}, got {relax_mode!r}")
    st = _structure(preset, outer_diameter, shell_thickness)
    seed = V.integer("seed", seed, 0)
    checked_size(preset, outer_diameter, shell_thickness)
    free = relax_mode == "free"
    fb = relax_mode == "force-biased"
    dc = st.core_particle_diameter
    core = pack_sphere(st.core_diameter, dc, st.core_porosity, seed=seed, free=free and not st.coated,
                       method="force-biased" if fb else "overlap", max_iter=st.packing_iterations)
    x = core.position
    r = core.radius
    mat = np.zeros(len(r), dtype=np.int64)
    if st.coated:
        ds = st.coating_particle_diameter
        rs = 0.5 * ds
        ns = particle_count(st.outer_diameter, ds, st.coating_porosity) - \
            particle_count(st.core_diameter, ds, st.coating_porosity)
        # the shell volume lies between the nominal core sphere and the outer sphere; its spheres
        # are kept fully inside it, as the core's are inside the core sphere
        r_in, r_out = 0.5 * st.core_diameter, 0.5 * st.outer_diameter
        rng = np.random.default_rng([seed, 1])
        u = rng.normal(size=(ns, 3))
        u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
        lo_c, hi_c = r_in + rs, r_out - rs                                # centre band of the shell
        rad = (lo_c ** 3 + rng.random(ns) * (hi_c ** 3 - lo_c ** 3)) ** (1.0 / 3.0)
        xs = u * rad[:, None]
        x = np.concatenate([x, xs])
        r = np.concatenate([r, np.full(ns, rs)])
        mat = np.concatenate([mat, np.full(ns, COATING_ID)])
        mobile = mat == COATING_ID

        def band(pos, mob):
            q = np.linalg.norm(pos[mob], axis=1)
            f = np.clip(q, lo_c, hi_c) / np.maximum(q, 1e-300)
            pos[mob] *= f[:, None]

        if fb:                                   # around the fixed core, inside the shell volume
            x = force_biased(x, r, r_out, r_in=r_in, mobile=mobile, max_iter=st.packing_iterations).position
        else:
            relax(x, r, 2000, 1e-3 * ds, mobile=mobile, confine=band)
        if free:
            relax(x, r, 20000, 1e-3 * ds)
    if free:
        x = x - x.mean(axis=0)
    preset_st = preset if st is preset.structure else preset.override(
        **{"structure.outer_diameter": st.outer_diameter, "structure.shell_thickness": st.shell_thickness})
    i, j, bt, d, L0 = make_bonds(x, r, mat, preset_st)
    log.info("granule %s seed %d (%s): %d particles, %d bonds", preset.name, seed, relax_mode, len(r), len(i))
    return Agglomerate(x, r, mat, i, j, bt, d, L0, preset.name, seed, relax_mode)
