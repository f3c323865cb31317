"""Small hand-checkable problems for the kernel tests."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from gpso.catalog import load_scenario
from gpso.planner.problem import Problem, build_problem
from gpso.scenario import SafetyMode, Scenario
from gpso.terrain import HeightGrid, load_height_grid


def two_uavs(**overrides: Any) -> Scenario:
    """Two UAVs flying east 10 m apart, K = 1, one edge (a, b), d_s = 1, r_n = 0.5."""
    data: dict[str, Any] = {
        "window": {"x_min_m": -50, "x_max_m": 50, "y_min_m": -50, "y_max_m": 50},
        "uavs": [
            {"id": "a", "role": "leader", "start": [0, 0, 20], "target": [20, 0, 20],
             "edge_weights": [2.0]},
            {"id": "b", "role": "follower", "leader": "a", "start": [0, 10, 20],
             "target": [20, 10, 20], "edge_weights": [1.0]},
        ],
        "formation": {"edges": [["a", "b"]]},
        "waypoints": 1,
    }  # fmt: skip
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
