"""Field-mode constraints along whole segments, not only at waypoints (docs/interpretation.md).

- Separation: on segment k every UAV flies from its waypoint k to k+1 in the same time T_k
  (Algorithm 4), so at the fraction s ∈ [0, 1] of the segment each UAV is at
  P(k) + s (P(k+1) − P(k)); the relative position of two UAVs is linear in s and their closest
  approach is the minimum of a quadratic: exact, in closed form.
- Terrain: the lowest height above the bilinear terrain along a straight segment, by
  bisection (and the highest, for the band's ceiling h_max, by the same walk over the
  terrain turned upside down). A long piece is safe if its lowest point clears the highest
  terrain node of the cells its box touches by h_min; if not, it is halved. A piece of at
  most two cells is solved exactly: on it the terrain is piecewise quadratic in the
  segment's fraction (one piece per cell crossed), and so is the height above it. The answer
  is exact (conservative only past ``PIECES`` halvings of one segment), and costs a few box
  look-ups for a segment well above the ground. A batch of candidates shares its first
  bounds: the highest node under segment k of all of them, whole and in quarters, clears
  most of a gathered swarm at once.

Violations are in metres and summed; the cost kernels turn them into an infeasible cost.
"""

import numpy as np

from gpso.core.jit import kernel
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
#: Candidates a segment's whole bound must leave (with no end held at h_min) for the quarters'
#: bounds to be worth their four passes over the batch.
QUARTER_CROWD = 32
#: Metres a candidate must clear those pieces' bounds by: far more than the rounding of a
#: bilinear look-up, so that the walk would have found no sample below h_min either.
CLEAR_SLACK = 1e-6
#: Metres an exactly solved piece may read below h_min and still be clear: the rounding of its
#: quadratic from the cell's corners (~1e-13 m at heights of hundreds of metres), which is not
#: ``ground_at``'s. A waypoint the decoder holds at h_min exactly would otherwise read a few
#: 1e-15 m below it. Ten times inside the certificate's tolerance (1e-9 m).
ROUND_OFF = 1e-10
#: Floats of ``terrain_violations``'s scratch: the stack and the quarters' bounds.
TERRAIN_SCRATCH = 4 * STACK + QUARTERS


@kernel
def separation_scratch(K):
    """Floats of ``separation_violation``'s scratch for K waypoints: the batch's boxes."""
    return 6 * (K + 2)


@kernel
def separation_violation(P, n, group, cand, pts, gnd, out, scratch):
    """``out`` (N,): Σ over segments k = 0..K and every other UAV m of
    max(0, need − closest approach of n and m on segment k), true altitudes; need =
    ``P.separation[n, m]`` (r_n + r_m + d_s and the flight buffer). The UAVs that move
    together with ``group`` (itself and ``P.carried[group]``) keep their distances and are not
    checked: ``group`` is n itself, or the sub-leader that carries n. A leg of m farther from
    the box of every candidate's same leg than the need (``_apart``) is skipped: its terms are
    0 (in a formation of 32 most UAVs are far from a converged swarm of one).

    Parameters: ``P`` the ``ProblemArrays``; ``n`` the UAV checked; ``group`` as above; ``cand`` (4,
    K+2, N) the candidates' paths (x, y, z_agl, ground per waypoint); ``pts`` (S, K+2, 3), ``gnd``
    (S, K+2) every UAV's path and ground; ``out`` (N,) the violations, metres; ``scratch``
    ``separation_scratch(K)`` floats (the hot loop allocates nothing).
    """
    S = pts.shape[0]
    K1 = cand.shape[1] - 1
    N = cand.shape[2]
    for i in range(N):
        out[i] = 0.0
    boxes = scratch[: 6 * (K1 + 1)].reshape((K1 + 1, 6))
    _segment_boxes(cand, boxes)
    for m in range(S):
        if m in (n, group) or P.carried[group, m] != 0.0:
            continue
        need = P.separation[n, m]
        need2 = need * need
        for k in range(K1):
            ax = pts[m, k, 0]
            ay = pts[m, k, 1]
            az = pts[m, k, 2] + gnd[m, k]
            bx = pts[m, k + 1, 0]
            by = pts[m, k + 1, 1]
            bz = pts[m, k + 1, 2] + gnd[m, k + 1]
            if _apart(boxes, k, ax, ay, az, bx, by, bz, need2):
                continue  # every candidate's segment k is farther than need from m's
            mx = bx - ax
            my = by - ay
            mz = bz - az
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


