"""The five cost terms of UAV n (eq. 1-13, as docs/interpretation.md states them) and their sum.

Two safety models (``P.params[3]``): the paper's (0), where a collision is checked at waypoints
and d_s is a penalty band around each cylinder; and field mode (1), where d_s is hard and the
separation and terrain clearance hold along whole segments (``kernels.field``). In field mode an
infeasible candidate costs ``BIG · (1 + violation in metres)``: more than any feasible one, and
ordered by how far it misses, so that a swarm with no feasible particle still moves toward the
feasible region (an exact penalty) instead of being drawn afresh.

The terms are computed for a batch of N candidate paths of UAV n at once (``cand`` (4, K+2, N),
see geometry.py) against everyone else's current paths ``pts`` (S, K+2, 3) / ``gnd`` (S, K+2).
Every loop over candidates is innermost and branch-free, so it runs in SIMD lanes; a single path
is a batch of one (``uav_cost``, ``cost_terms``). ∞ is a real infinity: a path is feasible iff
every weighted term is finite.
"""

import numpy as np

from gpso.core.jit import kernel
from gpso.planner.kernels.authors import authors_terms
from gpso.planner.kernels.field import (
    TERRAIN_SCRATCH,
    separation_scratch,
    separation_violation,
    terrain_violations,
)
from gpso.planner.kernels.geometry import as_candidates
from gpso.planner.kernels.trig import atan2
from gpso.terrain import ground_at

INF = np.inf
#: Field mode: the cost of an infeasible candidate is BIG · (1 + violation); every feasible cost
#: is far below it (the largest window's squared lengths times any sane weight).
BIG = 1e30


#: Per-candidate rows of ``cost_batch``'s live batch: indices, cost, bound, violation, enough.
_LIVE_ROWS = 5


@kernel
def work_size(K, N):
    """Scratch floats ``cost_batch`` needs for N candidates of K waypoints."""
    live = _LIVE_ROWS * N + 4 * (K + 2) * N  # the live candidates' rows and their copy
    return 5 * N + _term_size(K, N) + live + _checks_size(K) + _carried_size(K, N)


@kernel
def _term_size(K, N):
    """Scratch floats the terms share: the largest (J5's), with J3's boxes and flags."""
    K1 = K + 1
    return max(3, 7 * K1 + 4) * N + 5 * K1 + 4


@kernel
def _terrain_size():
    """Scratch floats of ``field.terrain_violations``."""
    return TERRAIN_SCRATCH


@kernel
def _checks_size(K):
    """Scratch floats of the field checks of ``_field_violations`` (one after the other)."""
    return max(_terrain_size(), separation_scratch(K))


@kernel
def _carried_size(K, N):
    """Scratch floats of ``_carried_violations``: four per-candidate rows, the moved batch and
    J3's or the terrain check's scratch."""
    K1 = K + 1
    return (4 * (K + 2) + 4) * N + max(K1 * N + 5 * K1 + 4, _checks_size(K))


#: Relative and absolute slack of ``_far_from``: far more than the rounding of the distances it
#: stands for, so that a skipped term is one that would have been exactly 0.
FAR_SLACK = 1e-9


@kernel
def _horizontal_boxes(cand, boxes):
    """``boxes`` (K+2, 4): at each waypoint of ``cand`` (4, K+2, N), the lowest and highest x
    and y over the candidates. Segment k of every candidate lies in the box of rows k, k+1."""
    for k in range(cand.shape[1]):
        x_lo, x_hi, y_lo, y_hi = INF, -INF, INF, -INF
        for i in range(cand.shape[2]):
            x = cand[0, k, i]
            y = cand[1, k, i]
            x_lo, x_hi = min(x_lo, x), max(x_hi, x)
            y_lo, y_hi = min(y_lo, y), max(y_hi, y)
        boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3] = x_lo, x_hi, y_lo, y_hi


@kernel(inline=True)
def _far_from(boxes, k, cx, cy, reach):
    """Whether segment k of every candidate (inside rows k and k+1 of ``boxes``) stays farther
    than ``reach`` from (cx, cy) horizontally, with ``FAR_SLACK`` to spare."""
    gx = max(min(boxes[k, 0], boxes[k + 1, 0]) - cx, cx - max(boxes[k, 1], boxes[k + 1, 1]), 0.0)
    gy = max(min(boxes[k, 2], boxes[k + 1, 2]) - cy, cy - max(boxes[k, 3], boxes[k + 1, 3]), 0.0)
    limit = reach * (1.0 + FAR_SLACK) + FAR_SLACK
    return gx * gx + gy * gy > limit * limit


