"""Property: whatever the scenario, a plan the default (field) mode calls feasible is safe along
its whole flight by the independent certificate and by dense sampling, and a plan whose
certificate fails cannot reach a drone without the override."""

from __future__ import annotations

import math
from itertools import combinations, pairwise
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpso.planner import plan
from gpso.safety import TimedPaths, certify
from gpso.safety.release_rule import release_problems
from gpso.scenario import Plan, Scenario
from gpso.terrain import load_height_grid
from gpso.terrain.synthetic import write_synthetic_dem
from tests.support.valley import valley_scenario, write_valley_dem

ORIGIN = (334000.0, 6250000.0)


def scenario(seed: int, uavs: int, cylinders: int, dem: str) -> Scenario:
    """A formation of ``uavs`` in a V, 10 m apart, flying 250 m across hilly terrain past
    random cylinders (none on the starts or targets)."""
    rng = np.random.default_rng(seed)
    offsets = [(0.0, 0.0)] + [
        (-10.0 * (i // 2 + 1), 10.0 * (i // 2 + 1) * (1 if i % 2 else -1)) for i in range(uavs - 1)
    ]
    start, target = np.array([60.0, 60.0]), np.array([260.0, 220.0])
    heading = math.atan2(*(target - start)[::-1])
    c, s = math.cos(heading), math.sin(heading)
    rotated = [np.array([c * a - s * b, s * a + c * b]) for a, b in offsets]
    ends = [[(start + r).tolist() for r in rotated], [(target + r).tolist() for r in rotated]]
    ids = ["leader"] + [f"f{i}" for i in range(1, uavs)]
    edges = [("leader", f) for f in ids[1:]] + list(pairwise(ids[1:]))
    obstacles: list[dict[str, Any]] = []
    while len(obstacles) < cylinders:
        x, y, r = rng.uniform(100, 220), rng.uniform(80, 200), rng.uniform(3, 12)
        clear = all(math.dist((x, y), p) > r + 40 for p in ends[0] + ends[1])
        if clear:
            obstacles.append({"name": f"c{len(obstacles)}", "x": x, "y": y, "radius_m": r})
    data = {
        "name": f"random-{seed}",
        "window": {"x_min_m": 0, "x_max_m": 320, "y_min_m": 0, "y_max_m": 300},
        "terrain": {"kind": "geotiff", "path": dem, "origin": [ORIGIN[0] + 50, ORIGIN[1] + 50]},
        "altitude": {"h_min_m": 5, "h_max_m": 35},
        "safety_clearance_m": float(rng.uniform(1, 4)),
        "obstacles": obstacles,
        "uavs": [
            {
                "id": i,
                "role": "leader" if i == "leader" else "follower",
                "leader": None if i == "leader" else "leader",
                "start": [*ends[0][n], 20.0],
                "target": [*ends[1][n], 20.0],
                "edge_weights": [1.0 if i in e else 0.0 for e in edges],
            }
            for n, i in enumerate(ids)
        ],
        "formation": {"edges": edges},
        "waypoints": 6,
        "pso": {
            "outer": {"particles": 8, "iterations": 4},
            "inner": {"particles": 8, "iterations": 4},
            # the refinement's rounds (and their safety rule) too, but few: each costs more
            # than the whole game at this budget
            "equilibrium_rounds": 2,
        },
    }
    return Scenario.model_validate(data)


def dense_margins(p: Plan, grid: Any, step_m: float = 0.05) -> tuple[float, float, float, float]:
    """(obstacle clearance − d_s, separation − need, AGL − h_min, h_max − AGL): the smallest
    margins of the timed trajectories sampled every ``step_m`` of the longest leg, terrain by
    the planner's sampler."""
    sc = p.scenario
    xyz = np.array([u.waypoints for u in p.uavs])
    xyz[..., 2] += np.array([u.ground for u in p.uavs])
    legs = max(1, int(np.ceil(np.linalg.norm(np.diff(xyz, axis=1), axis=2).max() / step_m)))
    t = np.linspace(0.0, 1.0, legs + 1)
    track = xyz[:, :-1, None] + t[None, None, :, None] * np.diff(xyz, axis=1)[:, :, None]
    track = track.reshape(len(p.uavs), -1, 3)  # (S, samples, 3), same instants for all
    obstacle = math.inf
    for n, u in enumerate(sc.uavs):
        for ob in sc.obstacles:
            gap = np.hypot(track[n, :, 0] - ob.x, track[n, :, 1] - ob.y) - ob.radius_m
            obstacle = min(obstacle, float(gap.min()) - u.body_radius_m - sc.safety_clearance_m)
    separation = math.inf
    for a, b in combinations(range(len(sc.uavs)), 2):
        need = sc.uavs[a].body_radius_m + sc.uavs[b].body_radius_m + sc.safety_clearance_m
        separation = min(
            separation, float(np.linalg.norm(track[a] - track[b], axis=1).min()) - need
        )
    agl = track[..., 2] - grid.sample(track[..., 0], track[..., 1])
    band = sc.altitude
    return obstacle, separation, float(agl.min()) - band.h_min_m, band.h_max_m - float(agl.max())


@pytest.mark.slow
# Each example plans a whole formation: a few, not the profile's.
@settings(max_examples=6, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), uavs=st.integers(3, 9), cylinders=st.integers(0, 5))
def test_field_safe_plans_are_safe_along_the_whole_flight(
    tmp_path: Path, seed: int, uavs: int, cylinders: int
) -> None:
    dem = tmp_path / f"hills-{seed}.tif"
    if not dem.exists():
        write_synthetic_dem(dem, origin=ORIGIN, seed=seed)
    sc = scenario(seed, uavs, cylinders, dem.name)
    p = plan(sc, base_dir=tmp_path)
    grid = load_height_grid(sc, tmp_path)
    assert p.certificate is not None and p.certificate.mode == "field"
    # The certificate in the plan is what the independent routine says now.
    again = certify(sc, TimedPaths.of(p), grid)
    assert again == p.certificate
    if p.feasible:
        assert p.certificate.field_safe
        assert min(dense_margins(p, grid)) >= -1e-6
        assert release_problems(p, grid) == []
    else:
        assert release_problems(p, grid), "an unsafe plan must be refused"


def test_the_ceiling_holds_over_a_valley(tmp_path: Path) -> None:
    """Start and target 30 m above the valley's rims: the straight line would be 70 m above
    the valley floor, over the band's 50 m ceiling. A field-safe plan dips into the valley
    between its waypoints: no point of any path, sampled every 0.5 m, is more than h_max above
    the DEM, and the certificate's highest point per path is the dense samples' highest."""
    write_valley_dem(tmp_path / "valley.tif")
    sc = valley_scenario()
    grid = load_height_grid(sc, tmp_path)
    p = plan(sc, base_dir=tmp_path)
    assert p.feasible and p.certificate is not None and p.certificate.field_safe
    assert min(dense_margins(p, grid, step_m=0.5)) >= -1e-6
    xyz = TimedPaths.of(p).xyz
    for n, high in enumerate(p.certificate.highest_agl):
        fine = np.linspace(0.0, 1.0, 2001)
        track = xyz[n, :-1, None] + fine[None, :, None] * np.diff(xyz[n], axis=0)[:, None]
        track = track.reshape(-1, 3)
        dense = float((track[:, 2] - grid.sample(track[:, 0], track[:, 1])).max())
        assert high.uav == p.uavs[n].id
        assert dense - 1e-9 <= high.agl_m <= dense + 0.01, (high, dense)
        assert high.agl_m <= 50.0 + 1e-9
