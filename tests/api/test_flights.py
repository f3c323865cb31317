"""Formation flights through the API: three scripted ArduCopters that fly in real time on UDP
(tests/support/vehicles/copter_flight.py), a plan of seconds (tests/support/plans HOP):
preflight, start, the live state, Hold from the controlling operator only, the report from the
live flight and, once it is over, from its stored logs; refusals that arm nothing."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from gpso.scenario import Plan
from gpso.store import FlightRow
from gpso.vehicle import link as link_module
from tests.support.api import api_client, app_of, finished_job
from tests.support.plans import HOP, load_plan
from tests.support.vehicles.kinematics import Flying
from tests.support.vehicles.links import UdpVehicle
from tests.support.vehicles.udp_fleet import flying_formation
from tests.support.waiting import wait_until

pytestmark = pytest.mark.integration


@pytest.fixture
def hop() -> Plan:
    return load_plan(HOP)


def _specs(plan: Plan, fleet: list[UdpVehicle[Flying]]) -> list[dict[str, Any]]:
    return [
        {
            "uav_id": u.id,
            "connection": f"udpout:127.0.0.1:{v.sock.getsockname()[1]}",
            "system_id": n,
        }
        for n, (u, v) in enumerate(zip(plan.uavs, fleet, strict=True), 1)
    ]


@pytest.fixture
def client(tmp_path: Any) -> Iterator[TestClient]:
    with api_client(Settings(data_dir=tmp_path / "data", viz_port=-1), run_jobs=False) as c:
        yield c


def test_a_formation_flies_through_the_api(
    client: TestClient, hop: Plan, monkeypatch: pytest.MonkeyPatch
) -> None:
    fleet = flying_formation(hop)
    try:
        job = finished_job(client, hop)
        vehicles = _specs(hop, fleet)
        pre = client.post("/api/flights/preflight", json={"job_id": job, "vehicles": vehicles})
        assert pre.status_code == 200 and pre.json()["ready"], pre.json()
        assert pre.json()["tolerances"]["start_skew_s"] > 0.1
        # where each vehicle is, in the plan's frame (a client replans from there)
        where = {
            c["uav"]: (c["x_m"], c["y_m"]) for c in pre.json()["checks"] if c["item"] == "position"
        }
        for u in hop.uavs:
            assert (
                np.hypot(where[u.id][0] - u.waypoints[0][0], where[u.id][1] - u.waypoints[0][1])
                < 0.3
            )
        r = client.post(
            "/api/flights",
            json={"job_id": job, "vehicles": vehicles, "settings": {"lead_s": 3}},
        )
        assert r.status_code == 202, r.json()
        flight, key = r.json()["flight"]["id"], r.json()["control_key"]
        # A second flight while this one is in progress: one formation at a time.
        again = client.post("/api/flights", json={"job_id": job, "vehicles": vehicles})
        assert again.status_code == 409 and "already in progress" in again.json()["message"]

        def flying() -> dict[str, Any] | None:
            live: dict[str, Any] = client.get(f"/api/flights/{flight}/live").json()
            t = live["mission_time_s"]
            return live if live["status"] == "flying" and t is not None and t > 2.0 else None

        live = wait_until(flying, 60, "the formation flying", every=0.2)
        assert {u["uav"] for u in live["uavs"]} == {"leader", "f1", "f2"}
        for u in live["uavs"]:
            assert u["armed"] and u["mode"] == "auto" and u["cross_m"] < 1.0
            assert abs(u["ahead_s"]) < 1.0 and len(u["trail"]) > 10
        # The vehicles' links are the flight's: a vehicle check or a preflight from another
        # tab or script is told so (it would take the vehicles' answers from the flight).
        monkeypatch.setattr(link_module, "LEASE_WAIT_S", 0.3)
        probed = client.post("/api/vehicles/probe", json={"vehicles": vehicles[:1]}).json()
        assert "is in use by another check, upload or flight" in probed[0]["problems"][0]
        pre = client.post("/api/flights/preflight", json={"job_id": job, "vehicles": vehicles})
        busy = [c for c in pre.json()["checks"] if c["item"] == "link"]
        assert len(busy) == 3 and not pre.json()["ready"]
        assert all("in use" in c["detail"] for c in busy), busy
        monkeypatch.undo()
        # Only the operator who started it commands it; another one watches.
        watcher = client.post(f"/api/flights/{flight}/command", json={"action": "hold"})
        assert watcher.status_code == 409 and "another operator" in watcher.json()["message"]
        held = client.post(
            f"/api/flights/{flight}/command",
            json={"action": "hold"},
            headers={"X-Flight-Key": key},
        )
        assert held.status_code == 200 and set(held.json().values()) == {"ACCEPTED"}
        land = client.post(
            f"/api/flights/{flight}/command",
            json={"action": "land"},
            headers={"X-Flight-Key": key},
        )
        assert set(land.json().values()) == {"ACCEPTED"}
        # The operator stops following it (the vehicles land on their own).
        assert (
            client.post(f"/api/flights/{flight}/end", headers={"X-Flight-Key": key}).status_code
            == 204
        )

        def ended() -> dict[str, Any] | None:
            state: dict[str, Any] = client.get(f"/api/flights/{flight}").json()
            return state if state["status"] == "ended" else None

        state = wait_until(ended, 30, "the flight ended", every=0.2)
        kinds = {e["kind"] for e in state["events"]}
        assert {"command", "ack", "start"} <= kinds
        report = client.get(f"/api/flights/{flight}/report").json()  # from the logs now
        assert report["start_skew_s"] is not None and report["start_skew_s"] <= 0.2
        assert report["min_separation_margin_m"] >= 0.0
        png = client.get(f"/api/flights/{flight}/report.png")
        assert png.headers["content-type"] == "image/png" and len(png.content) > 20_000
        assert [f["id"] for f in client.get("/api/flights").json()] == [flight]
    finally:
        for v in fleet:
            v.stop()


def test_a_start_without_gps_is_refused_naming_the_vehicle_and_arms_nothing(
    client: TestClient, hop: Plan
) -> None:
    fleet = flying_formation(hop)
    fleet[1].autopilot.state.satellites = 3
    try:
        job = finished_job(client, hop)
        r = client.post(
            "/api/flights",
            json={"job_id": job, "vehicles": _specs(hop, fleet), "settings": {"lead_s": 3}},
        )
        flight = r.json()["flight"]["id"]

        def refused() -> dict[str, Any] | None:
            state: dict[str, Any] = client.get(f"/api/flights/{flight}").json()
            return state if state["status"] == "refused" else None

        state = wait_until(refused, 30, "the start refused", every=0.2)
        assert any(p.startswith("f1: gps") for p in state["problems"]), state["problems"]
        assert not any(v.autopilot.state.armed for v in fleet)
    finally:
        for v in fleet:
            v.stop()


def test_a_flight_the_server_stopped_reads_interrupted_with_its_record(tmp_path: Any) -> None:
    settings = Settings(data_dir=tmp_path / "data", viz_port=-1)
    hop = load_plan(HOP)
    with api_client(settings, run_jobs=False) as c:
        job = finished_job(c, hop)
        flights = app_of(c).state.flights
        with flights.store.session() as s:
            s.add(
                FlightRow(
                    id="f" * 16,
                    job_id=job,
                    status="flying",
                    vehicles=[
                        {"uav_id": "leader", "connection": "udpout:127.0.0.1:9", "system_id": 1}
                    ],
                    settings={},
                    start_at=1_798_000_000.0,
                    problems=[],
                    events=[
                        {"utc_s": 1_798_000_000.0, "kind": "start", "uav": None, "text": "left"}
                    ],
                )
            )
    with api_client(settings, run_jobs=False) as c:  # the server again, after a stop
        state = c.get(f"/api/flights/{'f' * 16}").json()
        assert state["status"] == "interrupted"
        assert state["events"][0]["text"] == "left"
        assert "the vehicles fly on with their missions" in state["problems"][-1]
        live = c.get(f"/api/flights/{'f' * 16}/live").json()
        assert live["status"] == "interrupted" and live["uavs"] == []
        # no log reached: a report with nothing flown, not an error
        report = c.get(f"/api/flights/{'f' * 16}/report").json()
        assert [u["samples"] for u in report["uavs"]] == [0, 0, 0]
        cmd = c.post(f"/api/flights/{'f' * 16}/command", json={"action": "hold"})
        assert cmd.status_code == 409 and "not in progress" in cmd.json()["message"]
        assert c.get("/api/flights/nope").status_code == 404
