"""Terrain for the autopilots: a scripted ArduCopter (tests/support/vehicles/ap_terrain.py,
written from AP_Terrain) asks for its terrain, the link answers from the DEM the plan was
certified on, and a terrain-frame mission is uploaded only once the vehicle has the terrain of
every waypoint."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Literal

import numpy as np
import pytest

from gpso.planner import plan
from gpso.scenario import Plan
from gpso.terrain import load_height_grid
from gpso.terrain.frame import local_frame
from gpso.vehicle.layout import Mission, MissionSettings, build_missions
from gpso.vehicle.link import MemoryLink, Vehicle
from gpso.vehicle.mission_protocol import Timeouts, upload_mission
from gpso.vehicle.probe import TerrainAsk, probe
from gpso.vehicle.terrain_check import terrain_points
from gpso.vehicle.terrain_data import TerrainSource, offset_latlng
from tests.support.plans import load_plan
from tests.support.valley import valley_scenario, write_valley_dem
from tests.support.vehicles.ap_terrain import BLOCK_SIZE_X, BLOCK_SIZE_Y, VALID
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.udp_fleet import upload_over_lossy_udp

FAST = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3, terrain_s=20.0)
End = Literal["hold", "land", "rtl"]
ENDS: tuple[End, ...] = ("hold", "land", "rtl")


@pytest.fixture(scope="module")
def triangle_plan() -> Plan:
    return load_plan()


@pytest.fixture(scope="module")
def valley(tmp_path_factory: pytest.TempPathFactory) -> tuple[Mission, TerrainSource]:
    """The leader's terrain-frame mission over the valley DEM, and the DEM's terrain."""
    folder = tmp_path_factory.mktemp("valley")
    write_valley_dem(folder / "valley.tif")
    sc = valley_scenario()
    p = plan(sc, base_dir=folder)
    mission = build_missions(p, MissionSettings(altitude_frame="terrain"), folder)[0]
    return mission, TerrainSource(load_height_grid(sc, folder), local_frame(sc, folder))


def _copter(**params: Param) -> ArduCopter:
    return ArduCopter(Vehicle("leader", "scripted", 1), State(params=dict(params)))


def test_the_autopilot_gets_the_dems_terrain_before_a_terrain_frame_mission(
    valley: tuple[Mission, TerrainSource],
) -> None:
    """At 30 m spacing: every grid point the vehicle holds is the DEM's height where the
    vehicle places that point (Location::offset), rounded to the metre; at each waypoint its
    bilinear terrain is the DEM's within the grid's interpolation; the mission verifies."""
    mission, source = valley
    copter = _copter(TERRAIN_SPACING=Param(30.0))
    link = lambda v: MemoryLink(v, copter)  # noqa: E731
    result = upload_mission(copter.vehicle, mission, timeouts=FAST, connect=link, terrain=source)
    assert result.status == "verified", result.message
    assert copter.received.index("TERRAIN_CHECK") < copter.received.index("MISSION_COUNT")
    loaded = [c for c in copter.terrain.cache if c.state >= VALID and c.bitmap]
    assert loaded
    for c in loaded:
        for x in range(0, BLOCK_SIZE_X, 3):
            for y in range(0, BLOCK_SIZE_Y, 3):
                lat, lon = offset_latlng(c.lat, c.lon, x * 30.0, y * 30.0)
                want = source.heights(np.array([lat * 1e-7]), np.array([lon * 1e-7]))[0]
                assert c.height[x, y] == round(want), (x, y)
    for lat, lon in terrain_points(mission):
        flown = copter.terrain.height_amsl(lat, lon)
        dem = source.heights(np.array([lat * 1e-7]), np.array([lon * 1e-7]))[0]
        assert flown is not None and flown == pytest.approx(dem, abs=2.0)
    assert copter.terrain.get_statistics()[0] == 0  # nothing pending


def test_a_vehicle_without_terrain_gets_no_terrain_frame_mission(
    valley: tuple[Mission, TerrainSource],
) -> None:
    mission, source = valley
    copter = _copter(TERRAIN_ENABLE=Param(0.0))
    quick = Timeouts(heartbeat_s=0.5, reply_s=0.05, retries=3, terrain_s=1.0)
    result = upload_mission(
        copter.vehicle,
        mission,
        timeouts=quick,
        connect=lambda v: MemoryLink(v, copter),
        terrain=source,
    )
    assert result.status == "failed"
    n = len(terrain_points(mission))
    assert f"has terrain at 0 of the mission's {n} terrain-frame waypoints" in result.message
    assert "nothing was sent" in result.message
    assert "MISSION_COUNT" not in copter.received


def test_the_probe_serves_the_terrain_and_says_how_much_the_vehicle_has(
    valley: tuple[Mission, TerrainSource],
) -> None:
    """The fleet panel's look at a vehicle before a terrain-frame upload: the terrain loads
    over the probe's link, and the vehicle is ready once it has it at every waypoint."""
    mission, source = valley
    ask = TerrainAsk(source, frozenset(terrain_points(mission)))
    n = len(ask.points)
    copter = _copter(TERRAIN_SPACING=Param(30.0))
    state = probe(copter.vehicle, 2.0, lambda v: MemoryLink(v, copter), ask)
    assert state.ready, state.problems
    assert (
        state.terrain
        == f"terrain at {n} of the mission's {n} terrain-frame waypoints (0 4x4 grids pending)"
    )
    off = _copter(TERRAIN_ENABLE=Param(0.0))
    state = probe(off.vehicle, 0.5, lambda v: MemoryLink(v, off), ask)
    assert not state.ready
    assert any(
        p.startswith("its terrain is still loading from this link: terrain at 0 of")
        for p in state.problems
    )


@pytest.mark.integration  # real UDP vehicles and relays, ~45 s of their terrain pace
def test_terrain_frame_missions_over_lossy_udp_wait_for_each_vehicles_terrain(
    triangle_plan: Plan,
) -> None:
    """Three ArduCopters per mission end, behind 10 % drop / duplicate / reorder relays: each
    link serves its vehicle the plan's terrain (the vehicle's own blocks and its mission's,
    at its own 2 s request pace), and each terrain-frame mission goes, and verifies, once its
    vehicle reports the terrain of every waypoint (TERRAIN_CHECK)."""
    with ThreadPoolExecutor(3) as pool:
        list(pool.map(lambda end: upload_over_lossy_udp(triangle_plan, "terrain", end), ENDS))
