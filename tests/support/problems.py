"""Small hand-checkable problems for the planner's tests: two UAVs flying east, a two-layer
hierarchy, a bundled scenario in a safety mode, paths from point lists."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gpso.planner.problem import Problem, build_problem
from gpso.scenario import SafetyMode, Scenario
from gpso.terrain import HeightGrid, load_height_grid
from gpso.terrain.validation import load_scenario


def two_uavs(**overrides: Any) -> Scenario:
    """Two UAVs flying east 10 m apart, K = 1, one edge (a, b), d_s = 1, r_n = 0.5.

    ``b_start=(x, y, z)`` moves the follower's start (its target stays at (20, 10, 20)); the
    other ``overrides`` replace scenario fields."""
    b_start = overrides.pop("b_start", (0, 10, 20))
    data: dict[str, Any] = {
        "window": {"x_min_m": -50, "x_max_m": 50, "y_min_m": -50, "y_max_m": 50},
        "uavs": [
            {
                "id": "a",
                "role": "leader",
                "start": [0, 0, 20],
                "target": [20, 0, 20],
                "edge_weights": [2.0],
            },
            {
                "id": "b",
                "role": "follower",
                "leader": "a",
                "start": list(b_start),
                "target": [20, 10, 20],
                "edge_weights": [1.0],
            },
        ],
        "formation": {"edges": [["a", "b"]]},
        "waypoints": 1,
    }
    data.update(overrides)
    return Scenario.model_validate(data)


def problem(scenario: Scenario, grid: HeightGrid | None = None) -> Problem:
    return build_problem(scenario, grid or load_height_grid(scenario))


def problem_in(name: str, mode: SafetyMode) -> Problem:
    """The bundled scenario ``name`` in safety ``mode``, on its own terrain."""
    sc, base = load_scenario(name)
    sc = sc.in_safety_mode(mode)
    return problem(sc, load_height_grid(sc, base))


def paths(*uavs: Sequence[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """pts (S, K+2, 3) from per-UAV point lists, on flat ground at 0 m."""
    pts = np.array(uavs, dtype=np.float64)
    return pts, np.zeros(pts.shape[:2])


def two_layer() -> Scenario:
    """A leader, two followers, one of which (f1) leads two more (g1, g2)."""
    edges = [("L", "f1"), ("L", "f2"), ("f1", "g1"), ("f1", "g2"), ("g1", "g2")]
    uav = {
        "L": ("leader", None, (50, 20, 20), [1, 1, 0, 0, 0]),
        "f1": ("follower", "L", (40, 10, 20), [1, 0, 1, 1, 0]),
        "f2": ("follower", "L", (60, 10, 20), [0, 1, 0, 0, 0]),
        "g1": ("follower", "f1", (35, 0, 20), [0, 0, 1, 0, 0.01]),
        "g2": ("follower", "f1", (45, 0, 20), [0, 0, 0, 1, 0.01]),
    }
    return Scenario.model_validate(
        {
            "window": {"x_min_m": 0, "x_max_m": 100, "y_min_m": 0, "y_max_m": 120},
            "obstacles": [{"name": "o", "x": 50, "y": 60, "radius_m": 5}],
            "uavs": [
                {
                    "id": k,
                    "role": role,
                    "leader": lead,
                    "start": list(start),
                    "target": [start[0], start[1] + 90, 20],
                    "edge_weights": w,
                }
                for k, (role, lead, start, w) in uav.items()
            ],
            "formation": {"edges": [list(e) for e in edges]},
            "waypoints": 4,
        }
    )
