"""Bond generation by the surface-gap window (theory.md (44); the study's Table 2)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .. import _validate as V


def gap_window_pairs(position, radius, gap_min: float, gap_max: float):
    """All pairs (i < j) whose surface gap |x_i − x_j| − R_i − R_j lies in [gap_min, gap_max] [m].
    Returns (i, j) int arrays sorted by (i, j)."""
    x = V.array("position", position, "m", (-1, 3))
    r = V.array("radius", radius, "m", (x.shape[0],), lo=0.0, lo_open=True)
    gmin = V.number("gap_min", gap_min, "m")
    gmax = V.number("gap_max", gap_max, "m", gmin)
    reach = 2.0 * r.max() + gmax
    if reach <= 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = cKDTree(x).query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    gap = np.linalg.norm(x[i] - x[j], axis=1) - r[i] - r[j]
    keep = (gap >= gmin) & (gap <= gmax)
    i, j = i[keep], j[keep]
    o = np.lexsort((j, i))
    return i[o].astype(np.int64), j[o].astype(np.int64)
