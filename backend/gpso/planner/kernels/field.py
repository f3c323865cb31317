"""Field-mode constraints along whole segments, not only at waypoints (docs/interpretation.md).

- Separation: on segment k every UAV flies from its waypoint k to k+1 in the same time T_k
  (Algorithm 4), so at the fraction s ∈ [0, 1] of the segment each UAV is at
  P(k) + s (P(k+1) − P(k)); the relative position of two UAVs is linear in s and their closest
  approach is the minimum of a quadratic: exact, in closed form.
- Terrain: the lowest height above the bilinear terrain along a straight segment, by
  bisection. A long piece is safe if its lowest point clears the highest terrain node of the
  cells its box touches by h_min; if not, it is halved. A piece of at most two cells is solved
  exactly: on it the terrain is piecewise quadratic in the segment's fraction (one piece per
  cell crossed), and so is the height above it. The answer is exact (conservative only past
  ``PIECES`` halvings of one segment), and costs a few box look-ups for a segment well above
  the ground. A batch of candidates shares its first bounds: the highest node under segment k
  of all of them, whole and in quarters, clears most of a gathered swarm at once.

Violations are in metres and summed; the cost kernels turn them into an infeasible cost.
"""

import numpy as np

from gpso.jit import kernel
from gpso.terrain import ground_at

#: The most pieces one segment's check halves: past it, the pieces left count by their bound
#: (conservative), so that a path that only grazes h_min over a long stretch costs bounded work.
PIECES = 48
#: Depth of the bisection stack: pieces are halved at most ~40 times, and the depth-first walk
#: keeps at most one pending piece per level.
STACK = 64
#: Pieces of a segment whose highest node under every candidate is looked up at once, when
#: the whole segment's is not low enough: a candidate clear of all of them is clear.
QUARTERS = 4
#: Metres a candidate must clear those pieces' bounds by: far more than the rounding of a
#: bilinear look-up, so that the walk would have found no sample below h_min either.
CLEAR_SLACK = 1e-6
#: Break points of an exactly solved piece: its two ends and the grid lines it crosses (a piece
#: of at most two cells crosses at most three per axis).
BREAKS = 10
#: Floats of ``terrain_violations``'s scratch: the stack, the break points, two pairs and
#: the quarters' bounds.
TERRAIN_SCRATCH = 4 * STACK + BREAKS + 4 + QUARTERS


@kernel
def separation_violation(P, n, group, cand, pts, gnd, out):
    """``out`` (N,): Σ over segments k = 0..K and every other UAV m of
    max(0, need − closest approach of n and m on segment k), true altitudes; need =
    ``P.separation[n, m]`` (r_n + r_m + d_s and the flight buffer). The UAVs that move
    together with ``group`` (itself and ``P.carried[group]``) keep their distances and are not
    checked: ``group`` is n itself, or the sub-leader that carries n."""
    S = pts.shape[0]
    K1 = cand.shape[1] - 1
    N = cand.shape[2]
    for i in range(N):
        out[i] = 0.0
    for m in range(S):
        if m in (n, group) or P.carried[group, m] != 0.0:
            continue
        need = P.separation[n, m]
        need2 = need * need
        for k in range(K1):
            ax = pts[m, k, 0]
            ay = pts[m, k, 1]
            az = pts[m, k, 2] + gnd[m, k]
            mx = pts[m, k + 1, 0] - ax
            my = pts[m, k + 1, 1] - ay
            mz = pts[m, k + 1, 2] + gnd[m, k + 1] - az
            for i in range(N):
                r0x = cand[0, k, i] - ax
                r0y = cand[1, k, i] - ay
                r0z = cand[2, k, i] + cand[3, k, i] - az
                drx = cand[0, k + 1, i] - cand[0, k, i] - mx
                dry = cand[1, k + 1, i] - cand[1, k, i] - my
                drz = cand[2, k + 1, i] + cand[3, k + 1, i] - cand[2, k, i] - cand[3, k, i] - mz
                dd = drx * drx + dry * dry + drz * drz
                rd = r0x * drx + r0y * dry + r0z * drz
                s = min(max(-rd / max(dd, 1e-30), 0.0), 1.0)
                cx = r0x + s * drx
                cy = r0y + s * dry
                cz = r0z + s * drz
                d2 = cx * cx + cy * cy + cz * cz
                out[i] += (need - np.sqrt(d2)) if d2 < need2 else 0.0