#: Relative margin by which a pair of segment boxes must be farther apart than ``need`` for
#: ``separation_violation`` to skip the pair: far more than the rounding of its closest
#: approach, so that a skipped pair is one whose exact term would have read 0 (the same sums,
#: bit for bit).
APART_SLACK = 1e-6


@kernel
def _segment_boxes(cand, boxes):
    """``boxes`` (K+2, 6): in rows 0..K, per segment k the box (x, y, true altitude; min then
    max) holding segment k of every candidate of ``cand`` (4, K+2, N)."""
    K2 = cand.shape[1]
    N = cand.shape[2]
    # each waypoint's extent over the candidates first, then a segment's is its two ends'
    for j in range(K2):
        lo_x = hi_x = cand[0, j, 0]
        lo_y = hi_y = cand[1, j, 0]
        lo_z = hi_z = cand[2, j, 0] + cand[3, j, 0]
        for i in range(1, N):
            x = cand[0, j, i]
            y = cand[1, j, i]
            z = cand[2, j, i] + cand[3, j, i]
            lo_x = min(lo_x, x)
            hi_x = max(hi_x, x)
            lo_y = min(lo_y, y)
            hi_y = max(hi_y, y)
            lo_z = min(lo_z, z)
            hi_z = max(hi_z, z)
        boxes[j, 0], boxes[j, 1], boxes[j, 2] = lo_x, lo_y, lo_z
        boxes[j, 3], boxes[j, 4], boxes[j, 5] = hi_x, hi_y, hi_z
    for k in range(K2 - 1):  # row k+1 still holds waypoint k+1's extent when row k is made
        for c in range(3):
            boxes[k, c] = min(boxes[k, c], boxes[k + 1, c])
            boxes[k, 3 + c] = max(boxes[k, 3 + c], boxes[k + 1, 3 + c])


@kernel(inline=True)
def _gap(lo, hi, p, q):
    """How far the interval [lo, hi] is from the interval between p and q (0 if they meet)."""
    return max(lo - max(p, q), min(p, q) - hi, 0.0)


@kernel(inline=True)
def _apart(boxes, k, ax, ay, az, bx, by, bz, need2):
    """Whether the box of segment k of a batch and the segment a → b are surely farther apart
    than sqrt(need2): then no point of the one is within it of any point of the other, nor is
    any UAV on the one at any instant from one on the other."""
    gx = _gap(boxes[k, 0], boxes[k, 3], ax, bx)
    gy = _gap(boxes[k, 1], boxes[k, 4], ay, by)
    gz = _gap(boxes[k, 2], boxes[k, 5], az, bz)
    return gx * gx + gy * gy + gz * gz > need2 * (1.0 + APART_SLACK) + APART_SLACK


@kernel(inline=True)
def _cell(v, v0, inv_dv, cells):
    """Index of the terrain cell holding coordinate v (clamped to the grid, as ``ground_at``)."""
    f = min(max((v - v0) * inv_dv, 0.0), float(cells))
    return min(int(f), cells - 1)