@kernel(inline=True)
def segment_distance(cx, cy, ax, ay, bx, by, inv_seg2):
    """Eq. 8: the distance from a cylinder's centre C = (cx, cy) to the horizontal projection
    of the segment a b: the perpendicular distance when its foot falls inside the segment
    (𝒜 ≥ 0), else the nearer end point; ‖C − a‖ for a degenerate segment. ``inv_seg2``:
    1 / ‖b − a‖² (∞ when degenerate), computed once per segment for all cylinders. Squared
    distances throughout, one square root at the end.

    Parameters: ``cx``, ``cy`` the centre; ``ax``, ``ay``, ``bx``, ``by`` the segment's ends (local
    metres); ``inv_seg2`` as above.
    """
    to_a = (cx - ax) ** 2 + (cy - ay) ** 2
    to_b = (cx - bx) ** 2 + (cy - by) ** 2
    ux = bx - ax
    uy = by - ay
    along = ux * (cx - ax) + uy * (cy - ay)
    back = (ax - bx) * (cx - bx) + (ay - by) * (cy - by)
    cross = ux * (ay - cy) - (ax - cx) * uy
    perp2 = cross * cross * inv_seg2
    d2 = perp2 if along * back >= 0.0 else min(to_a, to_b)
    return np.sqrt(to_a if inv_seg2 == INF else d2)


@kernel
def _j1_formation(P, n, cand, pts, gnd, out, work):
    """Eq. 2-6: Σ_k Σ_e μ^(n)_e ‖(P_a(k) − P_b(k)) − (P_ar − P_br)‖², k = 1..K; in the paper's
    model ∞ if at some waypoint UAV n's nearest neighbour (true 3-D distance) is ≤ d_s + 2 r_n
    (field mode checks separation along the segments instead, ``field.separation_violation``);
    UAVs that move with n (``P.carried``) are not checked.

    Parameters: ``P`` the ``ProblemArrays``; ``n`` the UAV scored; ``cand`` (4, K+2, N) the
    candidates' paths (x, y, z_agl, ground per waypoint); ``pts`` (S, K+2, 3), ``gnd`` (S, K+2)
    every UAV's path and ground; ``out`` (N,) J1 per candidate; ``work`` scratch of ``work_size``
    floats.
    """
    S = pts.shape[0]
    K = cand.shape[1] - 2
    N = cand.shape[2]
    d_min = P.params[0] + 2.0 * P.rbody[n]
    d2 = d_min * d_min
    waypoint_check = P.params[3] == 0.0
    hit = work[:N]
    acc = work[N : 2 * N]
    hit[:] = 0.0
    acc[:] = 0.0
    for k in range(1, K + 1):
        for m in range(S):
            if m == n or not waypoint_check or P.carried[n, m] != 0.0:
                continue
            mx = pts[m, k, 0]
            my = pts[m, k, 1]
            mz = pts[m, k, 2] + gnd[m, k]
            for i in range(N):
                dx = cand[0, k, i] - mx
                dy = cand[1, k, i] - my
                dz = cand[2, k, i] + cand[3, k, i] - mz
                hit[i] = 1.0 if dx * dx + dy * dy + dz * dz <= d2 else hit[i]
        for e in range(P.edges.shape[0]):
            w = P.mu[n, e]
            if w == 0.0:
                continue
            a = P.edges[e, 0]
            b = P.edges[e, 1]
            rx = P.ref[a, 0] - P.ref[b, 0]
            ry = P.ref[a, 1] - P.ref[b, 1]
            rz = P.ref[a, 2] - P.ref[b, 2]
            if a == n or b == n:
                sign = 1.0 if a == n else -1.0
                o = b if a == n else a
                ox = pts[o, k, 0]
                oy = pts[o, k, 1]
                oz = pts[o, k, 2]
                for i in range(N):
                    vx = sign * (cand[0, k, i] - ox) - rx
                    vy = sign * (cand[1, k, i] - oy) - ry
                    vz = sign * (cand[2, k, i] - oz) - rz
                    acc[i] += w * (vx * vx + vy * vy + vz * vz)
            else:
                vx = pts[a, k, 0] - pts[b, k, 0] - rx
                vy = pts[a, k, 1] - pts[b, k, 1] - ry
                vz = pts[a, k, 2] - pts[b, k, 2] - rz
                const = w * (vx * vx + vy * vy + vz * vz)
                for i in range(N):
                    acc[i] += const
    for i in range(N):
        out[i] = INF if hit[i] != 0.0 else acc[i]