@kernel(inline=True)
def _cell(v, v0, inv_dv, cells):
    """Index of the terrain cell holding coordinate v (clamped to the grid, as ``ground_at``)."""
    f = min(max((v - v0) * inv_dv, 0.0), float(cells))
    return min(int(f), cells - 1)


@kernel(inline=True)
def _lowest_on_piece(heights, grid, lo, span, t0, t1, s0, s1, breaks):
    """The exact lowest height above the terrain on the piece s0..s1 of the segment from
    ``lo`` + s · ``span`` (x, y) climbing from true altitude t0 (s = 0) to t1 (s = 1).

    Break points where x or y crosses a grid line (or the grid's edge, where the clamping
    starts); between two, the bilinear terrain along the line is a quadratic in s, fitted
    through the ends and the middle, so its lowest point is an end or the vertex."""
    gx0, gy0, gdx, gdy = grid[0], grid[1], grid[2], grid[3]
    ny, nx = heights.shape
    count = 0
    breaks[0] = s0
    count = 1
    for axis in range(2):
        origin = gx0 if axis == 0 else gy0
        step = gdx if axis == 0 else gdy
        cells = nx if axis == 0 else ny
        d = span[axis]
        if d == 0.0:
            continue
        f0 = (lo[axis] + s0 * d - origin) / step
        f1 = (lo[axis] + s1 * d - origin) / step
        j = np.ceil(min(f0, f1))
        last = np.floor(max(f0, f1))
        while j <= last and count < breaks.shape[0] - 1:
            if 0.0 <= j <= cells - 1.0:
                breaks[count] = (origin + j * step - lo[axis]) / d
                count += 1
            j += 1.0
    breaks[count] = s1
    count += 1
    # Insertion sort: a handful of points.
    for a in range(1, count):
        v = breaks[a]
        b = a - 1
        while b >= 0 and breaks[b] > v:
            breaks[b + 1] = breaks[b]
            b -= 1
        breaks[b + 1] = v
    lowest = np.inf
    fa = t0 + s0 * (t1 - t0) - ground_at(heights, gx0, gy0, gdx, gdy, lo[0] + s0 * span[0],
                                         lo[1] + s0 * span[1])  # fmt: skip
    lowest = fa
    for a in range(count - 1):
        u0 = breaks[a]
        u1 = breaks[a + 1]
        if u1 <= u0:
            continue
        um = 0.5 * (u0 + u1)
        fm = t0 + um * (t1 - t0) - ground_at(heights, gx0, gy0, gdx, gdy, lo[0] + um * span[0],
                                             lo[1] + um * span[1])  # fmt: skip
        fb = t0 + u1 * (t1 - t0) - ground_at(heights, gx0, gy0, gdx, gdy, lo[0] + u1 * span[0],
                                             lo[1] + u1 * span[1])  # fmt: skip
        curve = 2.0 * (fa - 2.0 * fm + fb)
        slope = fb - fa - curve
        lowest = min(lowest, fb)
        if curve > 0.0:
            u = min(max(-slope / (2.0 * curve), 0.0), 1.0)
            lowest = min(lowest, fa + slope * u + curve * u * u)
        fa = fb
    return lowest


