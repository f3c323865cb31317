"""Mission files and the fleet upload through the API, to MAVSDK vehicles on loopback."""

from __future__ import annotations

import io
import re
import zipfile
from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from gpso.planner import plan
from gpso.vehicle.link import CONNECTION_PATTERN, Vehicle
from gpso.vehicle.release import terrain_asks
from tests.support.api import api_client, finished_job, wait_for
from tests.support.plans import PAPER_TRIANGLE, load_plan
from tests.support.scenarios import small_triangle
from tests.support.valley import valley_scenario, write_valley_dem
from tests.support.vehicles.ardupilot import ArduCopter
from tests.support.vehicles.autopilot import Param, State
from tests.support.vehicles.links import UdpVehicle
from tests.support.vehicles.mavsdk_peer import Peer, free_udp_port
from tests.support.waiting import wait_until


def test_mission_files(client: TestClient) -> None:
    job_id = finished_job(client, load_plan())
    z = zipfile.ZipFile(io.BytesIO(client.get(f"/api/jobs/{job_id}/mission").content))
    assert sorted(z.namelist()) == sorted(
        f"{u}.{e}" for u in ("leader", "f1", "f2") for e in ("plan", "waypoints")
    )
    wpl = client.get(f"/api/jobs/{job_id}/mission", params={"format": "wpl", "uav": "f1"})
    assert wpl.text.startswith("QGC WPL 110\n")
    plan = client.get(f"/api/jobs/{job_id}/mission", params={"format": "plan", "uav": "leader"})
    assert plan.json()["fileType"] == "Plan"
    r = client.get(f"/api/jobs/{job_id}/mission", params={"format": "wpl"})
    assert r.status_code == 422 and "give uav=" in r.json()["message"]


def _wait_upload(client: TestClient, upload_id: str) -> dict[str, Any]:
    def done() -> dict[str, Any] | None:
        state: dict[str, Any] = client.get(f"/api/uploads/{upload_id}").json()
        return state if state["done"] else None

    return wait_until(done, 30, f"upload {upload_id} finishing", every=0.1)


@pytest.mark.integration
def test_fleet_upload_three_successes_then_one_drone_down(client: TestClient) -> None:
    """Three scripted ArduCopters on UDP (tests/support/vehicles): all verified, each laid out
    for the autopilot its heartbeat names; with one gone, the other two still go and the silent
    one ends "failed: no heartbeat" (nothing reached it)."""
    job_id = finished_job(client, load_plan())
    copters = [
        UdpVehicle(ArduCopter(Vehicle(f"v{n}", "udp", n)), free_udp_port()) for n in (1, 2, 3)
    ]
    try:
        vehicles = [
            {
                "uav_id": u,
                "connection": f"udpout:127.0.0.1:{c.sock.getsockname()[1]}",
                "system_id": n,
            }
            for n, (u, c) in enumerate(zip(("leader", "f1", "f2"), copters, strict=True), 1)
        ]
        r = client.post(
            f"/api/jobs/{job_id}/fleet-upload",
            json={"vehicles": vehicles, "heartbeat_timeout_s": 3},
        )
        assert r.status_code == 202, r.text
        state = _wait_upload(client, r.json()["id"])
        assert [d["status"] for d in state["drones"]] == ["verified"] * 3
        assert all(d["sent"] == d["total"] == 25 for d in state["drones"])
        copters[2].stop()
        vehicles[2]["connection"] = f"udpout:127.0.0.1:{free_udp_port()}"
        state = _wait_upload(
            client,
            client.post(
                f"/api/jobs/{job_id}/fleet-upload",
                json={"vehicles": vehicles, "heartbeat_timeout_s": 2},
            ).json()["id"],
        )
        statuses = [d["status"] for d in state["drones"]]
        assert statuses == ["verified", "verified", "failed"]
        assert "no heartbeat" in state["drones"][2]["message"]
        # armed: refused (409) unless overridden twice
        copters[0].autopilot.state.armed = True
        two = {"vehicles": vehicles[:2], "heartbeat_timeout_s": 2}
        r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=two)
        assert r.status_code == 422  # f2 has no vehicle: the fleet does not fit the plan
        r = client.post(f"/api/jobs/{job_id}/fleet-upload", json={**two, "vehicles": vehicles})
        assert r.status_code == 409 and "leader armed" in r.json()["message"]
        assert r.json()["errors"] == [{"loc": "vehicles.leader", "message": "armed"}]
        r = client.post(
            f"/api/jobs/{job_id}/fleet-upload",
            json={"vehicles": vehicles, "heartbeat_timeout_s": 2, "armed_override": 2},
        )
        assert r.status_code == 202
        wrong = {"vehicles": vehicles, "heartbeat_timeout_s": 2, "autopilot": "px4"}
        r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=wrong)
        assert r.status_code == 422
        assert (
            "leader: the autopilot was given as px4, but its heartbeat says ardupilot"
            in (r.json()["message"])
        )
    finally:
        for c in copters[:2]:
            c.stop()