@kernel
def _j2_length(cand, out):
    """Eq. 7: Σ_{k=0..K} ‖P(k+1) − P(k)‖², squared true 3-D segment lengths."""
    K1 = cand.shape[1] - 1
    N = cand.shape[2]
    for i in range(N):
        out[i] = 0.0
    for k in range(K1):
        for i in range(N):
            dx = cand[0, k + 1, i] - cand[0, k, i]
            dy = cand[1, k + 1, i] - cand[1, k, i]
            dz = (cand[2, k + 1, i] + cand[3, k + 1, i]) - (cand[2, k, i] + cand[3, k, i])
            out[i] += dx * dx + dy * dy + dz * dz


@kernel
def _j3_threat(P, n, cand, out, work):
    """Eq. 8-9 over all K+1 segments and all cylinders: 0 beyond d_s + r_n + r_τ, the
    intrusion into that band inside it, and in the paper's model ∞ at or within r_n + r_τ.
    In field mode the whole band is forbidden: the term is the intrusion, a violation.
    A segment that no candidate brings within the band of a cylinder (``_far_from``) adds 0
    and is not computed: most of them, once a swarm has gathered."""
    T = P.obstacles.shape[0]
    K1 = cand.shape[1] - 1
    N = cand.shape[2]
    hard = INF if P.params[3] == 0.0 else 0.0
    for i in range(N):
        out[i] = 0.0
    if T == 0:
        return
    boxes = work[: 4 * (K1 + 1)].reshape((K1 + 1, 4))
    _horizontal_boxes(cand, boxes)
    # 1 / (squared length) of each segment's projection (∞ for a degenerate segment), computed
    # the first time a cylinder comes near the segment and kept for the other cylinders.
    inv_seg2 = work[4 * (K1 + 1) : 4 * (K1 + 1) + K1 * N].reshape((K1, N))
    inv_done = work[4 * (K1 + 1) + K1 * N : 4 * (K1 + 1) + K1 * N + K1]
    inv_done[:] = 0.0
    for t in range(T):
        cx = P.obstacles[t, 0]
        cy = P.obstacles[t, 1]
        inner = P.rbody[n] + P.obstacles[t, 2]
        outer = inner + P.params[0]
        for k in range(K1):
            if _far_from(boxes, k, cx, cy, outer):
                continue  # every term of this segment and cylinder is 0
            if inv_done[k] == 0.0:
                inv_done[k] = 1.0
                for i in range(N):
                    inv_seg2[k, i] = 1.0 / (
                        (cand[0, k + 1, i] - cand[0, k, i]) ** 2
                        + (cand[1, k + 1, i] - cand[1, k, i]) ** 2
                    )
            for i in range(N):
                d = segment_distance(
                    cx,
                    cy,
                    cand[0, k, i],
                    cand[1, k, i],
                    cand[0, k + 1, i],
                    cand[1, k + 1, i],
                    inv_seg2[k, i],
                )
                v = (outer - d) if d > inner else (outer - d) + hard
                out[i] += 0.0 if d > outer else v


@kernel
def _j4_altitude(P, cand, out):
    """Eq. 10: Σ_{k=1..K} |h(k) − h̄| inside [h_min, h_max], ∞ outside (h = z_agl)."""
    K = cand.shape[1] - 2
    N = cand.shape[2]
    hmin = P.bounds[4]
    hmax = P.bounds[5]
    hbar = 0.5 * (hmin + hmax)
    for i in range(N):
        out[i] = 0.0
    for k in range(1, K + 1):
        for i in range(N):
            h = cand[2, k, i]
            out[i] += INF if (h < hmin or h > hmax) else abs(h - hbar)