@kernel(inline=True)
def _box_highest(highest, log2, r0, r1, c0, c1):
    """The highest grid node of nodes r0..r1+1 × c0..c1+1 (∞ if the box is wider than the
    table): two windows per axis of the level whose side is at least half the box's longer
    side, four look-ups."""
    level = log2[max(r1 - r0, c1 - c0) + 1]  # 2^level ≥ half the longer side
    if level > highest.shape[0] - 1:
        return np.inf
    size = 1 << level
    ra, rb = r0, max(r1 + 2 - size, 0)
    ca, cb = c0, max(c1 + 2 - size, 0)
    return max(
        max(highest[level, ra, ca], highest[level, ra, cb]),
        max(highest[level, rb, ca], highest[level, rb, cb]),
    )


@kernel
def _region_highest(highest, log2, grid, limits, cand, k, enough, s0, s1):
    """The highest grid node under the piece s0..s1 of segment k of every candidate still
    checked (``enough`` ≥ 0), its ends computed as the walk of ``terrain_violations`` computes
    them; ∞ if none is checked or the box is wider than the table."""
    gx0, gy0, inv_x, inv_y = grid[0], grid[1], limits[2], limits[3]
    x_lo, x_hi, y_lo, y_hi = np.inf, -np.inf, np.inf, -np.inf
    for i in range(cand.shape[2]):
        checked = enough[i] >= 0.0
        xa = cand[0, k, i]
        ya = cand[1, k, i]
        dx = cand[0, k + 1, i] - xa
        dy = cand[1, k + 1, i] - ya
        x0 = xa + s0 * dx
        x1 = xa + s1 * dx
        y0 = ya + s0 * dy
        y1 = ya + s1 * dy
        x_lo = min(x_lo, min(x0, x1) if checked else np.inf)
        x_hi = max(x_hi, max(x0, x1) if checked else -np.inf)
        y_lo = min(y_lo, min(y0, y1) if checked else np.inf)
        y_hi = max(y_hi, max(y0, y1) if checked else -np.inf)
    if x_lo > x_hi:
        return np.inf
    cy, cx = highest.shape[1] - 1, highest.shape[2] - 1
    return _box_highest(highest, log2, _cell(y_lo, gy0, inv_y, cy), _cell(y_hi, gy0, inv_y, cy),
                        _cell(x_lo, gx0, inv_x, cx), _cell(x_hi, gx0, inv_x, cx))  # fmt: skip


