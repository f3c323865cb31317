"""Mission items from a plan, and the files independent readers load."""

from __future__ import annotations

import json
import math
import subprocess
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp
from pymavlink.dialects.v20 import common as mavlink

from gpso.core.types import AltitudeFrame, Autopilot
from gpso.planner import plan
from gpso.safety import leg_commands
from gpso.scenario import Plan, Scenario
from gpso.terrain.frame import local_frame
from gpso.terrain.validation import load_scenario
from gpso.vehicle.files import to_qgc_plan, to_wpl, zip_missions
from gpso.vehicle.layout import POSITIONED, Mission, MissionSettings, build_missions
from gpso.vehicle.release import release_check
from tests.support.plans import PAPER_TRIANGLE, SIX, TRIANGLE, load_plan
from tests.support.scenarios import needs_dem, small_budget
from tests.support.server import GPSO


@pytest.fixture(scope="module")
def triangle_plan() -> Plan:
    return load_plan()


@pytest.fixture(scope="module")
def diamond() -> tuple[Plan, Path]:
    """diamond-s1 planned at a tiny budget over the Christmas Island DEM, and its DEM folder."""
    sc, base = load_scenario("diamond-s1")
    return plan(small_budget(sc, 6, 3), seed=0), base


def test_ardupilot_mission_layout(triangle_plan: Plan) -> None:
    missions = build_missions(triangle_plan)
    assert [m.uav_id for m in missions] == ["leader", "f1", "f2"]
    m, u = missions[0], triangle_plan.uavs[0]
    K = triangle_plan.scenario.waypoints
    cmds = [it.command for it in m.items]
    assert cmds[0] == mavlink.MAV_CMD_NAV_WAYPOINT and m.items[0].current == 1  # home
    assert cmds[1] == mavlink.MAV_CMD_NAV_TAKEOFF
    legs = cmds[2:-1]
    assert legs == [mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_NAV_WAYPOINT] * (K + 1)
    assert cmds[-1] == mavlink.MAV_CMD_NAV_LAND
    assert [it.seq for it in m.items] == list(range(len(m.items)))
    speeds = [it.param2 for it in m.items if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED]
    holds = [it.param1 for it in m.items[2:] if it.command == mavlink.MAV_CMD_NAV_WAYPOINT]
    # The speeds and holds that keep the shared leg times (gpso.safety.timing), all horizontal
    # (flat ground: x, y only) and within the vehicle's limits.
    xyz = np.array([v.waypoints for v in triangle_plan.uavs])
    want, wait = leg_commands(
        xyz, np.array(triangle_plan.segment_times), triangle_plan.scenario.safety.flight
    )
    np.testing.assert_allclose(speeds, want[0])
    np.testing.assert_allclose(holds, np.round(wait[0], 3))
    assert min(speeds) >= 0.2 and max(speeds) <= 15.0
    nav = [it for it in m.items[2:] if it.command == mavlink.MAV_CMD_NAV_WAYPOINT]
    frame = local_frame(triangle_plan.scenario)
    pts = np.array(u.waypoints)
    lat, lon = frame.geodetic(pts[1:, 0], pts[1:, 1])
    np.testing.assert_allclose([it.lat_deg for it in nav], lat, atol=1e-9)
    np.testing.assert_allclose([it.lon_deg for it in nav], lon, atol=1e-9)
    np.testing.assert_allclose([it.alt_m for it in nav], pts[1:, 2], atol=1e-9)  # flat: AGL
    assert all(it.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT for it in nav)
    speed_items = [it for it in m.items if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED]
    assert all(it.frame == mavlink.MAV_FRAME_MISSION for it in speed_items)  # no position
    assert math.isnan(m.items[1].param4) and math.isnan(m.items[-1].param4)  # keep the yaw
    assert m.items[0].alt_m == m.home[2] == u.ground[0]  # home: the ground at the start


def test_px4_has_no_home_item_and_amsl_frame(triangle_plan: Plan) -> None:
    s = MissionSettings(autopilot="px4", altitude_frame="amsl", takeoff=False, end="rtl")
    m = build_missions(triangle_plan, s)[1]
    assert m.items[0].seq == 0 and m.items[0].command == mavlink.MAV_CMD_NAV_WAYPOINT
    assert m.items[-1].command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    positioned = [it for it in m.items if it.command in POSITIONED]
    assert all(it.frame == mavlink.MAV_FRAME_GLOBAL_INT for it in positioned)
    # PX4 refuses DO_CHANGE_SPEED and the return to launch in a global frame
    # (MAV_MISSION_UNSUPPORTED): both go without a position.
    others = [it for it in m.items if it not in positioned]
    assert {it.command for it in others} == {
        mavlink.MAV_CMD_DO_CHANGE_SPEED,
        mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    }
    assert all(it.frame == mavlink.MAV_FRAME_MISSION and it.lat_deg == 0.0 for it in others)


