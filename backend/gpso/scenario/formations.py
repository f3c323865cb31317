"""V and grid formations of any size built from a scenario's leader, as the web client's V and
grid presets do (frontend/src/formation.js, oriented along the leader's track): the
formation-size benchmark plans the same flight with 3 … 64 UAVs, and a test checks that 16 in a
V are the bundled ``v-16`` exactly and 32 in a grid ``grid-32``.

The V: follower j (j = 1 … n − 1) of rank ⌈j / 2⌉ sits rank · s / 2 to the left (odd j) or
right (even j) of the leader and rank · s · √3 / 2 behind it. The grid: rows of ⌈√n⌉ cells
behind the leader, who flies in the middle of the front row; the cells taken row by row, each
row from its middle outwards (left first). Edges: the leader to everyone, then each pair of
followers at most the spacing apart; μ^(n) = 1 on a UAV's edge to its leader or its own
followers, 0.01 on its edges to peers, 0 elsewhere (the paper's examples).
"""

from __future__ import annotations

import math

from gpso.scenario import Formation, Scenario, Uav

__all__ = ["grid_formation", "v_formation"]


def _v_offsets(n: int, spacing: float) -> list[tuple[float, float]]:
    """(right, forward) of the leader and n − 1 followers in a V, metres."""
    out = []
    for j in range(n):
        rank = math.ceil(j / 2)
        side = -1.0 if j % 2 == 1 else 1.0
        out.append((side * rank * spacing / 2, -rank * spacing * math.sqrt(3) / 2))
    return out


def _grid_offsets(n: int, spacing: float) -> list[tuple[float, float]]:
    """(right, forward) of the leader and n − 1 followers in a grid, metres."""
    cols = math.ceil(math.sqrt(n))
    cells = [(j % cols, j // cols) for j in range(math.ceil(n / cols) * cols)]
    cells.sort(key=lambda cr: (cr[1], abs(cr[0] - (cols - 1) / 2), cr[0]))
    c0, r0 = cells[0]
    return [((c - c0) * spacing, (r0 - r) * spacing) for c, r in cells[:n]]


def v_formation(template: Scenario, n: int, spacing: float) -> Scenario:
    """``template`` with n UAVs in a V behind its top leader (which keeps its start, target and
    altitudes), oriented along the leader's track, one layer deep."""
    return _formation(template, _v_offsets(n, spacing), spacing)


def grid_formation(template: Scenario, n: int, spacing: float) -> Scenario:
    """``template`` with n UAVs in a grid behind its top leader (as ``v_formation``)."""
    return _formation(template, _grid_offsets(n, spacing), spacing)


def _formation(template: Scenario, offsets: list[tuple[float, float]], spacing: float) -> Scenario:
    """``template``'s top leader and followers at ``offsets`` (right, forward) around its start
    and its target, along its track; edges and weights as the module's docstring says."""
    n = len(offsets)
    lead = template.root()
    dx, dy = lead.target[0] - lead.start[0], lead.target[1] - lead.start[1]
    length = math.hypot(dx, dy)
    fwd = (dx / length, dy / length)
    right = (fwd[1], -fwd[0])
    ids = [lead.id] + [f"f{j}" for j in range(1, n)]

    def place(p: tuple[float, float, float], off: tuple[float, float]) -> tuple[float, ...]:
        r, f = off
        return (
            round(p[0] + r * right[0] + f * fwd[0], 3),
            round(p[1] + r * right[1] + f * fwd[1], 3),
            p[2],
        )

    edges = [(lead.id, i) for i in ids[1:]]
    for a in range(1, n):
        for b in range(a + 1, n):
            (ra, fa), (rb, fb) = offsets[a], offsets[b]
            if math.hypot(ra - rb, fa - fb) <= spacing * 1.001:
                edges.append((ids[a], ids[b]))
    uavs = []
    for j, uid in enumerate(ids):
        weights = [0.0 if uid not in e else (1.0 if lead.id in e else 0.01) for e in edges]
        uavs.append(
            Uav(
                id=uid,
                role="leader" if j == 0 else "follower",
                leader=None if j == 0 else lead.id,
                start=place(lead.start, offsets[j]),
                target=place(lead.target, offsets[j]),
                body_radius_m=lead.body_radius_m,
                edge_weights=weights,
            )
        )
    return template.model_copy(
        update={"uavs": uavs, "formation": Formation(edges=edges), "initial_paths": None}
    )