@kernel(inline=True)
def _next_line(a, b, inv_b, s, cells):
    """The grid line an axis crosses next after the fraction s, on a segment whose coordinate
    in cells is a + s · b (1/b: ``inv_b``): (its index, the fraction where it does; ∞ if it
    crosses none of lines 0 .. cells − 1, the grid's nodes, whose outer two start the
    clamping)."""
    if b == 0.0:
        return 0.0, np.inf
    f = a + s * b
    j = np.floor(f) + 1.0 if b > 0.0 else np.ceil(f) - 1.0
    j = max(j, 0.0) if b > 0.0 else min(j, cells - 1.0)
    if j < 0.0 or j > cells - 1.0:
        return j, np.inf
    return j, (j - a) * inv_b


@kernel(inline=True)
def _lowest_on_piece(heights, grid, limits, xa, ya, dx, dy, ta, tb, s0, s1):
    """The exact lowest height above the terrain on the piece s0..s1 of the segment from
    (xa, ya) + s · (dx, dy) climbing from true altitude ta (s = 0) to tb (s = 1).

    The piece is walked cell by cell (the fractions where x or y crosses a grid line, or the
    grid's edge where the clamping starts). Inside a cell the bilinear terrain along the line
    is a quadratic in s, whose coefficients come from the cell's four corners; so is the
    height above it, and its lowest point is an end or the vertex.

    Parameters: ``heights``, ``grid``, ``limits`` the terrain as ``terrain_violations`` takes it;
    ``xa``, ``ya`` the segment's start, ``dx``, ``dy`` its horizontal vector (local metres); ``ta``,
    ``tb`` its true altitudes at the ends; ``s0``, ``s1`` the piece (fractions of the segment).
    """
    ny, nx = heights.shape
    # The segment in cells: column ax + s · bx, row ay + s · by.
    ax = (xa - grid[0]) * limits[2]
    bx = dx * limits[2]
    ay = (ya - grid[1]) * limits[3]
    by = dy * limits[3]
    inv_bx = 1.0 / bx if bx != 0.0 else 0.0
    inv_by = 1.0 / by if by != 0.0 else 0.0
    step_x = 1.0 if bx > 0.0 else -1.0
    step_y = 1.0 if by > 0.0 else -1.0
    jx, sx = _next_line(ax, bx, inv_bx, s0, nx)
    jy, sy = _next_line(ay, by, inv_by, s0, ny)
    climb = tb - ta
    lowest = np.inf
    u0 = s0
    while u0 < s1:
        u1 = min(min(sx, sy), s1)
        if sx <= u1:
            jx += step_x
            sx = (jx - ax) * inv_bx if 0.0 <= jx <= nx - 1.0 else np.inf
        if sy <= u1:
            jy += step_y
            sy = (jy - ay) * inv_by if 0.0 <= jy <= ny - 1.0 else np.inf
        if u1 <= u0:
            continue
        # The cell under the middle of u0..u1 and where the line enters it (tx, ty in [0, 1]),
        # as ground_at clamps: outside the grid, the coordinate is held at its edge.
        um = 0.5 * (u0 + u1)
        fx = ax + um * bx
        fy = ay + um * by
        inside_x = 0.0 <= fx <= nx - 1.0
        inside_y = 0.0 <= fy <= ny - 1.0
        ix = min(int(min(max(fx, 0.0), nx - 1.0)), nx - 2)
        iy = min(int(min(max(fy, 0.0), ny - 1.0)), ny - 2)
        tx = ax + u0 * bx - ix if inside_x else min(max(fx, 0.0), nx - 1.0) - ix
        ty = ay + u0 * by - iy if inside_y else min(max(fy, 0.0), ny - 1.0) - iy
        length = u1 - u0
        gx = length * bx if inside_x else 0.0
        gy = length * by if inside_y else 0.0
        h00 = heights[iy, ix]
        e1 = heights[iy, ix + 1] - h00
        e2 = heights[iy + 1, ix] - h00
        e3 = heights[iy + 1, ix + 1] - h00 - e1 - e2
        # Height above the terrain at r ∈ [0, 1] of u0..u1: f0 + f1 r + f2 r².
        f0 = ta + u0 * climb - (h00 + e1 * tx + e2 * ty + e3 * tx * ty)
        f1 = length * climb - (e1 * gx + e2 * gy + e3 * (tx * gy + ty * gx))
        f2 = -e3 * gx * gy
        lowest = min(lowest, min(f0, f0 + f1 + f2))
        if f2 > 0.0 and f1 < 0.0 < f1 + 2.0 * f2:
            lowest = min(lowest, f0 - f1 * f1 / (4.0 * f2))
        u0 = u1
    return lowest