def test_fleet_upload_refusals(client: TestClient) -> None:
    job_id = finished_job(client, load_plan())
    bad = {"vehicles": [{"uav_id": "leader", "connection": "file:/etc/passwd", "system_id": 1}]}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=bad)
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "vehicles[0].connection"
    one = {"vehicles": [{"uav_id": "leader", "connection": "udpout:127.0.0.1:9", "system_id": 1}]}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=one)
    assert r.status_code == 422 and "no vehicle given for UAV(s) f1, f2" in r.json()["message"]
    assert client.get("/api/uploads/nope").status_code == 404


def test_an_upload_for_an_earlier_scenario_is_refused_naming_the_difference(
    client: TestClient,
) -> None:
    """The client's upload carries its working scenario: an obstacle dragged since the plan is
    a 409 naming it, before any vehicle is looked at; the operator's override sends it with the
    difference as a warning. The same scenario (renamed, another seed) goes."""
    p = load_plan()
    job_id = finished_job(client, p)
    vehicles = [
        {"uav_id": u.id, "connection": f"udpout:127.0.0.1:{free_udp_port()}", "system_id": n}
        for n, u in enumerate(p.uavs, 1)
    ]
    moved = p.scenario.model_dump(mode="json")
    moved["obstacles"][1]["y"] += 20.0
    body = {"vehicles": vehicles, "heartbeat_timeout_s": 0.5, "scenario": moved}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=body)
    assert r.status_code == 409, r.text
    assert r.json()["errors"] == [{"loc": "scenario", "message": "obstacle c2: moved 20.0 m"}]
    assert "accept_outdated overrides" in r.json()["message"]
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json={**body, "accept_outdated": True})
    assert r.status_code == 202, r.text
    state = _wait_upload(client, r.json()["id"])
    assert "out of date, sent anyway: obstacle c2: moved 20.0 m" in state["warnings"]
    same = {**p.scenario.model_dump(mode="json"), "name": "renamed", "seed": 9}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json={**body, "scenario": same})
    assert r.status_code == 202, r.text
    assert _wait_upload(client, r.json()["id"])["warnings"] == []


