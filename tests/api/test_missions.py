"""Mission files and the fleet upload through the API, to MAVSDK vehicles on loopback."""

from __future__ import annotations

import io
import time
import zipfile
from pathlib import Path

from fastapi.testclient import TestClient

from tests.api.conftest import small_triangle, wait_for
from tests.mavlink.peers import Peer, free_udp_port


def _done_job(client: TestClient) -> str:
    job = client.post("/api/jobs", json={"scenario": small_triangle(), "seed": 1}).json()
    assert wait_for(client, job["id"])["status"] == "done"
    return str(job["id"])


def test_mission_files(client: TestClient) -> None:
    job_id = _done_job(client)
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


def _wait_upload(client: TestClient, upload_id: str) -> dict[str, object]:
    for _ in range(300):
        state = client.get(f"/api/uploads/{upload_id}").json()
        if state["done"]:
            return state  # type: ignore[no-any-return]
        time.sleep(0.1)
    raise AssertionError("upload did not finish")


def test_fleet_upload_three_successes_then_one_drone_down(
    client: TestClient, tmp_path: Path
) -> None:
    job_id = _done_job(client)
    peers = [Peer(n, tmp_path / f"v{n}.jsonl") for n in (1, 2, 3)]
    try:
        vehicles = [{"uav_id": u, "connection": f"udpout:127.0.0.1:{p.port}", "system_id": p.sysid}
                    for u, p in zip(("leader", "f1", "f2"), peers, strict=True)]  # fmt: skip
        r = client.post(f"/api/jobs/{job_id}/fleet-upload",
                        json={"vehicles": vehicles, "heartbeat_timeout_s": 3})  # fmt: skip
        assert r.status_code == 202, r.text
        state = _wait_upload(client, r.json()["id"])
        assert [d["status"] for d in state["drones"]] == ["verified"] * 3  # type: ignore[index]
        assert all(d["sent"] == d["total"] == 25 for d in state["drones"])  # type: ignore[union-attr]
        peers[2].stop()
        vehicles[2]["connection"] = f"udpout:127.0.0.1:{free_udp_port()}"
        state = _wait_upload(client, client.post(
            f"/api/jobs/{job_id}/fleet-upload",
            json={"vehicles": vehicles, "heartbeat_timeout_s": 2}).json()["id"])  # fmt: skip
        statuses = [d["status"] for d in state["drones"]]  # type: ignore[index]
        assert statuses == ["verified", "verified", "failed"]
        assert "no heartbeat" in state["drones"][2]["message"]  # type: ignore[index]
    finally:
        for p in peers[:2]:
            p.stop()


def test_fleet_upload_refusals(client: TestClient) -> None:
    job_id = _done_job(client)
    bad = {"vehicles": [{"uav_id": "leader", "connection": "file:/etc/passwd", "system_id": 1}]}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=bad)
    assert r.status_code == 422 and r.json()["errors"][0]["loc"] == "vehicles[0].connection"
    one = {"vehicles": [{"uav_id": "leader", "connection": "udpout:127.0.0.1:9", "system_id": 1}]}
    r = client.post(f"/api/jobs/{job_id}/fleet-upload", json=one)
    assert r.status_code == 422 and "no vehicle given for UAV(s) f1, f2" in r.json()["message"]
    assert client.get("/api/uploads/nope").status_code == 404
