"""Exact clearances of straight legs, in plain NumPy (independent of the planner's kernels).

Paths are true-altitude polylines ``xyz`` (S, M, 3): local x, y and the altitude AMSL
(ground + z_agl). Each function returns the smallest value per (UAV or pair, leg) and the
fraction s ∈ [0, 1] along the leg where it occurs, so the caller can say where and when.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gpso.terrain import HeightGrid

__all__ = [
    "bilinear",
    "closest_approach",
    "cylinder_distance",
    "lowest_above_terrain",
]

Array = npt.NDArray[np.float64]


def bilinear(t: HeightGrid, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
    """Ground elevation at local (x, y): bilinear between the grid's nodes, held constant
    beyond its edge (the terrain model of ``HeightGrid``, computed here on its own)."""
    ny, nx = t.heights.shape
    fx = np.clip((np.asarray(x, dtype=np.float64) - t.x0) / t.dx, 0.0, nx - 1.0)
    fy = np.clip((np.asarray(y, dtype=np.float64) - t.y0) / t.dy, 0.0, ny - 1.0)
    ix = np.minimum(np.floor(fx).astype(np.int64), nx - 2)
    iy = np.minimum(np.floor(fy).astype(np.int64), ny - 2)
    tx, ty = fx - ix, fy - iy
    h = t.heights
    low = h[iy, ix] * (1.0 - tx) + h[iy, ix + 1] * tx
    high = h[iy + 1, ix] * (1.0 - tx) + h[iy + 1, ix + 1] * tx
    return np.asarray(low * (1.0 - ty) + high * ty)


def closest_approach(a: Array, b: Array) -> tuple[Array, Array]:
    """Two polylines flown leg by leg in the same times (Algorithm 4): on leg k the relative
    position is r0 + s·dr, s ∈ [0, 1], so the closest approach is the minimum of a quadratic.
    ``a``, ``b`` (..., M, 3), broadcast against each other (one path against many) →
    (distance (..., M−1), s (..., M−1))."""
    a, b = np.broadcast_arrays(a, b)
    r0 = a[..., :-1, :] - b[..., :-1, :]
    dr = (a[..., 1:, :] - b[..., 1:, :]) - r0
    dd = np.einsum("...ij,...ij->...i", dr, dr)
    s = np.clip(
        np.divide(
            -np.einsum("...ij,...ij->...i", r0, dr), dd, out=np.zeros_like(dd), where=dd > 0.0
        ),
        0.0,
        1.0,
    )
    return np.linalg.norm(r0 + s[..., None] * dr, axis=-1), s


def cylinder_distance(xy: Array, centre: Array) -> tuple[Array, Array]:
    """Horizontal distance from a vertical axis at ``centre`` (2,) to each leg of the polyline
    ``xy`` (M, 2): the foot of the perpendicular if it falls on the leg, else the nearer end.
    → (distance (M−1,), s (M−1,))."""
    a, d = xy[:-1], xy[1:] - xy[:-1]
    dd = np.einsum("ij,ij->i", d, d)
    s = np.clip(
        np.divide(np.einsum("ij,ij->i", centre - a, d), dd, out=np.zeros_like(dd), where=dd > 0.0),
        0.0,
        1.0,
    )
    return np.linalg.norm(a + s[:, None] * d - centre, axis=1), s


def lowest_above_terrain(t: HeightGrid, p: Array, q: Array) -> tuple[float, float]:
    """The exact lowest height above the bilinear terrain on the straight leg p → q (3,) in
    true altitude, and the fraction s where it is.

    Along the leg the terrain is piecewise quadratic in s: one piece per grid cell crossed
    (bilinear on a line), with breaks where x or y crosses a grid line or the grid's edge. The
    height above ground is then piecewise quadratic too; each piece's minimum is at one of its
    ends or at its vertex.
    """
    return _extreme_above_terrain(t, p, q, 1.0)


def highest_above_terrain(t: HeightGrid, p: Array, q: Array) -> tuple[float, float]:
    """The exact highest height above the bilinear terrain on the leg p → q, and where (the
    band's ceiling between waypoints: over a valley the leg is higher above the ground than at
    either end)."""
    low, s = _extreme_above_terrain(t, p, q, -1.0)
    return -low, s


def _extreme_above_terrain(t: HeightGrid, p: Array, q: Array, sign: float) -> tuple[float, float]:
    """The lowest of ``sign`` × the height above the terrain on p → q, and where (see
    ``lowest_above_terrain``)."""
    ny, nx = t.heights.shape
    breaks = [np.array([0.0, 1.0])]
    for start, end, origin, step, n in ((p[0], q[0], t.x0, t.dx, nx), (p[1], q[1], t.y0, t.dy, ny)):
        fa, fb = (start - origin) / step, (end - origin) / step
        if fa != fb:
            lines = np.arange(np.ceil(min(fa, fb)), np.floor(max(fa, fb)) + 1.0)
            lines = lines[(lines >= 0.0) & (lines <= n - 1.0)]
            breaks.append((lines - fa) / (fb - fa))
    s = np.unique(np.clip(np.concatenate(breaks), 0.0, 1.0))
    s0, s1 = s[:-1], s[1:]
    sm = 0.5 * (s0 + s1)

    def above(u: Array) -> Array:
        x, y, z = (p[None, :] + u[:, None] * (q - p)[None, :]).T
        height: Array = sign * (z - bilinear(t, x, y))
        return height

    f0, fm, f1 = above(s0), above(sm), above(s1)
    # The quadratic through the piece's ends and middle, in the piece's own u ∈ [0, 1].
    curve = 2.0 * (f0 - 2.0 * fm + f1)
    slope = f1 - f0 - curve
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(curve > 0.0, np.clip(-slope / (2.0 * curve), 0.0, 1.0), 0.0)
    vertex = f0 + slope * u + curve * u * u
    values = np.concatenate([f0, f1, vertex])
    where = np.concatenate([s0, s1, s0 + u * (s1 - s0)])
    i = int(np.argmin(values))
    return float(values[i]), float(where[i])