@pytest.mark.parametrize(
    ("connection", "problem"),
    [
        ("udpout:127.0.0.1:14550", None),
        ("tcp:drone-2.local:5760", None),
        ("/dev/ttyUSB0", None),
        ("/dev/ttyUSB0:57600", None),
        ("udpout:127.0.0.1:70000", "port 70000 is outside 1..65535"),
        ("udp:10.0.0.2:0", "port 0 is outside 1..65535"),
        ("/dev/ttyUSB0:1234", "baud rate 1234 is not one of 9600, 19200"),
        ("udpout:127.0.0.1:14550@1", "expected udpin:/udpout:/tcp:HOST:PORT"),
        ("file:/etc/passwd", "expected udpin:/udpout:/tcp:HOST:PORT"),
    ],
)
def test_one_connection_rule_for_the_api_the_cli_and_the_client(
    client: TestClient, connection: str, problem: str | None
) -> None:
    """The API refuses what ``gpso.vehicle.link.connection_problem`` refuses, with its words, and
    publishes the same rule as the JSON Schema pattern the web client checks as it is typed."""
    spec = client.get("/openapi.json").json()["components"]["schemas"]["VehicleSpec"]
    pattern = spec["properties"]["connection"]["pattern"]
    assert pattern == CONNECTION_PATTERN
    assert (re.match(pattern, connection) is None) == (problem is not None)
    if problem is None:  # accepted (nothing is opened here: all traffic stays on loopback)
        assert Vehicle.parse(f"leader={connection}@1").connection == connection
        return
    one = {"uav_id": "leader", "connection": connection, "system_id": 1}
    r = client.post("/api/vehicles/probe", json={"vehicles": [one], "listen_s": 0.1})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "vehicles[0].connection"
    assert problem in r.json()["errors"][0]["message"]
    with pytest.raises(ValueError, match=re.escape(problem)):  # gpso upload --vehicle
        Vehicle.parse(f"leader={connection}@1")


@pytest.mark.integration
def test_a_plan_not_certified_field_safe_is_refused_unless_the_risk_is_accepted(
    client: TestClient, tmp_path: Path
) -> None:
    paper = {"id": finished_job(client, load_plan(PAPER_TRIANGLE))}
    r = client.get(f"/api/jobs/{paper['id']}/mission")
    assert r.status_code == 409
    body = r.json()
    assert "planned in paper mode" in body["message"] and "accept_risk" in body["message"]
    assert any(e["loc"] == "certificate.certificate" for e in body["errors"])
    ok = client.get(f"/api/jobs/{paper['id']}/mission", params={"accept_risk": "true"})
    assert ok.status_code == 200 and ok.headers["content-type"] == "application/zip"
    # The fleet upload follows the same rule, and says what was accepted.
    peers = [Peer(n, tmp_path / f"v{n}.jsonl") for n in (1, 2, 3)]
    try:
        vehicles = [
            {"uav_id": u, "connection": f"udpout:127.0.0.1:{p.port}", "system_id": p.sysid}
            for u, p in zip(("leader", "f1", "f2"), peers, strict=True)
        ]
        url = f"/api/jobs/{paper['id']}/fleet-upload"
        # MAVSDK's autopilot is neither ArduPilot nor PX4: the layout is named
        r = client.post(
            url, json={"vehicles": vehicles, "heartbeat_timeout_s": 3, "autopilot": "ardupilot"}
        )
        assert r.status_code == 409 and "paper mode" in r.json()["message"]
        assert not any(p.received() for p in peers)
        r = client.post(
            url,
            json={
                "vehicles": vehicles,
                "heartbeat_timeout_s": 3,
                "autopilot": "ardupilot",
                "accept_risk": True,
            },
        )
        assert r.status_code == 202, r.text
        warnings = r.json()["warnings"]
        assert warnings and all(w.startswith("risk accepted") for w in warnings)
        # MAVSDK has none of ArduCopter's parameters: that too is a risk the operator took
        assert any("did not give its flight parameters" in w for w in warnings)
        state = _wait_upload(client, r.json()["id"])
        assert [d["status"] for d in state["drones"]] == ["verified"] * 3
    finally:
        for p in peers:
            p.stop()


def test_a_failing_margin_is_named_with_its_place(planner_client: TestClient) -> None:
    # A cylinder across the triangle's course and a budget too small to get round it.
    blocked = small_triangle(
        particles=4, iterations=1, obstacles=[{"name": "wall", "x": 50, "y": 50, "radius_m": 14}]
    )
    job = planner_client.post("/api/jobs", json={"scenario": blocked, "seed": 3}).json()
    assert wait_for(planner_client, job["id"])["status"] == "done"
    plan = planner_client.get(f"/api/jobs/{job['id']}/plan").json()
    assert plan["feasible"] is False and plan["certificate"]["field_safe"] is False
    failing = [c for c in plan["certificate"]["checks"] if not c["passed"]]
    assert failing and failing[0]["where"]["segment"] >= 0
    r = planner_client.get(f"/api/jobs/{job['id']}/mission")
    assert r.status_code == 409
    message = r.json()["message"]
    assert "FAILS" in message and " leg " in message and "t = " in message
    assert {e["loc"] for e in r.json()["errors"]} >= {f"certificate.{failing[0]['constraint']}"}


