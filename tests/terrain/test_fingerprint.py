"""A plan knows what it was planned for: its fingerprint, the differences named in the
operator's words, and a replaced DEM file noticed."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import rasterio

from gpso.planner import plan
from gpso.scenario import Scenario
from gpso.terrain.fingerprint import (
    current_fingerprint,
    plan_differences,
    scenario_differences,
    scenario_digest,
)
from tests.support.plans import load_plan
from tests.support.valley import valley_scenario, write_valley_dem


def _edited(sc: Scenario, **changes: object) -> Scenario:
    return Scenario.model_validate({**sc.model_dump(), **changes})


def test_a_plan_carries_the_fingerprint_of_its_scenario_and_terrain(tmp_path: Path) -> None:
    """Planned now, a scenario's fingerprint is the plan's; the optimiser's settings and the
    name are not part of it, the world is."""
    write_valley_dem(tmp_path / "valley.tif")
    sc = valley_scenario()
    p = plan(sc, base_dir=tmp_path)
    assert p.fingerprint == current_fingerprint(sc, tmp_path)
    assert plan_differences(p, sc, tmp_path) == []
    tuned = _edited(sc, name="renamed", seed=7, pso={"outer": {"particles": 12}})
    assert scenario_digest(tuned) == p.fingerprint.scenario
    lower = _edited(sc, altitude={"h_min_m": 12.0, "h_max_m": 50.0})
    assert scenario_digest(lower) != p.fingerprint.scenario


def test_the_differences_are_named_as_the_operator_sees_them() -> None:
    """An obstacle dragged 30 m east, one added, a UAV's start moved 3-4-0, the floor raised."""
    planned = load_plan().scenario
    data = planned.model_dump()
    first = data["obstacles"][0]
    first["x"] += 30.0
    data["obstacles"].append({"name": "new", "x": 50.0, "y": 30.0, "radius_m": 3.0})
    data["uavs"][1]["start"] = [
        data["uavs"][1]["start"][0] + 3.0,
        data["uavs"][1]["start"][1] + 4.0,
        data["uavs"][1]["start"][2],
    ]
    data["altitude"]["h_min_m"] += 1.0
    now = Scenario.model_validate(data)
    uav = data["uavs"][1]["id"]
    floor = planned.altitude.h_min_m
    assert scenario_differences(planned, now) == [
        f"the altitude band changed (the floor {floor:g} → {floor + 1:g})",
        "obstacle new added",
        f"obstacle {first['name']}: moved 30.0 m",
        f"UAV {uav}: start moved 5.0 m",
    ]


def test_a_replaced_dem_file_makes_the_plan_out_of_date(tmp_path: Path) -> None:
    """Same file name, other heights (a re-exported DEM copied over the old one): the plan's
    terrain no longer reads as it did; a DEM that is gone is named too."""
    write_valley_dem(tmp_path / "valley.tif")
    sc = valley_scenario()
    p = plan(sc, base_dir=tmp_path)
    shutil.copy(tmp_path / "valley.tif", tmp_path / "copy.tif")
    with rasterio.open(tmp_path / "copy.tif", "r+") as ds:
        ds.write(ds.read(1) + np.float32(3.0), 1)
    (tmp_path / "copy.tif").replace(tmp_path / "valley.tif")
    assert plan_differences(p, None, tmp_path) == [
        "the terrain's heights are not those it was planned on (the DEM file was replaced)"
    ]
    (tmp_path / "valley.tif").unlink()
    (gone,) = plan_differences(p, None, tmp_path)
    assert gone.startswith("the terrain it was planned on cannot be read now: ")


def test_a_plan_without_a_fingerprint_cannot_have_its_terrain_checked() -> None:
    old = load_plan().model_copy(update={"fingerprint": None})
    (why,) = plan_differences(old)
    assert "before plans recorded the terrain" in why