def test_a_leg_too_fast_for_the_vehicle_is_clamped_with_a_warning(triangle_plan: Plan) -> None:
    m = build_missions(triangle_plan, MissionSettings(max_speed_mps=0.5))[0]
    assert m.warnings
    assert m.warnings[0].startswith("leader: segment ") and "above the 0.50 m/s" in m.warnings[0]
    speeds = [it.param2 for it in m.items if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED]
    assert max(speeds) == 0.5


def test_a_uav_that_must_wait_gets_a_hold_and_the_formation_keeps_its_timing() -> None:
    from gpso.safety import TimedPaths, certify
    from gpso.terrain import load_height_grid
    from tests.support.problems import two_uavs

    # UAV b stays on its start for the first leg while a flies 20 m: its mission holds there
    # for the leg's 20 s (at 1 m/s for a), then both fly on together.
    sc = two_uavs()
    pts = np.array(
        [[(0, 0, 20), (20, 0, 20), (20, 0, 20)], [(0, 10, 20), (0, 10, 20), (20, 10, 20)]],
        dtype=float,
    )
    from gpso.planner.speeds import segment_lengths, speed_profiles

    times, _ = speed_profiles(segment_lengths(pts, np.zeros((2, 3))), 1.0)
    xyz = pts.copy()
    speeds, holds = leg_commands(xyz, times, sc.safety.flight)
    assert holds[1, 0] == pytest.approx(20.0) and speeds[1, 0] == 0.2
    cert = certify(sc, TimedPaths(["a", "b"], pts, np.zeros((2, 3)), times), load_height_grid(sc))
    assert cert.flown.arrival_spread_s[0] < 2.5  # both pass waypoint 1 within a radius


def _wpl_items(m: Mission, tmp_path: Path) -> mavwp.MAVWPLoader:
    path = tmp_path / f"{m.uav_id}.waypoints"
    path.write_text(to_wpl(m))
    loader = mavwp.MAVWPLoader()
    home_line = (
        m.autopilot != "ardupilot"
    )  # PX4's missions get one in front (ArduPilot's is item 0)
    assert loader.load(str(path)) == len(m.items) + home_line
    return loader


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
@pytest.mark.parametrize("altitude_frame", ["relative", "amsl", "terrain"])
def test_wpl_loads_in_pymavlink_in_every_frame(
    triangle_plan: Plan, tmp_path: Path, autopilot: Autopilot, altitude_frame: AltitudeFrame
) -> None:
    """pymavlink's own loader reads every item as written, with the plain frames a WPL file
    carries (3 relative, 0 AMSL, 10 terrain; 2 for commands without a position), after the home
    line every WPL file starts with (ArduPilot's item 0; for PX4 the start's ground, its items
    from 1). PX4 with the terrain frame is refused: PX4 has none."""
    if autopilot == "px4" and altitude_frame == "terrain":
        with pytest.raises(ValueError, match="PX4 has no terrain altitude frame"):
            MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame)
        return
    settings = MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame)
    plain = {"relative": 3, "amsl": 0, "terrain": 10}[altitude_frame]
    for m in build_missions(triangle_plan, settings):
        loader = _wpl_items(m, tmp_path)
        first = 0 if autopilot == "ardupilot" else 1
        home = loader.wp(0)
        assert (home.frame, home.command) == (
            mavlink.MAV_FRAME_GLOBAL,
            mavlink.MAV_CMD_NAV_WAYPOINT,
        )
        assert (home.x, home.y, home.z) == pytest.approx(m.home, abs=1e-6)
        for n, it in enumerate(m.items):
            w = loader.wp(n + first)
            assert (w.seq, w.command) == (it.seq + first, it.command)
            if it.command in POSITIONED and not (autopilot == "ardupilot" and n == 0):
                assert w.frame == plain
            elif it.command not in POSITIONED:
                assert w.frame == mavlink.MAV_FRAME_MISSION
            assert w.x == pytest.approx(it.lat_deg, abs=1e-8)
            assert w.y == pytest.approx(it.lon_deg, abs=1e-8)
            assert w.z == pytest.approx(it.alt_m, abs=1e-6)
            assert w.param2 == pytest.approx(it.param2, abs=1e-8)