@kernel
def _carry_nonzero(hx, hy, out_x, out_y, first, stop, step, carry_x, carry_y):
    """Walk the segments first, first+step, ..: each takes its own horizontal vector, or the
    last non-zero one met on the walk if its own is zero. The carry lives in its own arrays so
    that the loops vectorise.

    Parameters: ``hx``, ``hy`` (K+1, N) each segment's horizontal vector; ``out_x``, ``out_y`` (K+1,
    N) the vectors taken; ``first``, ``stop``, ``step`` the walk (forwards or backwards, as
    ``range``); ``carry_x``, ``carry_y`` (N,) scratch.
    """
    carry_x[:] = hx[first]
    carry_y[:] = hy[first]
    for s in range(first, stop, step):
        for i in range(hx.shape[1]):
            keep = hx[s, i] == 0.0 and hy[s, i] == 0.0
            carry_x[i] = carry_x[i] if keep else hx[s, i]
            carry_y[i] = carry_y[i] if keep else hy[s, i]
            out_x[s, i] = carry_x[i]
            out_y[s, i] = carry_y[i]


@kernel
def _j5_smoothness(P, cand, out, work):
    """Eq. 11-13: β1 Σ θ(k) + β2 Σ |φ(k) − φ(k+1)| over the K+1 segments.

    θ: angle between consecutive horizontal projections, atan2(|u × v|, u · v) (eq. 11's arccos
    without its rounding trouble); a zero-length projection takes the nearest non-zero one
    before it (left side of a pair) or after it (right side), as the authors' code. φ: climb
    angle atan2(Δz, horizontal length) with true altitudes, ±π/2 for a vertical segment.
    """
    K1 = cand.shape[1] - 1
    N = cand.shape[2]
    block = K1 * N
    hx = work[:block].reshape((K1, N))
    hy = work[block : 2 * block].reshape((K1, N))
    for s in range(K1):
        for i in range(N):
            hx[s, i] = cand[0, s + 1, i] - cand[0, s, i]
            hy[s, i] = cand[1, s + 1, i] - cand[1, s, i]
    # Zero-length projections take the last non-zero one before (lx, ly) or the next one after
    # (rx, ry).
    lx = work[2 * block : 3 * block].reshape((K1, N))
    ly = work[3 * block : 4 * block].reshape((K1, N))
    rx = work[4 * block : 5 * block].reshape((K1, N))
    ry = work[5 * block : 6 * block].reshape((K1, N))
    phi = work[6 * block : 7 * block].reshape((K1, N))
    tail = 7 * block
    turn = work[tail : tail + N]
    climb = work[tail + N : tail + 2 * N]
    carry_x = work[tail + 2 * N : tail + 3 * N]
    carry_y = work[tail + 3 * N : tail + 4 * N]
    _carry_nonzero(hx, hy, lx, ly, 0, K1, 1, carry_x, carry_y)
    _carry_nonzero(hx, hy, rx, ry, K1 - 1, -1, -1, carry_x, carry_y)
    turn[:] = 0.0
    for s in range(K1 - 1):
        for i in range(N):
            ux = lx[s, i]
            uy = ly[s, i]
            vx = rx[s + 1, i]
            vy = ry[s + 1, i]
            turn[i] += atan2(abs(ux * vy - uy * vx), ux * vx + uy * vy)
    for s in range(K1):
        for i in range(N):
            dz = (cand[2, s + 1, i] + cand[3, s + 1, i]) - (cand[2, s, i] + cand[3, s, i])
            phi[s, i] = atan2(dz, np.sqrt(hx[s, i] ** 2 + hy[s, i] ** 2))
    climb[:] = 0.0
    for s in range(1, K1):
        for i in range(N):
            climb[i] += abs(phi[s, i] - phi[s - 1, i])
    for i in range(N):
        out[i] = P.params[1] * turn[i] + P.params[2] * climb[i]