def test_a_plan_job_is_current_for_the_scenario_it_was_asked_for(
    planner_client: TestClient,
) -> None:
    """What the client compares on every edit: a job's plan carries the fingerprint that the
    validation of the very scenario it was submitted with returns (though the job ran with a
    budget preset, which the plan's scenario then holds), and the differences route finds
    none; one obstacle moved, it names it."""
    sc = small_triangle(particles=4, iterations=2)
    body: dict[str, Any] = {"scenario": sc, "preset": "quick"}
    job = planner_client.post("/api/jobs", json=body).json()
    assert wait_for(planner_client, job["id"])["status"] == "done"
    plan = planner_client.get(f"/api/jobs/{job['id']}/plan").json()
    report = planner_client.post("/api/scenarios/validate", json=sc).json()
    assert report["fingerprint"] == plan["fingerprint"]
    url = f"/api/jobs/{job['id']}/differences"
    assert planner_client.post(url, json={"scenario": sc}).json() == {
        "current": True,
        "differences": [],
    }
    sc["obstacles"][0]["x"] += 5.0
    assert planner_client.post(url, json={"scenario": sc}).json() == {
        "current": False,
        "differences": ["obstacle c1: moved 5.0 m"],
    }


def test_altitude_profiles_follow_the_paths_over_the_terrain(client: TestClient) -> None:
    job_id = finished_job(client, load_plan())
    plan = client.get(f"/api/jobs/{job_id}/plan").json()
    profiles = client.get(f"/api/jobs/{job_id}/profile").json()
    assert [p["uav_id"] for p in profiles] == ["leader", "f1", "f2"]
    band = plan["scenario"]["altitude"]
    for p, u in zip(profiles, plan["uavs"], strict=True):
        d = p["distance_m"]
        assert d[0] == 0.0 and all(b >= a for a, b in pairwise(d))
        assert len(p["waypoints_m"]) == len(u["waypoints"]) and p["waypoints_m"][-1] == d[-1]
        # Flat ground at 0 m: the band is [h_min, h_max] and the path at the waypoints' heights.
        assert set(p["ground_m"]) == {0.0}
        assert set(p["band_low_m"]) == {band["h_min_m"]} and set(p["band_high_m"]) == {
            band["h_max_m"]
        }
        assert (
            p["altitude_m"][0] == u["waypoints"][0][2]
            and p["altitude_m"][-1] == u["waypoints"][-1][2]
        )
    assert client.get("/api/jobs/nope/profile").status_code == 404


def test_an_upload_interrupted_by_a_restart_is_still_listed(settings: Settings) -> None:
    """The server stops while a vehicle has not answered yet: after the restart the upload is
    still there, done, with that drone ``interrupted`` (what it holds is unknown)."""
    silent = {
        "vehicles": [
            {"uav_id": u, "connection": f"udpout:127.0.0.1:{free_udp_port()}", "system_id": n}
            for n, u in enumerate(("leader", "f1", "f2"), 1)
        ],
        # Long enough to be running when the server stops (at once), short enough that the
        # test's process does not wait long for the upload's threads at its exit.
        "heartbeat_timeout_s": 3,
    }
    with api_client(settings, run_jobs=False) as client:
        job_id = finished_job(client, load_plan())
        r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=silent)
        assert r.status_code == 202, r.text
        upload_id = r.json()["id"]
        assert client.get(f"/api/uploads/{upload_id}").json()["done"] is False
    with api_client(settings, run_jobs=False) as client:
        state = client.get(f"/api/uploads/{upload_id}").json()
    assert state["done"] is True and state["job_id"] == job_id
    assert [d["status"] for d in state["drones"]] == ["interrupted"] * 3
    assert "what the vehicle holds is unknown" in state["drones"][0]["message"]


