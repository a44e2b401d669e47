"""Cross-section picture of a granule (like the study's Fig. 5): the spheres cut by the plane
z = 0 coloured by material, and the bonds lying near that plane coloured by type."""
from __future__ import annotations

import numpy as np

from ..io.atomic import pyplot, save_png

from .agglomerate import COATING_ID, TYPE_NAMES, Agglomerate

MATERIAL_COLORS = {0: "#c8a165", COATING_ID: "#6fa8dc"}
BOND_COLORS = {0: "#b2182b", 1: "#2ca02c", 2: "#1f4e9c"}


def draw_section(ax, u, v, distance, radius, material) -> np.ndarray:
    """Draw on ``ax`` the circles in which a plane cuts the spheres (in mm): ``u``, ``v`` the
    spheres' in-plane coordinates [m], ``distance`` their distance from the plane [m], coloured
    by material id (:data:`MATERIAL_COLORS`).  Returns the mask of the spheres cut."""
    from matplotlib.patches import Circle
    cut = np.abs(distance) < radius
    for k in np.nonzero(cut)[0]:
        ax.add_patch(Circle((u[k] * 1e3, v[k] * 1e3), np.sqrt(radius[k] ** 2 - distance[k] ** 2) * 1e3,
                            facecolor=MATERIAL_COLORS.get(int(material[k]), "0.7"), edgecolor="k", linewidth=0.3))
    return cut


def cross_section_png(agg: Agglomerate, path: str, title: str = "") -> str:
    """Write the cross-section to ``path`` (PNG, atomically). Returns the path."""
    from matplotlib.collections import LineCollection

    plt = pyplot()
    x = agg.position - agg.position.mean(axis=0)
    fig, ax = plt.subplots(figsize=(6, 6))
    cut = draw_section(ax, x[:, 0], x[:, 1], x[:, 2], agg.radius, agg.material)
    near = cut[agg.bond_i] & cut[agg.bond_j]
    for t in range(3):
        sel = near & (agg.bond_type == t)
        if not np.any(sel):
            continue
        seg = np.stack([x[agg.bond_i[sel], :2], x[agg.bond_j[sel], :2]], axis=1) * 1e3
        ax.add_collection(LineCollection(seg, colors=BOND_COLORS[t], linewidths=1.2, label=f"{TYPE_NAMES[t]} bonds"))
    ax.plot([], [], "o", color=MATERIAL_COLORS[0], label="Poraver core")
    if np.any(agg.material == COATING_ID):
        ax.plot([], [], "o", color=MATERIAL_COLORS[COATING_ID], label="coating")
    lim = 0.55 * agg.diameter * 1e3
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title or f"{agg.preset} granule, cross-section z = 0")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=8)
    fig.tight_layout()
    return save_png(fig, path, dpi=130)