@needs_dem
@pytest.mark.parametrize("altitude_frame", ["relative", "amsl", "terrain"])
def test_a_wpl_file_reads_back_the_altitudes_the_plan_means(
    diamond: tuple[Plan, Path], tmp_path: Path, altitude_frame: AltitudeFrame
) -> None:
    """Over the diamond's rising terrain, each waypoint loaded by pymavlink from the exported
    WPL file, read in its frame (relative: above the home in item 0), is ground + AGL."""
    p, base = diamond
    settings = MissionSettings(altitude_frame=altitude_frame)
    for m, u in zip(build_missions(p, settings, base_dir=base), p.uavs, strict=True):
        loader = _wpl_items(m, tmp_path)
        home = loader.wp(0)
        assert home.frame == mavlink.MAV_FRAME_GLOBAL and home.z == pytest.approx(u.ground[0])
        nav = [
            loader.wp(n)
            for n in range(1, loader.count())
            if loader.wp(n).command == mavlink.MAV_CMD_NAV_WAYPOINT
        ]
        grounds = np.asarray(u.ground[1:])
        wanted = grounds + np.asarray(u.waypoints)[1:, 2]
        base_alt = {"relative": home.z, "amsl": 0.0, "terrain": grounds}[altitude_frame]
        np.testing.assert_allclose(np.array([w.z for w in nav]) + base_alt, wanted, atol=1e-4)


def test_qgc_plan_has_the_documented_fields(triangle_plan: Plan) -> None:
    m = build_missions(triangle_plan)[0]
    doc = json.loads(json.dumps(to_qgc_plan(m)))
    assert (doc["fileType"], doc["version"]) == ("Plan", 1)
    mission = doc["mission"]
    assert mission["version"] == 2
    assert mission["firmwareType"] == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert mission["plannedHomePosition"] == pytest.approx(list(m.home))
    assert len(mission["items"]) == len(m.items) - 1  # home travels as plannedHomePosition
    for n, item in enumerate(mission["items"], start=1):
        assert item["type"] == "SimpleItem" and item["doJumpId"] == n
        assert len(item["params"]) == 7 and isinstance(item["autoContinue"], bool)
        assert {"command", "frame"} <= set(item)
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2