@kernel
def terms_batch(P, n, cand, pts, gnd, terms, all_terms, last, work):
    """The unweighted terms J1..J``last`` of UAV n for every candidate into ``terms`` (5, N)
    (the rows after ``last`` are left as they are); with the authors' cost model
    (``P.params[5]``), their four terms in slots 1..4.

    Unless ``all_terms``, a term whose weight is 0 is skipped (left at 0), except J3 in field
    mode, which is a constraint. ``work`` is scratch (``work_size`` floats, less the 5N of the
    terms), shared by the terms one after another.

    Parameters: ``P`` the ``ProblemArrays``; ``n`` the UAV scored; ``cand`` (4, K+2, N) the
    candidates' paths (x, y, z_agl, ground per waypoint); ``pts`` (S, K+2, 3), ``gnd`` (S, K+2)
    every UAV's path and ground; ``terms`` (5, N) out; ``all_terms`` bool; ``last`` the last term
    computed (1..5); ``work`` scratch.
    """
    if P.params[5] != 0.0:  # the authors' cost (kernels.authors)
        authors_terms(P, n, cand, terms, work)
        return
    w = P.weights[n]
    N = cand.shape[2]
    field = P.params[3] != 0.0
    for j in range(last):
        if all_terms or w[j] != 0.0 or (field and j == 2):
            if j == 0:
                _j1_formation(P, n, cand, pts, gnd, terms[0], work)
            elif j == 1:
                _j2_length(cand, terms[1])
            elif j == 2:
                _j3_threat(P, n, cand, terms[2], work)
            elif j == 3:
                _j4_altitude(P, cand, terms[3])
            else:
                _j5_smoothness(P, cand, terms[4], work)
        else:
            for i in range(N):
                terms[j, i] = 0.0


@kernel
def cost_batch(P, n, cand, pts, gnd, bound, out, work):
    """J(X_n) = Σ ω_ni J_i (eq. 1) of every candidate into ``out`` (N,). ``work``:
    ``work_size`` floats of scratch.

    Paper model: a zero weight drops its term (so ω1 = 0 also drops the waypoint separation
    check). Field mode: J3 and the separation and terrain clearance along the segments are
    constraints whatever the weights; a candidate that breaks them costs BIG · (1 + violation).

    A sub-leader scored with its followers carried (``P.carried``) also answers for theirs:
    their obstacle, terrain and separation violations where they move with it
    (``_carried_violations``).

    ``bound`` (N,): the caller's personal bests. Every term and violation is ≥ 0, so the cost
    of J1..J4 (and J3's violation in field mode) is a lower bound of the whole; only the
    candidates it leaves below their bound (the live ones) get J5 and the field checks, and the
    terrain and carried checks stop once a violation makes a candidate reach its bound. The
    others get their lower bound, which changes nothing in a swarm: a candidate at or above
    its personal best is not kept either way. The sum runs over the terms in the same order
    for every candidate, so a live candidate's cost is the same number, to the bit, as with
    no bound. Pass ∞ for exact costs.

    Parameters: ``P`` the ``ProblemArrays``; ``n`` the UAV scored; ``cand`` (4, K+2, N) the
    candidates' paths (x, y, z_agl, ground per waypoint); ``pts`` (S, K+2, 3), ``gnd`` (S, K+2)
    every UAV's path and ground; ``bound`` (N,); ``out`` (N,) the costs; ``work`` scratch of
    ``work_size`` floats.
    """
    N = cand.shape[2]
    terms = work[: 5 * N].reshape((5, N))
    scratch = work[5 * N :]
    # J5 last, for the live candidates only (the authors' four terms come in one pass).
    first = 5 if P.params[5] != 0.0 else 4
    terms_batch(P, n, cand, pts, gnd, terms, False, first, scratch)
    w = P.weights[n]
    field = P.params[3] != 0.0
    for i in range(N):
        total = 0.0
        for j in range(first):
            if w[j] != 0.0 and not (field and j == 2):
                total += w[j] * terms[j, i]
        out[i] = total
    # The live candidates, gathered into a batch of their own so that the loops stay dense.
    rows = 5 * N + _term_size(cand.shape[1] - 2, N)
    idx = work[rows : rows + N]
    cost = work[rows + N : rows + 2 * N]
    limit = work[rows + 2 * N : rows + 3 * N]
    violation = work[rows + 3 * N : rows + 4 * N]
    enough = work[rows + 4 * N : rows + 5 * N]
    M = 0
    for i in range(N):
        v = terms[2, i] if field else 0.0
        if _enough(out[i], v, bound[i]) >= 0.0:
            idx[M] = i
            cost[M] = out[i]
            limit[M] = bound[i]
            violation[M] = v
            M += 1
        elif v > 0.0 and out[i] != INF:
            out[i] = BIG * (1.0 + v)
    if M == 0:
        return
    live = cand
    if M < N:
        live = work[rows + 5 * N : rows + 5 * N + 4 * cand.shape[1] * M].reshape(
            (4, cand.shape[1], M)
        )
        for c in range(4):
            for k in range(cand.shape[1]):
                for j in range(M):
                    live[c, k, j] = cand[c, k, int(idx[j])]
    if first == 4 and w[4] != 0.0:
        smooth = terms[4, :M]
        _j5_smoothness(P, live, smooth, scratch)
        for j in range(M):
            cost[j] += w[4] * smooth[j]
    if field:
        checks = work[rows + _LIVE_ROWS * N + 4 * cand.shape[1] * N :]
        _field_violations(
            P, n, live, pts, gnd, cost[:M], limit[:M], violation[:M], enough[:M], checks
        )
    for j in range(M):
        i = int(idx[j])
        out[i] = cost[j]
        if field and violation[j] > 0.0 and cost[j] != INF:
            out[i] = BIG * (1.0 + violation[j])