@kernel(inline=True)
def _lowest_altitude(ta, tb, s0, s1):
    """The lowest true altitude on the piece s0..s1 of a segment climbing from ta to tb (an
    end: the climb is linear), computed the same way by every bound that uses it."""
    return min(ta + s0 * (tb - ta), ta + s1 * (tb - ta))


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
    them; ∞ if none is checked or the box is wider than the table.

    Parameters: ``highest``, ``log2``, ``grid``, ``limits`` the terrain's bounds as
    ``terrain_violations`` takes them; ``cand`` (4, K+2, N) the candidates' paths; ``k`` the
    segment; ``enough`` (N,) as ``terrain_violations``'s; ``s0``, ``s1`` the piece (fractions of the
    segment).
    """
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
    return _box_highest(
        highest,
        log2,
        _cell(y_lo, gy0, inv_y, cy),
        _cell(y_hi, gy0, inv_y, cy),
        _cell(x_lo, gx0, inv_x, cx),
        _cell(x_hi, gx0, inv_x, cx),
    )


@kernel
def terrain_violations(heights, grid, limits, highest, log2, cand, enough, out, scratch, sign):
    """``out[i]`` += Σ over the K+1 segments of candidate i (``cand`` (4, K+2, N)) of
    max(0, h_min − the lowest height above the terrain along the segment). Candidates with
    ``enough[i] < 0`` are skipped; the others stop once their sum exceeds ``enough[i]``
    (∞: the whole sum; the array is used up).

    ``sign`` −1.0 checks the ceiling instead: with the terrain turned upside down (heights,
    limits and highest from ``problem.ceiling_bounds``: −heights, −h_max and the sparse table
    of −heights, i.e. of the lowest nodes) and every altitude negated as it is read, "at most
    h_max above the terrain" is "at least −h_max above the mirrored terrain", and the same
    walk bounds the lowest ground under each piece. Negation is exact: ``sign`` 1.0 reads the
    candidates bit for bit as before.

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
    bound is no lower), then, if at least ``QUARTER_CROWD`` candidates are left, under each of
    the ``QUARTERS`` pieces of it. A candidate that clears every quarter's bound by
    ``CLEAR_SLACK`` has no point below h_min, and its walk would have found none (it would
    never halve past the quarters, whose pieces' own bounds are no lower): skipping it changes
    no answer, to the bit, whatever else is in the batch.

    A segment end at a waypoint the decoder holds at h_min (z_agl = h_min, common: the band's
    floor clamps the swarm) makes every piece that contains it fail its bound, whose lowest
    altitude is at most that waypoint's and whose highest node at least its ground: such a
    segment skips the quarters, and such a piece its look-up, on the way down to the exact
    solve there.

    Parameters: ``heights``, ``grid``, ``limits``, ``highest``, ``log2`` the terrain, as above;
    ``cand`` (4, K+2, N) the candidates' paths (x, y, z_agl, ground per waypoint); ``enough`` (N,)
    as above; ``out`` (N,) in and out, metres; ``scratch`` as above; ``sign`` 1.0 (the floor) or
    −1.0 (the ceiling).
    """
    stack = scratch[: 4 * STACK].reshape((STACK, 4))
    quarter = scratch[4 * STACK : 4 * STACK + QUARTERS]
    gx0, gy0, gdx, gdy = grid[0], grid[1], grid[2], grid[3]
    hmin, short, inv_x, inv_y = limits[0], limits[1], limits[2], limits[3]
    cy, cx = heights.shape[0] - 1, heights.shape[1] - 1
    # Segments outermost: the candidates' coordinates of one segment are contiguous.
    for k in range(cand.shape[1] - 1):
        whole = _region_highest(highest, log2, grid, limits, cand, k, enough, 0.0, 1.0)
        # The quarters' bounds cost four passes over the batch: worth it only for a crowd of
        # candidates that the whole bound leaves and that the quarters could clear (an end
        # held at h_min clears none).
        crowd = 0
        for i in range(cand.shape[2]):
            za = sign * cand[2, k, i]
            zb = sign * cand[2, k + 1, i]
            ta = za + sign * cand[3, k, i]
            tb = zb + sign * cand[3, k + 1, i]
            left = _lowest_altitude(ta, tb, 0.0, 1.0) - whole < hmin
            crowd += 1 if (enough[i] >= 0.0) & (za > hmin) & (zb > hmin) & left else 0
        use_quarters = crowd >= QUARTER_CROWD
        quarters_ready = False
        for i in range(cand.shape[2]):
            if enough[i] < 0.0:
                continue
            xa = cand[0, k, i]
            ya = cand[1, k, i]
            za = sign * cand[2, k, i]
            dx = cand[0, k + 1, i] - xa
            dy = cand[1, k + 1, i] - ya
            zb = sign * cand[2, k + 1, i]
            ta = za + sign * cand[3, k, i]
            tb = zb + sign * cand[3, k + 1, i]
            if _lowest_altitude(ta, tb, 0.0, 1.0) - whole >= hmin:
                continue  # the walk's first piece: clear of every candidate's highest node
            clear = use_quarters and za > hmin and zb > hmin
            if clear and not quarters_ready:
                for q in range(QUARTERS):
                    quarter[q] = _region_highest(
                        highest,
                        log2,
                        grid,
                        limits,
                        cand,
                        k,
                        enough,
                        q / QUARTERS,
                        (q + 1) / QUARTERS,
                    )
                quarters_ready = True
            for q in range(QUARTERS if clear else 0):
                s0 = q / QUARTERS
                s1 = (q + 1) / QUARTERS
                low = _lowest_altitude(ta, tb, s0, s1) - quarter[q]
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
                # A piece that ends at a waypoint held at h_min is halved or solved without
                # its look-up (its bound is at most h_min), unless the walk is out of work.
                pinned = (s0 == 0.0 and za <= hmin) or (s1 == 1.0 and zb <= hmin)
                bound = -np.inf
                if not pinned or budget <= 0 or top + 2 > STACK:
                    x0 = xa + s0 * dx
                    x1 = xa + s1 * dx
                    y0 = ya + s0 * dy
                    y1 = ya + s1 * dy
                    c0 = _cell(min(x0, x1), gx0, inv_x, cx)
                    c1 = _cell(max(x0, x1), gx0, inv_x, cx)
                    r0 = _cell(min(y0, y1), gy0, inv_y, cy)
                    r1 = _cell(max(y0, y1), gy0, inv_y, cy)
                    high = _box_highest(highest, log2, r0, r1, c0, c1)
                    bound = _lowest_altitude(ta, tb, s0, s1) - high
                    if bound >= hmin:
                        continue
                if horiz < 0.0:
                    horiz = np.sqrt(dx * dx + dy * dy)
                if (s1 - s0) * horiz <= short:
                    low = _lowest_on_piece(heights, grid, limits, xa, ya, dx, dy, ta, tb, s0, s1)
                    if low < hmin - ROUND_OFF:
                        lowest = min(lowest, low)
                        break
                    continue
                if budget <= 0 or top + 2 > STACK:  # out of work: the bound stands
                    lowest = min(lowest, bound)
                    continue
                sm = 0.5 * (s0 + s1)
                am = (
                    ta
                    + sm * (tb - ta)
                    - ground_at(heights, gx0, gy0, gdx, gdy, xa + sm * dx, ya + sm * dy)
                )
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