def test_the_fleet_is_probed_before_an_upload(client: TestClient) -> None:
    """``POST /api/vehicles/probe`` over real UDP to the scripted ArduCopter
    (tests/support/vehicles/ardupilot.py): the ready vehicle and the one that does not answer."""
    port = free_udp_port()
    copter = UdpVehicle(ArduCopter(Vehicle("v1", "udp", 1)), port)
    try:
        body = {
            "vehicles": [
                {"uav_id": "leader", "connection": f"udpout:127.0.0.1:{port}", "system_id": 1},
                {
                    "uav_id": "f1",
                    "connection": f"udpout:127.0.0.1:{free_udp_port()}",
                    "system_id": 2,
                },
            ],
            "listen_s": 2.5,
        }
        r = client.post("/api/vehicles/probe", json=body)
        assert r.status_code == 200, r.text
        ready, silent = r.json()
        assert ready["ready"] and ready["autopilot"] == "ardupilot" and ready["satellites"] == 12
        assert ready["limits"]["waypoint_radius_m"] == 2.0 and ready["mission_int"] is True
        assert not silent["ready"] and silent["problems"] == ["no heartbeat from system 2"]
        bad = {
            "vehicles": [{"uav_id": "x", "connection": "udpout:127.0.0.1:99999", "system_id": 1}]
        }
        r = client.post("/api/vehicles/probe", json=bad)
        assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "vehicles[0].connection"
    finally:
        copter.stop()


@pytest.mark.integration
def test_the_probe_serves_a_terrain_frame_plans_terrain(settings: Settings) -> None:
    """``POST /api/vehicles/probe`` with a plan and the terrain frame, as the fleet panel asks
    before a terrain-frame upload: over real UDP the scripted ArduCopter (AP_Terrain's
    requests) is served the plan's DEM while it is looked at, and is ready once it has the
    terrain of every waypoint; a plan that is not stored, or whose DEM is gone, is refused."""
    settings.dem_store.mkdir(parents=True, exist_ok=True)
    write_valley_dem(settings.dem_store / "valley.tif")
    valley = plan(valley_scenario(), base_dir=settings.dem_folders)
    port = free_udp_port()
    copter = UdpVehicle(
        ArduCopter(Vehicle("leader", "udp", 1), State(params={"TERRAIN_SPACING": Param(30.0)})),
        port,
    )
    with api_client(settings, run_jobs=False) as client:
        job_id = finished_job(client, valley)
        spec = {"uav_id": "leader", "connection": f"udpout:127.0.0.1:{port}", "system_id": 1}
        body = {"vehicles": [spec], "listen_s": 3.0, "job_id": job_id, "altitude_frame": "terrain"}
        try:
            first = client.post("/api/vehicles/probe", json=body)
            assert first.status_code == 200, first.text

            def ready() -> dict[str, Any] | None:
                (state,) = client.post("/api/vehicles/probe", json=body).json()
                return state if state["ready"] else None

            state = (
                first.json()[0]
                if first.json()[0]["ready"]
                else wait_until(ready, 40, "the vehicle's terrain loading", every=0.0)
            )
        finally:
            copter.stop()
        n = len(terrain_asks(valley, settings.dem_folders)["leader"].points)
        assert state["terrain"] == (
            f"terrain at {n} of the mission's {n} terrain-frame waypoints (0 4x4 grids pending)"
        )
        assert copter.autopilot.terrain.get_statistics()[0] == 0
        unknown = client.post("/api/vehicles/probe", json={**body, "job_id": "nope"})
        assert unknown.status_code == 404, unknown.text
        (settings.dem_store / "valley.tif").unlink()
        gone = client.post("/api/vehicles/probe", json=body)
        assert gone.status_code == 422, gone.text
        assert gone.json()["errors"][0]["loc"] == "terrain.path"