@kernel
def terrain_violations(heights, grid, limits, highest, log2, cand, enough, out, scratch):
    """``out[i]`` += Σ over the K+1 segments of candidate i (``cand`` (4, K+2, N)) of
    max(0, h_min − the lowest height above the terrain along the segment). Candidates with
    ``enough[i] < 0`` are skipped; the others stop once their sum exceeds ``enough[i]``
    (∞: the whole sum; the array is used up).

    The terrain: ``heights`` on ``grid`` (x0, y0, dx, dy) as ``ground_at`` reads them; limits
    (h_min, the longest piece solved exactly, 1/dx, 1/dy); highest and log2 from
    ``problem.terrain_bounds``. ``scratch``: ``TERRAIN_SCRATCH`` floats.

    A long piece's bound is its lowest true altitude minus the highest grid node of the cells
    its box touches: the square sparse table ``highest``, two windows per axis of the level
    whose side is at least half the box's longer side (four look-ups). The first exact sample
    below h_min ends a segment's search: its shortfall is the violation (the optimiser needs a
    measure of how far off, not the deepest point).

    Before its walk, a candidate is tested against bounds shared by the batch: the highest
    node under segment k of every candidate still checked (the walk's first piece, whose own
    bound is no lower), then under each of the ``QUARTERS`` pieces of it. A candidate that
    clears every quarter's bound by ``CLEAR_SLACK`` has no point below h_min, and its walk
    would have found none (it would never halve past the quarters, whose pieces' own bounds
    are no lower): skipping it changes no answer, to the bit, whatever else is in the batch.
    """
    stack = scratch[: 4 * STACK].reshape((STACK, 4))
    breaks = scratch[4 * STACK : 4 * STACK + BREAKS]
    lo = scratch[4 * STACK + BREAKS : 4 * STACK + BREAKS + 2]
    span = scratch[4 * STACK + BREAKS + 2 : 4 * STACK + BREAKS + 4]
    quarter = scratch[4 * STACK + BREAKS + 4 : 4 * STACK + BREAKS + 4 + QUARTERS]
    gx0, gy0, gdx, gdy = grid[0], grid[1], grid[2], grid[3]
    hmin, short, inv_x, inv_y = limits[0], limits[1], limits[2], limits[3]
    cy, cx = heights.shape[0] - 1, heights.shape[1] - 1
    # Segments outermost: the candidates' coordinates of one segment are contiguous.
    for k in range(cand.shape[1] - 1):
        whole = _region_highest(highest, log2, grid, limits, cand, k, enough, 0.0, 1.0)
        quarters_done = False
        for i in range(cand.shape[2]):
            if enough[i] < 0.0:
                continue
            xa = cand[0, k, i]
            ya = cand[1, k, i]
            za = cand[2, k, i]
            dx = cand[0, k + 1, i] - xa
            dy = cand[1, k + 1, i] - ya
            zb = cand[2, k + 1, i]
            ta = za + cand[3, k, i]
            tb = zb + cand[3, k + 1, i]
            if min(ta + 0.0 * (tb - ta), ta + 1.0 * (tb - ta)) - whole >= hmin:
                continue  # the walk's first piece: clear of every candidate's highest node
            if not quarters_done:
                for q in range(QUARTERS):
                    quarter[q] = _region_highest(highest, log2, grid, limits, cand, k, enough,
                                                 q / QUARTERS, (q + 1) / QUARTERS)  # fmt: skip
                quarters_done = True
            clear = True
            for q in range(QUARTERS):
                s0 = q / QUARTERS
                s1 = (q + 1) / QUARTERS
                low = min(ta + s0 * (tb - ta), ta + s1 * (tb - ta)) - quarter[q]
                clear = clear and low >= hmin + CLEAR_SLACK
            if clear:
                continue
            lowest = np.inf
            stack[0, 0] = 0.0
            stack[0, 1] = 1.0
            top = 1
            horiz = -1.0  # computed once a piece needs it
            budget = PIECES
            while top > 0:
                top -= 1
                budget -= 1
                s0 = stack[top, 0]
                s1 = stack[top, 1]
                x0 = xa + s0 * dx
                x1 = xa + s1 * dx
                y0 = ya + s0 * dy
                y1 = ya + s1 * dy
                c0 = _cell(min(x0, x1), gx0, inv_x, cx)
                c1 = _cell(max(x0, x1), gx0, inv_x, cx)
                r0 = _cell(min(y0, y1), gy0, inv_y, cy)
                r1 = _cell(max(y0, y1), gy0, inv_y, cy)
                high = _box_highest(highest, log2, r0, r1, c0, c1)
                bound = min(ta + s0 * (tb - ta), ta + s1 * (tb - ta)) - high
                if bound >= hmin:
                    continue
                if horiz < 0.0:
                    horiz = np.sqrt(dx * dx + dy * dy)
                if (s1 - s0) * horiz <= short:
                    lo[0], lo[1], span[0], span[1] = xa, ya, dx, dy
                    low = _lowest_on_piece(heights, grid, lo, span, ta, tb, s0, s1, breaks)
                    lowest = min(lowest, low)
                    if low < hmin:
                        break
                    continue
                if budget <= 0 or top + 2 > STACK:  # out of work: the bound stands
                    lowest = min(lowest, bound)
                    continue
                sm = 0.5 * (s0 + s1)
                am = ta + sm * (tb - ta) - ground_at(heights, gx0, gy0, gdx, gdy, xa + sm * dx,
                                                     ya + sm * dy)  # fmt: skip
                if am < hmin:
                    lowest = am
                    break
                stack[top, 0] = sm
                stack[top, 1] = s1
                stack[top + 1, 0] = s0
                stack[top + 1, 1] = sm
                top += 2
            if lowest < hmin:
                out[i] += hmin - lowest
                enough[i] -= hmin - lowest