def test_zip_and_cli_export(triangle_plan: Plan, tmp_path: Path) -> None:
    import io
    import zipfile

    names = zipfile.ZipFile(io.BytesIO(zip_missions(build_missions(triangle_plan)))).namelist()
    assert sorted(names) == sorted(
        [f"{u}.{e}" for u in ("leader", "f1", "f2") for e in ("plan", "waypoints")]
    )
    plan_file = tmp_path / "p.json"
    plan_file.write_text(triangle_plan.model_dump_json())
    r = subprocess.run(
        [GPSO, "export", str(plan_file), "--format", "wpl", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "f1.waypoints",
        "f2.waypoints",
        "leader.waypoints",
    ]


def test_export_refuses_a_plan_that_is_not_field_safe(tmp_path: Path) -> None:
    paper = load_plan(PAPER_TRIANGLE)
    plan_file = tmp_path / "paper.json"
    plan_file.write_text(paper.model_dump_json())
    out = tmp_path / "out"
    args = [GPSO, "export", str(plan_file), "--format", "wpl", "--out", str(out)]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 2
    assert "planned in paper mode" in r.stderr and not out.exists()
    r = subprocess.run([*args, "--accept-risk"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "risk accepted" in r.stderr and len(list(out.iterdir())) == 3


def test_scenario_in_pixel_units_has_no_geographic_frame() -> None:
    from gpso.terrain.validation import load_scenario

    try:
        sc, base = load_scenario("spso-christmas")
    except ValueError:
        pytest.skip("the Christmas Island DEM is absent")
    with pytest.raises(ValueError, match="pixel units"):
        local_frame(sc, base)
    assert isinstance(sc, Scenario)


def test_docs_examples_are_what_export_writes_today() -> None:
    """Golden files: the park-triangle missions under docs/examples/ are reproducible."""
    from tests.support.scenarios import REPO

    folder = REPO / "docs/examples/park-triangle"
    park = Plan.model_validate_json((folder / "plan.json").read_text())
    for m in build_missions(park):
        assert (folder / f"{m.uav_id}.waypoints").read_text() == to_wpl(m)
        assert json.loads((folder / f"{m.uav_id}.plan").read_text()) == json.loads(
            json.dumps(to_qgc_plan(m))
        )


def _qgc_altitude_amsl(item: dict[str, object], home_amsl: float, ground: float) -> float:
    """The AMSL altitude QGroundControl reads from a .plan item, by its documented fields
    (docs.qgroundcontrol.com, Plan File Format): AltitudeMode 1 relative to the planned home,
    2 AMSL, 4 terrain frame (above the ground), each with its own frame."""
    mode, frame, alt = item["AltitudeMode"], item["frame"], item["Altitude"]
    assert isinstance(alt, float) and item["AMSLAltAboveTerrain"] is None
    params = item["params"]
    assert isinstance(params, list) and params[6] == alt
    if mode == 1:
        assert frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
        return home_amsl + alt
    if mode == 2:
        assert frame == mavlink.MAV_FRAME_GLOBAL
        return alt
    assert mode == 4 and frame == mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT
    return ground + alt


@needs_dem
@pytest.mark.parametrize("altitude_frame", ["relative", "amsl", "terrain"])
def test_a_plan_file_reads_back_the_altitudes_the_plan_means(
    diamond: tuple[Plan, Path], altitude_frame: AltitudeFrame
) -> None:
    """Over the diamond's rising terrain, QGroundControl's reading of each exported .plan item
    gives the waypoint's true altitude: ground + AGL."""
    p, base = diamond
    settings = MissionSettings(altitude_frame=altitude_frame)
    for m, u in zip(build_missions(p, settings, base_dir=base), p.uavs, strict=True):
        doc = json.loads(json.dumps(to_qgc_plan(m, settings)))
        home = doc["mission"]["plannedHomePosition"]
        assert home[2] == pytest.approx(u.ground[0])  # the ground at the start
        positioned = [it for it in doc["mission"]["items"] if "AltitudeMode" in it]
        others = [it for it in doc["mission"]["items"] if "AltitudeMode" not in it]
        assert all(it["frame"] == mavlink.MAV_FRAME_MISSION for it in others)
        # take-off at the start, then each waypoint, then the landing at the target
        wanted = (
            [u.ground[0] + u.waypoints[0][2]]
            + [g + w[2] for g, w in zip(u.ground[1:], u.waypoints[1:], strict=True)]
            + [u.ground[-1] + u.waypoints[-1][2]]
        )
        grounds = [u.ground[0], *u.ground[1:], u.ground[-1]]
        read = [
            _qgc_altitude_amsl(it, home[2], g) for it, g in zip(positioned, grounds, strict=True)
        ]
        np.testing.assert_allclose(read, wanted, atol=0.01)


def test_the_committed_plans_are_judged_by_todays_certificate() -> None:
    """tests/support/plans: the field plans still pass today's release rule with the missions
    as laid out now; the paper-mode one is still refused for being paper mode."""
    for path in (TRIANGLE, SIX):
        plan = load_plan(path)
        assert release_check(plan, build_missions(plan)) == [], path.name
    paper = load_plan(PAPER_TRIANGLE)
    refusals = release_check(paper, build_missions(paper))
    assert any("planned in paper mode" in r.message for r in refusals)


def test_a_timed_start_waits_on_the_start_until_the_utc_second(triangle_plan: Plan) -> None:
    # 13:05:09 UTC: after the take-off, a waypoint on the start itself, then NAV_DELAY with
    # param1 −1 (not a relative delay) and the hour, minute and second in params 2–4; the legs
    # follow unchanged, and the delay is not taken for a leg's end by the release rule.
    at = datetime(2026, 12, 25, 13, 5, 9, tzinfo=UTC)
    plain = build_missions(triangle_plan)[0]
    timed = build_missions(triangle_plan, MissionSettings(start_at=at))[0]
    first = plain.items[1]
    onto, wait = timed.items[2], timed.items[3]
    assert (onto.command, onto.lat_deg, onto.lon_deg, onto.alt_m, onto.param1) == (
        mavlink.MAV_CMD_NAV_WAYPOINT,
        first.lat_deg,
        first.lon_deg,
        first.alt_m,
        0.0,
    )
    assert wait.command == mavlink.MAV_CMD_NAV_DELAY and wait.frame == mavlink.MAV_FRAME_MISSION
    assert (wait.param1, wait.param2, wait.param3, wait.param4) == (-1.0, 13.0, 5.0, 9.0)
    assert [it.command for it in timed.items[4:]] == [it.command for it in plain.items[2:]]
    assert (
        release_check(triangle_plan, build_missions(triangle_plan, MissionSettings(start_at=at)))
        == []
    )
    # The same instant given in another zone is the same UTC second.
    east = at.astimezone(timezone(timedelta(hours=8)))
    assert build_missions(triangle_plan, MissionSettings(start_at=east))[0].items[3] == wait
    with pytest.raises(ValueError, match="time zone"):
        MissionSettings(start_at=datetime(2026, 12, 25, 13, 5, 9))
    with pytest.raises(ValueError, match="whole seconds"):
        MissionSettings(start_at=at.replace(microsecond=500_000))
    # PX4 (no timed wait in a mission): its mission begins on its start, with no take-off
    px4 = build_missions(triangle_plan, MissionSettings(start_at=at, autopilot="px4"))[0]
    assert px4.items[0].command == mavlink.MAV_CMD_NAV_WAYPOINT
    assert (px4.items[0].lat_deg, px4.items[0].lon_deg) == (first.lat_deg, first.lon_deg)
    assert mavlink.MAV_CMD_NAV_DELAY not in {it.command for it in px4.items}