@kernel
def _field_violations(P, n, cand, pts, gnd, cost, bound, violation, enough, work):
    """Field mode: ``violation`` += the separation, terrain and (for a sub-leader) carried
    followers' violations of each candidate (``work``: the terrain's and the carried check's
    scratch).

    Parameters: ``P``, ``n``, ``cand``, ``pts``, ``gnd`` as ``cost_batch``'s; ``cost`` (N,) the
    weighted cost so far; ``bound`` (N,) the personal bests; ``violation`` (N,) in and out, metres;
    ``enough`` (N,) scratch (``_enough`` per candidate); ``work`` scratch.
    """
    N = cand.shape[2]
    checks = _checks_size(cand.shape[1] - 2)
    separation = enough  # its rows are free until the terrain check's bounds fill them
    separation_violation(P, n, n, cand, pts, gnd, separation, work[:checks])
    for i in range(N):
        violation[i] += separation[i]
        enough[i] = _enough(cost[i], violation[i], bound[i])
    if P.params[4] == 0.0:  # not flat: the terrain may rise or fall between waypoints
        _band_violations(P, cand, enough, violation, work[:checks])
    carries = False
    for m in range(pts.shape[0]):
        carries = carries or P.carried[n, m] != 0.0
    if carries:
        _carried_violations(P, n, cand, pts, gnd, cost, bound, violation, work[checks:])


@kernel
def _band_violations(P, cand, enough, violation, scratch):
    """Field mode on real terrain: ``violation`` += how far each candidate's segments go below
    h_min or above h_max over the terrain between its waypoints (the decoder holds the
    waypoints themselves in the band); ``enough`` and ``scratch`` as
    ``field.terrain_violations`` takes them, the floor's leftover ``enough`` bounding the
    ceiling's work."""
    terrain_violations(
        P.heights,
        P.grid,
        P.terrain_limits,
        P.highest,
        P.log2,
        cand,
        enough,
        violation,
        scratch,
        1.0,
    )
    terrain_violations(
        P.ceiling_heights,
        P.grid,
        P.ceiling_limits,
        P.ceiling_highest,
        P.log2,
        cand,
        enough,
        violation,
        scratch,
        -1.0,
    )


@kernel(inline=True)
def _enough(cost, violation, bound):
    """The further violation (in metres) past which a candidate of weighted cost ``cost`` and
    violation so far ``violation`` cannot beat its ``bound``: < 0 it cannot already; 0 any
    violation is enough (the bound is feasible)."""
    low = cost if violation == 0.0 else BIG * (1.0 + violation)
    if low >= bound:
        return -1.0
    if bound < BIG:
        return 0.0
    return bound / BIG - 1.0 - violation


