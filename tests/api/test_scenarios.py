"""Scenario routes through the real app and store."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.support.scenarios import christmas_dem, small_triangle


def test_bundled_demos_are_stored_under_their_file_names(client: TestClient) -> None:
    ids = {s["id"] for s in client.get("/api/scenarios").json()}
    assert {"triangle", "demo-terrain", "park-triangle"} <= ids
    # The Christmas Island scenarios are stored only where their DEM is on this machine.
    assert ({"spso-christmas", "diamond-s1", "diamond-s2"} <= ids) == (christmas_dem() is not None)
    got = client.get("/api/scenarios/triangle").json()
    assert got["scenario"]["name"] == "triangle"
    assert len(got["scenario"]["uavs"]) == 3


def test_schema_and_validate(client: TestClient) -> None:
    schema = client.get("/api/scenarios/schema").json()
    assert "uavs" in schema["properties"]
    bad = small_triangle()
    bad["uavs"][2]["start"] = [60, 21, 20]
    report = client.post("/api/scenarios/validate", json=bad).json()
    assert report["valid"] is False
    assert report["problems"][0]["loc"] == "uavs[2].start"
    assert "inside obstacle 'c1'" in report["problems"][0]["message"]
    valid = client.post("/api/scenarios/validate", json=small_triangle()).json()
    assert valid["valid"] is True and valid["problems"] == []
    assert set(valid["fingerprint"]) == {"scenario", "terrain"}  # what a plan of it carries
    assert report["fingerprint"] is None  # an invalid scenario: no plan is for it


def test_create_replace_delete(client: TestClient) -> None:
    r = client.post("/api/scenarios", json=small_triangle(name="My Flight"))
    assert r.status_code == 201
    sid = r.json()["id"]
    assert sid == "my-flight"
    # An invalid replacement is refused and the stored scenario stays as it was.
    bad = small_triangle(name="My Flight")
    bad["uavs"][0]["leader"] = "f1"
    r = client.put(f"/api/scenarios/{sid}", json=bad)
    assert r.status_code == 422
    assert {
        "loc": "uavs[0].role",
        "message": "leader: role must be 'follower' (it follows f1)",
    } in r.json()["errors"]
    assert client.get(f"/api/scenarios/{sid}").json()["scenario"]["uavs"][0]["leader"] is None
    ok = small_triangle(name="My Flight", waypoints=6)
    assert client.put(f"/api/scenarios/{sid}", json=ok).json()["scenario"]["waypoints"] == 6
    assert client.delete(f"/api/scenarios/{sid}").status_code == 204
    r = client.get(f"/api/scenarios/{sid}")
    assert r.status_code == 404
    assert r.json()["message"] == "no scenario 'my-flight'"


def test_no_client_path_is_used_on_disk(client: TestClient) -> None:
    data = small_triangle()
    data["terrain"] = {"kind": "geotiff", "path": "/etc/passwd"}
    r = client.post("/api/scenarios", json=data)
    assert r.status_code == 422
    assert r.json()["errors"][0]["loc"] == "terrain.path"
    data["terrain"]["path"] = "../../secret.tif"
    assert client.post("/api/scenarios/validate", json=data).json()["problems"][0]["loc"] == (
        "terrain.path"
    )


def test_malformed_body_names_the_field(client: TestClient) -> None:
    data = small_triangle()
    data["uavs"][0]["start"] = "north"
    r = client.post("/api/scenarios", json=data)
    assert r.status_code == 422
    assert r.json()["errors"][0]["loc"] == "uavs[0].start"


def test_where_the_cursor_is(client: TestClient) -> None:
    """The editor's cursor readout: lat/lon by the frame the exports use, the ground height by
    the terrain the planner reads; a DEM in pixels has no geographic frame; bounded input."""
    from gpso.terrain import load_height_grid
    from gpso.terrain.frame import local_frame
    from gpso.terrain.validation import load_scenario

    sc, base = load_scenario("demo-terrain")
    body: dict[str, Any] = {
        "terrain": sc.terrain.model_dump(),
        "window": sc.window.model_dump(),
        "geo_origin": sc.geo_origin.model_dump(),
        "points": [[10.0, 20.0], [300.0, 150.0]],
    }
    got = client.post("/api/scenarios/where", json=body).json()
    lat, lon = local_frame(sc, base).geodetic([10.0, 300.0], [20.0, 150.0])
    ground = load_height_grid(sc, base).sample([10.0, 300.0], [20.0, 150.0])
    for n, p in enumerate(got):
        assert p["lat_deg"] == pytest.approx(lat[n], abs=1e-12)
        assert p["lon_deg"] == pytest.approx(lon[n], abs=1e-12)
        assert p["ground_m"] == pytest.approx(ground[n], abs=1e-9)
    small = {"x_min_m": 1, "x_max_m": 50, "y_min_m": 1, "y_max_m": 50}
    pixels = {**body, "terrain": {**body["terrain"], "units": "pixels"}, "window": small}
    r = client.post("/api/scenarios/where", json=pixels)
    assert r.status_code == 200 and r.json()[0]["lat_deg"] is None, r.text
    r = client.post("/api/scenarios/where", json={**body, "points": [[0.0, 0.0]] * 65})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "points"
    r = client.post("/api/scenarios/where", json={**body, "points": [[1e12, 0.0]]})
    assert r.status_code == 422 and r.json()["errors"][0]["loc"].startswith("points[0]")
