"""Scenarios for the tests: the checkout, test-sized budgets, the bundled triangle as data, and the
real Christmas Island DEM when this machine has it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from gpso.core.settings import Folders
from gpso.scenario import PsoSettings, Scenario, SwarmSettings

__all__ = ["REPO", "christmas_dem", "needs_dem", "small_budget", "small_triangle"]

REPO = Path(__file__).resolve().parents[2]


def small_budget(scenario: Scenario, particles: int = 20, iterations: int = 20) -> Scenario:
    """The scenario with a test-sized PSO budget in both loops (about a second of work)."""
    s = SwarmSettings(particles=particles, iterations=iterations)
    return scenario.model_copy(update={"pso": PsoSettings(outer=s, inner=s)})


def small_triangle(particles: int = 10, iterations: int = 8, **extra: Any) -> dict[str, Any]:
    """The bundled triangle as a network client sends it, with a test-sized budget."""
    data: dict[str, Any] = json.loads((REPO / "scenarios/triangle.json").read_text())
    s = {"particles": particles, "iterations": iterations}
    data["pso"] = {"outer": s, "inner": s}
    data.update(extra)
    return data


def christmas_dem() -> Path | None:
    """The real Christmas Island DEM, if this machine has it (in ``Folders.dem_dir``)."""
    path = Folders().dem_dir / "ChrismasTerrain.tif"
    return path if path.is_file() else None


needs_dem = pytest.mark.skipif(
    christmas_dem() is None,
    reason="the Christmas Island DEM is absent "
    "(neither ../shared/dem/ChrismasTerrain.tif nor $GPSO_DEM_DIR)",
)


def six_uavs(particles: int = 10, iterations: int = 8, count: int = 6) -> dict[str, Any]:
    """Six UAVs (a leader and five followers in a ring, 10 m apart) crossing the triangle's
    space with two cylinders: the size of a mixed fleet of three ArduCopters and three PX4s.
    ``count`` keeps the first UAVs of the ring (four: a formation with one UAV too many for a
    fleet of three) and the edges between them."""
    offsets = [(0, 0), (-10, -5), (10, -5), (-10, -15), (10, -15), (0, -20)][:count]
    ids = ["leader", "f1", "f2", "f3", "f4", "f5"][:count]
    ring = [e for e in [(0, 1), (0, 2), (1, 3), (2, 4), (3, 5), (4, 5)] if max(e) < count]
    uavs = []
    for n, (uid, (dx, dy)) in enumerate(zip(ids, offsets, strict=True)):
        weights = [1.0 if n in edge else 0.0 for edge in ring]
        uav: dict[str, Any] = {
            "id": uid,
            "role": "leader" if n == 0 else "follower",
            "start": [30 + dx, 30 + dy, 20],
            "target": [110 + dx, 120 + dy, 20],
            "edge_weights": weights,
        }
        if n:
            uav["leader"] = "leader"
        uavs.append(uav)
    s = {"particles": particles, "iterations": iterations}
    return {
        "name": "six" if count == 6 else f"ring of {count}",
        "window": {"x_min_m": 0, "x_max_m": 140, "y_min_m": 0, "y_max_m": 140},
        "altitude": {"h_min_m": 5, "h_max_m": 35},
        "terrain": {"kind": "flat", "elevation_m": 0},
        "obstacles": [
            {"name": "c1", "x": 60, "y": 80, "radius_m": 4},
            {"name": "c2", "x": 95, "y": 60, "radius_m": 4},
        ],
        "uavs": uavs,
        "formation": {"edges": [[ids[a], ids[b]] for a, b in ring]},
        "safety_clearance_m": 1.0,
        "waypoints": 6,
        "nu_ref_mps": 1.0,
        "seed": 0,
        "pso": {"outer": s, "inner": s},
    }


def short_hop() -> dict[str, Any]:
    """Three UAVs side by side 6 m apart, 4 m up, each hopping 24 m north at 3 m/s over flat
    ground without obstacles (two waypoints): a whole flight, take-off to landing, in about
    twenty seconds of real time."""
    data = small_triangle()
    uavs = []
    for n, old in enumerate(data["uavs"]):  # the triangle's roles and formation weights
        x = 10.0 + 6 * n
        uavs.append({**old, "start": [x, 8.0, 4.0], "target": [x, 32.0, 4.0]})
    data.update(
        name="hop",
        description="Three UAVs hop 24 m north side by side (tests that fly in real time).",
        window={"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 40},
        altitude={"h_min_m": 3, "h_max_m": 12},
        obstacles=[],
        uavs=uavs,
        waypoints=2,
        nu_ref_mps=3.0,
    )
    return data