@kernel
def _carried_violations(P, n, cand, pts, gnd, cost, bound, violation, work):
    """Field mode, a sub-leader n scored with its followers carried (``Problem.anticipating``):
    ``violation`` += how far each UAV carried by n breaks its own constraints when it moves
    with n's candidate, i.e. with each of its waypoints moved by n's move there (as
    ``game.carried`` moves it, without that path's re-clamping to the UAV's segment bounds;
    the refinement checks the exact path). Obstacles, terrain and separation from every UAV
    outside n's group; the group keeps its own distances.

    Only the candidates that can still beat their ``bound`` are checked (the others keep the
    lower bound of their cost, as in ``cost_batch``).

    Parameters: ``P``, ``n``, ``cand``, ``pts``, ``gnd``, ``cost``, ``bound``, ``violation``,
    ``work`` as ``_field_violations``'s.
    """
    S = pts.shape[0]
    K2 = cand.shape[1]
    N = cand.shape[2]
    idx = work[:N]
    M = 0
    for i in range(N):
        if _enough(cost[i], violation[i], bound[i]) >= 0.0:
            idx[M] = i
            M += 1
    if M == 0:
        return
    moved = work[N : N + 4 * K2 * M].reshape((4, K2, M))
    extra = work[N + 4 * K2 * N : 2 * N + 4 * K2 * N][:M]
    part = work[2 * N + 4 * K2 * N : 3 * N + 4 * K2 * N][:M]
    enough = work[3 * N + 4 * K2 * N : 4 * N + 4 * K2 * N][:M]
    rest = work[4 * N + 4 * K2 * N :]
    b = P.bounds
    g = P.grid
    flat = P.params[4] != 0.0
    for m in range(S):
        if P.carried[n, m] == 0.0:
            continue
        for j in range(M):  # the start and target stay where they are
            for c in range(3):
                moved[c, 0, j] = pts[m, 0, c]
                moved[c, K2 - 1, j] = pts[m, K2 - 1, c]
            moved[3, 0, j] = gnd[m, 0]
            moved[3, K2 - 1, j] = gnd[m, K2 - 1]
        for k in range(1, K2 - 1):
            for j in range(M):
                i = int(idx[j])
                x = min(max(pts[m, k, 0] + cand[0, k, i] - pts[n, k, 0], b[0]), b[1])
                y = min(max(pts[m, k, 1] + cand[1, k, i] - pts[n, k, 1], b[2]), b[3])
                z = min(max(pts[m, k, 2] + cand[2, k, i] - pts[n, k, 2], b[4]), b[5])
                moved[0, k, j] = x
                moved[1, k, j] = y
                moved[2, k, j] = z
                moved[3, k, j] = (
                    P.heights[0, 0] if flat else ground_at(P.heights, g[0], g[1], g[2], g[3], x, y)
                )
        _j3_threat(P, m, moved, extra, rest)
        separation_violation(P, m, n, moved, pts, gnd, part, rest)
        for j in range(M):
            i = int(idx[j])
            extra[j] += part[j]
            enough[j] = _enough(cost[i], violation[i] + extra[j], bound[i])
        if not flat:
            _band_violations(P, moved, enough, extra, rest)
        for j in range(M):
            violation[int(idx[j])] += extra[j]


@kernel
def cost_terms(P, n, pts, gnd, out):
    """All five unweighted terms of UAV n's path in ``pts`` into ``out`` (5,)."""
    terms = np.empty((5, 1))
    work = np.empty(work_size(pts.shape[1] - 2, 1))
    terms_batch(P, n, as_candidates(pts, gnd, n), pts, gnd, terms, True, 5, work)
    for j in range(5):
        out[j] = terms[j, 0]


@kernel
def solo_violation(P, n, pts, gnd):
    """Field mode: how far UAV n's path in ``pts`` breaks the constraints that involve no other
    UAV (obstacle clearance and terrain clearance), in metres; 0 if it keeps them."""
    cand = as_candidates(pts, gnd, n)
    work = np.empty(work_size(pts.shape[1] - 2, 1))
    out = np.zeros(1)
    _j3_threat(P, n, cand, out, work)
    if P.params[4] == 0.0:
        _band_violations(P, cand, np.full(1, INF), out, work[1:])
    return out[0]


@kernel
def uav_cost(P, n, pts, gnd):
    """J(X_n) of UAV n's path in ``pts``, everyone else as in ``pts``."""
    out = np.empty(1)
    work = np.empty(work_size(pts.shape[1] - 2, 1))
    cost_batch(P, n, as_candidates(pts, gnd, n), pts, gnd, np.full(1, INF), out, work)
    return out[0]
