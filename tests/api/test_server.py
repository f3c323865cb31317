"""End to end against a real ``gpso serve`` process on a loopback port."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.api.conftest import CLIENT, small_triangle, wait_for
from tests.serving import GPSO, Server


@pytest.fixture
def server(tmp_path: Path) -> Iterator[Server]:
    s = Server(tmp_path / "data").start()
    yield s
    s.stop()


def test_submit_follow_the_stream_and_match_the_cli(server: Server, tmp_path: Path) -> None:
    data = small_triangle()
    job = httpx.post(f"{server.url}/api/jobs", json={"scenario": data, "seed": 9}).json()
    final = None
    with httpx.stream("GET", f"{server.url}/api/jobs/{job['id']}/events", timeout=120) as r:
        for line in r.iter_lines():
            if line.startswith("event:"):
                final = line.split(":", 1)[1].strip()
    assert final == "done"
    served = httpx.get(f"{server.url}/api/jobs/{job['id']}/plan").json()
    assert served["feasible"] is True
    scenario_file, out = tmp_path / "s.json", tmp_path / "cli.json"
    scenario_file.write_text(json.dumps(data))
    subprocess.run([GPSO, "plan", str(scenario_file), "--seed", "9", "--out", str(out)],
                   check=True, capture_output=True)  # fmt: skip
    cli = json.loads(out.read_text())
    for p in (served, cli):
        p["metrics"].pop("wall_s")
    assert served == cli
    assert httpx.get(f"{server.url}/docs").status_code == 200
    assert "/api/jobs" in httpx.get(f"{server.url}/openapi.json").json()["paths"]


def test_restart_after_sigkill_finishes_every_job_once(tmp_path: Path) -> None:
    server = Server(tmp_path / "data", workers=1).start()
    try:
        ids = [
            httpx.post(f"{server.url}/api/jobs",
                       json={"scenario": small_triangle(particles=20, iterations=40),
                             "seed": n}).json()["id"]
            for n in range(4)
        ]  # fmt: skip
        deadline = time.monotonic() + 60
        while httpx.get(f"{server.url}/api/jobs/{ids[0]}").json()["iteration"] < 2:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        server.kill()  # SIGKILL: no shutdown handler runs; its worker dies with it
        server.start()
        with httpx.Client(base_url=server.url) as c:
            jobs = [wait_for(c, i) for i in ids]
        assert [j["status"] for j in jobs] == ["done"] * 4
        assert jobs[0]["attempts"] == 2  # it was running when the server died
        listed = httpx.get(f"{server.url}/api/jobs").json()
        assert listed["total"] == 4
        for i in ids:
            with httpx.stream("GET", f"{server.url}/api/jobs/{i}/events", timeout=60) as r:
                kinds = [ln.split(":", 1)[1].strip() for ln in r.iter_lines()
                         if ln.startswith("event:")]  # fmt: skip
            assert kinds.count("done") == 1
    finally:
        server.stop()


def test_server_stays_responsive_while_both_cores_plan(server: Server) -> None:
    slow = small_triangle(particles=80, iterations=400)
    ids = [httpx.post(f"{server.url}/api/jobs", json={"scenario": slow}).json()["id"]
           for _ in range(2)]  # fmt: skip
    time.sleep(1.5)
    # Every request is answered while both workers plan (the event loop never plans).
    for _ in range(20):
        assert httpx.get(f"{server.url}/api/health", timeout=5).json()["running"] == 2
    for i in ids:
        httpx.post(f"{server.url}/api/jobs/{i}/cancel", headers=CLIENT)


def test_load_50_submissions_and_20_pollers(server: Server) -> None:
    """Every job accounted for and no 5xx; the p95 latency of GET /api/jobs/{id} is reported
    (test-output/load.json), never asserted."""
    from concurrent.futures import ThreadPoolExecutor

    tiny = small_triangle(particles=6, iterations=3)

    def submit(n: int) -> tuple[int, str]:
        with httpx.Client(base_url=server.url, timeout=30) as c:
            r = c.post("/api/jobs", json={"scenario": tiny, "seed": n})
            return r.status_code, r.json().get("id", "")

    with ThreadPoolExecutor(50) as pool:
        submitted = list(pool.map(submit, range(50)))
    assert all(code == 202 for code, _ in submitted), submitted
    ids = [job_id for _, job_id in submitted]
    latencies: list[float] = []
    codes: list[int] = []

    def poll(k: int) -> None:
        with httpx.Client(base_url=server.url, timeout=30) as c:
            deadline = time.monotonic() + 300
            mine = ids[k::20]
            while mine and time.monotonic() < deadline:
                for job_id in list(mine):
                    t = time.perf_counter()
                    r = c.get(f"/api/jobs/{job_id}")
                    latencies.append(time.perf_counter() - t)
                    codes.append(r.status_code)
                    if r.json()["status"] in ("done", "failed", "cancelled"):
                        mine.remove(job_id)
                time.sleep(0.1)

    with ThreadPoolExecutor(20) as pool:
        list(pool.map(poll, range(20)))
    assert all(c < 500 for c in codes)
    listed = httpx.get(f"{server.url}/api/jobs", params={"limit": 500}).json()
    assert listed["total"] == 50
    assert sorted(j["id"] for j in listed["items"]) == sorted(ids)
    assert {j["status"] for j in listed["items"]} == {"done"}
    latencies.sort()
    report = {
        "requests": len(latencies),
        "p50_ms": 1e3 * latencies[len(latencies) // 2],
        "p95_ms": 1e3 * latencies[int(len(latencies) * 0.95)],
    }
    out = Path(__file__).resolve().parents[2] / "test-output" / "load.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    print(f"\nGET /api/jobs/{{id}} under load: {report}")
