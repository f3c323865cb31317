"""A DEM with a valley across it and a two-UAV scenario over it: where a straight leg is higher
above the ground than at its ends (the band's ceiling between waypoints, terrain-frame
missions)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import rasterio

from gpso.scenario import Scenario

#: The DEM's south-west corner (UTM 56S, near the paper's park).
ORIGIN = (334000.0, 6250000.0)


def write_valley_dem(path: Path) -> None:
    """A 600 m × 200 m DEM (UTM 56S, 5 m cells): ground at 60 m falling into a valley 40 m
    deep in the middle, across the whole width."""
    xs = np.arange(120) * 5.0 + 2.5
    h = 60.0 - 40.0 * np.exp(-(((xs - 300.0) / 80.0) ** 2))
    grid = np.tile(h, (40, 1)).astype(np.float32)
    transform = rasterio.transform.from_origin(ORIGIN[0], ORIGIN[1] + 200.0, 5.0, 5.0)
    with rasterio.open(
        path, "w", driver="GTiff", width=120, height=40, count=1, dtype="float32",
        crs="EPSG:32756", transform=transform,
    ) as dst:  # fmt: skip
        dst.write(grid, 1)


def valley_scenario() -> Scenario:
    """Two UAVs from one rim of the valley (``write_valley_dem``) to the other, 30 m above
    the ground at both ends, in a 10-50 m band."""
    ends = {"leader": (30.0, 100.0), "f1": (30.0, 80.0)}
    data: dict[str, Any] = {
        "name": "valley",
        "window": {"x_min_m": 0, "x_max_m": 600, "y_min_m": 0, "y_max_m": 200},
        "terrain": {"kind": "geotiff", "path": "valley.tif", "origin": list(ORIGIN)},
        "altitude": {"h_min_m": 10, "h_max_m": 50},
        "uavs": [
            {
                "id": u,
                "role": "leader" if u == "leader" else "follower",
                "leader": None if u == "leader" else "leader",
                "start": [x, y, 30.0],
                "target": [600.0 - x, y, 30.0],
                "edge_weights": [1.0],
            }
            for u, (x, y) in ends.items()
        ],
        "formation": {"edges": [("leader", "f1")]},
        "waypoints": 6,
        "pso": {
            "outer": {"particles": 12, "iterations": 8},
            "inner": {"particles": 12, "iterations": 8},
        },
    }
    return Scenario.model_validate(data)
