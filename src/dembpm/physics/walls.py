"""Geometry of rigid walls, theory.md (24)–(26) (a wall is body 2 with R₂ = ∞, m₂ = ∞).

Kinds (:mod:`dembpm.layout`): ``PLANE``, an infinite plane through p with unit normal a pointing
to the particles' side; ``CYLINDER``, the inner surface of a cylinder with axis through p along
unit a and radius Rc.
"""
import math

from .._jit import body
from ..layout import PLANE


@body
def wall_gap(kind, px, py, pz, ax, ay, az, Rc, x, y, z, R):
    """Return (gap, nx, ny, nz): surface gap between a sphere and the wall (negative = overlap)
    and the unit normal from the sphere's centre towards the wall."""
    dx = x - px
    dy = y - py
    dz = z - pz
    if kind == PLANE:
        dist = dx * ax + dy * ay + dz * az
        return dist - R, -ax, -ay, -az
    h = dx * ax + dy * ay + dz * az
    rx = dx - h * ax
    ry = dy - h * ay
    rz = dz - h * az
    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
    if rho == 0.0:
        return Rc - R, 1.0, 0.0, 0.0
    return Rc - rho - R, rx / rho, ry / rho, rz / rho


@body
def schedule_velocity(times, vels, n, t):
    """Piecewise-linear velocity schedule: knots (times[k], vels[k]) for k < n, held constant
    before the first and after the last knot. Returns (vx, vy, vz)."""
    if n == 1 or t <= times[0]:
        return vels[0, 0], vels[0, 1], vels[0, 2]
    if t >= times[n - 1]:
        return vels[n - 1, 0], vels[n - 1, 1], vels[n - 1, 2]
    k = 0
    while times[k + 1] < t:
        k += 1
    s = (t - times[k]) / (times[k + 1] - times[k])
    return (vels[k, 0] + s * (vels[k + 1, 0] - vels[k, 0]),
            vels[k, 1] + s * (vels[k + 1, 1] - vels[k, 1]),
            vels[k, 2] + s * (vels[k + 1, 2] - vels[k, 2]))
