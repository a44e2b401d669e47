"""MPT specimens: many copies of a granule template, randomly placed and oriented in a rigid
cylinder on a base plate (theory.md, section 7).

1. N from ``n_agglomerates`` or from a target mass (the study: 7.1 g) and the template's
   (unscaled) mass;
2. centres drawn uniformly in the cylinder's allowed region (radius R_c − R_a, height
   R_a … H − R_a, R_a = the template's bounding radius), orientations uniformly random;
3. agglomerate-level relaxation: the bounding spheres are pushed apart (overlap relaxation
   projected back into the allowed region) until they no longer overlap, where space allows;
   when N does not fit (the study's 2306 LF granules in 14 mm) the residual overlaps are kept
   and reported as pre-compression (mean/max bounding-sphere overlap / template diameter);
4. expansion: particle positions R_k·x_template + c_k, bonds tiled with index offsets.

Every particle lies inside the cylinder by construction (a granule's spheres lie within R_a
of its centre).  Seeded: the same seed gives the same specimen.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from .. import _validate as V
from ..engine.simulation import Bonds, Particles
from ..engine.walls import CylinderWall, PlaneWall
from . import checks
from .agglomerate import Agglomerate
from .presets import Preset


BASE_WALL, CYLINDER_WALL, PUNCH_WALL = 0, 1, 2      # order of Specimen.walls()
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Specimen:
    position: np.ndarray          # N×3 [m]; base plate at z = 0, cylinder axis = z axis
    radius: np.ndarray
    material: np.ndarray          # 0 core, 1 coating
    agglomerate: np.ndarray       # N: index of the granule each sphere belongs to (int32)
    bond_i: np.ndarray
    bond_j: np.ndarray
    bond_type: np.ndarray
    bond_diameter: np.ndarray
    bond_length: np.ndarray
    centers: np.ndarray           # K×3 [m]
    rotations: np.ndarray         # K×3×3
    cylinder_diameter: float
    height: float
    report: dict = field(default_factory=dict)

    def particles(self, material_ids=(0, 1)) -> Particles:
        return Particles(self.position, self.radius, np.asarray(material_ids)[self.material])

    def bonds(self) -> Bonds:
        return Bonds(self.bond_i, self.bond_j, self.bond_type, diameter=self.bond_diameter, length=self.bond_length)

    def walls(self, wall_material, punch_velocity=(0.0, 0.0, 0.0)):
        """Base plate (z = 0), cylinder and punch (at the bed's top), all of ``wall_material``, in the
        order ``BASE_WALL``, ``CYLINDER_WALL``, ``PUNCH_WALL``."""
        top = float(np.max(self.position[:, 2] + self.radius))
        return cylinder_walls(self.cylinder_diameter, top, wall_material, punch_velocity)


def cylinder_walls(cylinder_diameter: float, top: float, wall_material, punch_velocity=(0.0, 0.0, 0.0)) -> list:
    """Base plate (z = 0), cylinder (inner diameter [m], axis z) and punch (at ``top`` [m], facing
    down), in the order ``BASE_WALL``, ``CYLINDER_WALL``, ``PUNCH_WALL``."""
    return [PlaneWall((0, 0, 0), (0, 0, 1), material=wall_material, name="base"),
            CylinderWall((0, 0, 0), (0, 0, 1), 0.5 * cylinder_diameter, material=wall_material, name="cylinder"),
            PlaneWall((0, 0, top), (0, 0, -1), material=wall_material, velocity=punch_velocity, name="punch")]


def _relax_spheres(c, Ra, r_allowed, z_lo, z_hi, max_iter, tol):
    def confine(c):
        rr = np.hypot(c[:, 0], c[:, 1])
        f = np.minimum(1.0, r_allowed / np.maximum(rr, 1e-300))
        c[:, 0] *= f
        c[:, 1] *= f
        np.clip(c[:, 2], z_lo, z_hi, out=c[:, 2])

    it = 0
    for it in range(1, max_iter + 1):
        pairs = cKDTree(c).query_pairs(2.0 * Ra, output_type="ndarray")
        if len(pairs) == 0:
            break
        dv = c[pairs[:, 1]] - c[pairs[:, 0]]
        dist = np.linalg.norm(dv, axis=1)
        ov = 2.0 * Ra - dist
        if ov.max() < tol:
            break
        push = (0.5 * ov / np.maximum(dist, 1e-300))[:, None] * dv
        dx = np.zeros_like(c)
        np.add.at(dx, pairs[:, 0], -push)
        np.add.at(dx, pairs[:, 1], push)
        c += dx
        confine(c)
    return it, _overlaps(c, Ra)


def _overlaps(c, Ra) -> np.ndarray:
    """Overlaps [m] of the bounding spheres (radius Ra) centred at ``c`` that overlap."""
    pairs = cKDTree(c).query_pairs(2.0 * Ra, output_type="ndarray")
    return 2.0 * Ra - np.linalg.norm(c[pairs[:, 1]] - c[pairs[:, 0]], axis=1) if len(pairs) else np.zeros(0)


def _loose_column(rng, K, Ra, r_allowed, gap, attempts=200) -> np.ndarray:
    """Centres of K non-overlapping bounding spheres (radius Ra, clearance ``gap`` [m]) in a column
    of radius ``r_allowed`` over the base, placed one by one at random (random sequential
    addition, the column growing a layer at a time when no place is found): a loose pile to pour."""
    c = np.zeros((K, 3))
    top = 3.0 * Ra
    dmin2 = (2.0 * Ra + gap) ** 2
    for k in range(K):
        while True:
            rr = r_allowed * np.sqrt(rng.random(attempts))
            th = 2 * math.pi * rng.random(attempts)
            z = Ra + gap + (top - Ra - gap) * rng.random(attempts)
            cand = np.stack([rr * np.cos(th), rr * np.sin(th), z], axis=1)
            if k:
                d2 = np.min(np.sum((cand[:, None, :] - c[None, :k, :]) ** 2, axis=2), axis=1)
                ok = np.nonzero(d2 >= dmin2)[0]
            else:
                ok = np.arange(attempts)
            if len(ok):
                c[k] = cand[ok[np.argmin(cand[ok, 2])]]           # the lowest free place found
                break
            top += Ra
    return c


def check_size(K: int, template, Ra: float, Dc: float, H: float, placement: str) -> None:
    """Refuse, before anything is built, a specimen whose granules' bounding spheres alone
    exceed the cylinder's volume (packed), or whose estimated memory exceeds what the machine
    has available."""
    if placement == "packed":
        fill = K * (4.0 / 3.0) * math.pi * Ra ** 3 / (math.pi * 0.25 * Dc * Dc * H)
        if fill > 1.0:
            raise V.ParameterError(
                f"n_agglomerates = {K} granules (bounding diameter {2e3 * Ra:.3g} mm) cannot fit the "
                f"{Dc * 1e3:.4g} mm x {H * 1e3:.4g} mm cylinder: their bounding spheres alone are {fill:.3g} times its "
                "volume; give fewer --agglomerates (or a smaller --target-mass) or a larger cylinder")
    checks.check_memory(K * len(template.radius), K * template.n_bonds, f"n_agglomerates = {K} granules",
                        "give fewer --agglomerates (or a smaller --target-mass, or --scale)")


def build_specimen(template: Agglomerate, preset: Preset, *, n_agglomerates: int | None = None,
                   target_mass: float | None = None, cylinder_diameter: float = 50e-3, height: float = 14.3e-3,
                   seed: int = 0, max_iter: int = 2000, tol: float = 1e-3, placement: str = "packed",
                   centers: np.ndarray | None = None) -> Specimen:
    """Fill a cylinder (inner diameter [m], height [m]) with copies of ``template``.
    Give ``n_agglomerates`` or ``target_mass`` [kg] (unscaled, e.g. 7.1e-3).

    ``placement="packed"``: centres in the cylinder of ``height`` pushed apart (this module's
    docstring); ``"poured"``: a loose pile for pouring under gravity — bounding spheres that do
    not touch (clearance 5 % of their diameter), each placed at the lowest free place of a few
    hundred random tries, the pile as tall as it needs to be (``height`` is then not a limit);
    ``"given"``: the granules' centres are ``centers`` (K×3 [m], e.g. where the spheres of a poured
    bed came to rest, :mod:`dembpm.scenarios.pour`), each inside the cylinder and above the base."""
    if placement not in ("packed", "poured", "given"):
        raise V.ParameterError(f"placement must be 'packed', 'poured' or 'given', got {placement!r}")
    if (placement == "given") != (centers is not None):
        raise V.ParameterError("centers (m) are given exactly when placement is 'given'")
    Dc = V.number("cylinder_diameter", cylinder_diameter, "m", 0.0, math.inf, lo_open=True, hi_open=True)
    H = V.number("height", height, "m", 0.0, math.inf, lo_open=True, hi_open=True)
    seed = V.integer("seed", seed, 0)
    m_agg = template.mass(preset)
    if placement == "given":
        centers = V.array("centers", centers, "m", (-1, 3))
        n_agglomerates, target_mass = len(centers), None
    if (n_agglomerates is None) == (target_mass is None):
        raise V.ParameterError("give exactly one of n_agglomerates (count) and target_mass (kg)")
    if n_agglomerates is None:
        target_mass = V.number("target_mass", target_mass, "kg", 0.0, math.inf, lo_open=True, hi_open=True)
        n_agglomerates = max(1, int(round(target_mass / m_agg)))
    K = V.integer("n_agglomerates", n_agglomerates, 1)
    x0 = template.position - template.position.mean(axis=0)
    Ra = float(np.max(np.linalg.norm(x0, axis=1) + template.radius))
    r_allowed = 0.5 * Dc - Ra
    if r_allowed <= 0 or (H < 2 * Ra and placement == "packed"):
        raise V.ParameterError(f"cylinder {Dc:g} m x {H:g} m is too small for a granule of diameter {2 * Ra:g} m")
    check_size(K, template, Ra, Dc, H, placement)
    rng = np.random.default_rng(seed)
    if placement == "given":
        c = centers.copy()
        rr = np.hypot(c[:, 0], c[:, 1])
        if np.any(rr > r_allowed + 0.02 * Ra) or np.any(c[:, 2] < 0.98 * Ra):
            raise V.ParameterError(f"centers (m) must keep every granule (bounding radius {Ra:g} m) inside the "
                                   f"cylinder of diameter {Dc:g} m and above the base (2 % of the radius tolerated)")
        # settled spheres press into the walls by their contact overlap: project them back inside
        f = np.minimum(1.0, r_allowed / np.maximum(rr, 1e-300))
        c[:, 0] *= f
        c[:, 1] *= f
        c[:, 2] = np.maximum(c[:, 2], Ra)
        it, ov = 0, _overlaps(c, Ra)
        H = float(np.max(c[:, 2]) + Ra)
    elif placement == "poured":
        c = _loose_column(rng, K, Ra, r_allowed, 0.1 * Ra)
        it, ov = 0, np.zeros(0)
        H = float(np.max(c[:, 2]) + Ra)
    else:
        rr = r_allowed * np.sqrt(rng.random(K))
        th = 2 * math.pi * rng.random(K)
        c = np.stack([rr * np.cos(th), rr * np.sin(th), Ra + (H - 2 * Ra) * rng.random(K)], axis=1)
        it, ov = _relax_spheres(c, Ra, r_allowed, Ra, H - Ra, max_iter, tol * 2 * Ra)
    rot = Rotation.random(K, random_state=np.random.default_rng([seed, 7])).as_matrix()

    n, nb = len(template), template.n_bonds
    pos = (np.einsum("kij,nj->kni", rot, x0) + c[:, None, :]).reshape(-1, 3)
    off = (np.arange(K, dtype=np.int64) * n)[:, None]
    spec = Specimen(
        position=pos, radius=np.tile(template.radius, K), material=np.tile(template.material, K),
        agglomerate=np.repeat(np.arange(K, dtype=np.int32), n),
        bond_i=(template.bond_i[None, :] + off).ravel(), bond_j=(template.bond_j[None, :] + off).ravel(),
        bond_type=np.tile(template.bond_type, K), bond_diameter=np.tile(template.bond_diameter, K),
        bond_length=np.tile(template.bond_length, K), centers=c, rotations=rot, cylinder_diameter=Dc, height=H)
    v_part = float(np.sum(4.0 / 3.0 * math.pi * spec.radius ** 3))
    bed = float(np.max(pos[:, 2] + spec.radius))
    spec.report.update({
        "n_agglomerates": K, "n_particles": int(K * n), "n_bonds": int(K * nb),
        "mass_kg": K * m_agg, "mass_scaled_kg": K * m_agg * preset.mass_scaling,
        "cylinder_diameter_m": Dc, "height_m": H, "bed_height_m": bed,
        "packing_fraction": v_part / (math.pi * 0.25 * Dc ** 2 * H),
        "packing_fraction_bed": v_part / (math.pi * 0.25 * Dc ** 2 * bed),
        "agglomerate_diameter_m": 2 * Ra, "relax_iterations": it,
        "agglomerate_overlap_mean_rel": float(ov.mean() / (2 * Ra)) if len(ov) else 0.0,
        "agglomerate_overlap_max_rel": float(ov.max() / (2 * Ra)) if len(ov) else 0.0,
        "overlapping_pairs": int(len(ov)),
        "pre_compressed": bool(len(ov) and ov.max() > tol * 2 * Ra), "placement": placement,
    })
    log.info("specimen: %d granules, %d particles, %d bonds in a %.4g m x %.4g m cylinder", K, len(spec.radius),
             len(spec.bond_i), Dc, H)
    return spec


def deepest_interpenetration(spec: Specimen) -> tuple[int, float]:
    """(pairs, largest overlap / smaller radius) of spheres of *different* granules that overlap:
    what an over-filled cylinder leaves (a granule's own spheres may overlap by construction)."""
    from scipy.spatial import cKDTree
    x, r, g = spec.position, spec.radius, spec.agglomerate
    pairs = cKDTree(x).query_pairs(2.0 * float(np.max(r)), output_type="ndarray")
    if len(pairs) == 0:
        return 0, 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    other = g[i] != g[j]
    i, j = i[other], j[other]
    ov = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
    hit = ov > 0
    if not np.any(hit):
        return 0, 0.0
    return int(np.sum(hit)), float(np.max(ov[hit] / np.minimum(r[i][hit], r[j][hit])))

