"""End to end against a real ``gpso serve`` process on a loopback port."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from itertools import pairwise
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.support.api import CLIENT, wait_for
from tests.support.scenarios import small_triangle
from tests.support.server import GPSO, Server
from tests.support.waiting import wait_until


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
    subprocess.run(
        [GPSO, "plan", str(scenario_file), "--seed", "9", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    cli = json.loads(out.read_text())
    for p in (served, cli):
        p["metrics"].pop("wall_s")
    assert served == cli
    assert httpx.get(f"{server.url}/docs").status_code == 200
    assert "/api/jobs" in httpx.get(f"{server.url}/openapi.json").json()["paths"]


def test_restart_after_sigkill_finishes_every_job_once(tmp_path: Path) -> None:
    server = Server(tmp_path / "data", workers=1).start()
    try:
        # The first job's outer loop long enough to be running still when the server dies.
        scenarios = [small_triangle(particles=20, iterations=40) for _ in range(4)]
        scenarios[0]["pso"]["outer"]["iterations"] = 100
        ids = [
            httpx.post(f"{server.url}/api/jobs", json={"scenario": sc, "seed": n}).json()["id"]
            for n, sc in enumerate(scenarios)
        ]
        wait_until(
            lambda: httpx.get(f"{server.url}/api/jobs/{ids[0]}").json()["iteration"] >= 2,
            60,
            "the first job's second outer iteration",
        )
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
                kinds = [
                    ln.split(":", 1)[1].strip() for ln in r.iter_lines() if ln.startswith("event:")
                ]
            assert kinds.count("done") == 1
    finally:
        server.stop()


def test_server_stays_responsive_while_both_cores_plan(server: Server) -> None:
    slow = small_triangle(particles=80, iterations=400)
    ids = [
        httpx.post(f"{server.url}/api/jobs", json={"scenario": slow}).json()["id"] for _ in range(2)
    ]
    wait_until(
        lambda: httpx.get(f"{server.url}/api/health").json()["running"] == 2, 30, "two jobs running"
    )
    # Every request is answered while both workers plan (the event loop never plans).
    for _ in range(20):
        assert httpx.get(f"{server.url}/api/health", timeout=5).json()["running"] == 2
    for i in ids:
        httpx.post(f"{server.url}/api/jobs/{i}/cancel", headers=CLIENT)


def test_load_50_submissions_and_20_pollers(server: Server) -> None:
    """Every job accounted for and no 5xx; the p95 latency of GET /api/jobs/{id} is reported
    (test-output/load.json), never asserted."""
    from concurrent.futures import ThreadPoolExecutor

    # The service is under test, not the planner: no refinement rounds after the tiny game.
    tiny = small_triangle(particles=6, iterations=3)
    tiny["pso"]["equilibrium_rounds"] = 0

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


def _events(server: Server, job_id: str, until: str) -> Iterator[tuple[str, dict[str, Any]]]:
    """The job's server-sent events as (kind, data), until one of kind ``until`` or the end."""
    kind = ""
    with httpx.stream("GET", f"{server.url}/api/jobs/{job_id}/events", timeout=120) as r:
        for line in r.iter_lines():
            if line.startswith("event:"):
                kind = line.split(":", 1)[1].strip()
            elif line.startswith("data:"):
                yield kind, json.loads(line.split(":", 1)[1])
                if kind == until:
                    return


def test_anytime_plans_stream_the_best_paths_and_finish_now_keeps_them(server: Server) -> None:
    """A running GPSO job sends its best plan's waypoints whenever they improve; "finish now"
    stops it within seconds and it ends done with exactly the plan last sent, certified, and
    saying it stopped early."""
    budget = {"particles": 30, "iterations": 400, "patience": 0}
    data = small_triangle() | {
        "pso": {"outer": budget, "inner": {"particles": 20, "iterations": 20}}
    }
    job = httpx.post(f"{server.url}/api/jobs", json={"scenario": data, "seed": 4}).json()
    sent: list[dict[str, Any]] = []
    asked_at = 0.0
    for kind, event in _events(server, job["id"], until="done"):
        if kind == "progress" and "paths" in event:
            sent.append(event)
        if kind == "progress" and len(sent) >= 3 and not asked_at and event["iteration"] >= 5:
            r = httpx.post(f"{server.url}/api/jobs/{job['id']}/finish", headers=CLIENT)
            assert r.status_code == 200, r.text
            asked_at = time.monotonic()
        assert kind in ("progress", "done"), (kind, event)
    assert asked_at and time.monotonic() - asked_at < 10
    first = sent[0]
    assert first["iteration"] == 0  # the initial swarm's best is drawn at once
    paths = first["paths"]
    assert sorted(paths) == ["f1", "f2", "leader"]
    assert all(len(w) == 12 for w in paths.values())  # start, K = 10 waypoints, target
    iterations = [e["iteration"] for e in sent]
    assert iterations == sorted(iterations)
    costs = [e["best_costs"]["leader"] for e in sent]
    assert all(b < a for a, b in pairwise(costs))  # sent when it improves
    finished = httpx.get(f"{server.url}/api/jobs/{job['id']}").json()
    assert finished["status"] == "done"
    plan = httpx.get(f"{server.url}/api/jobs/{job['id']}/plan").json()
    stopped = plan["metrics"]["stopped_early_at"]
    assert 5 <= stopped < 400
    assert plan["equilibrium"]["method"] == "not measured: the job was finished early"
    assert plan["certificate"] is not None and plan["feasible"] is True
    last = sent[-1]["paths"]
    for u in plan["uavs"]:
        assert [[round(c, 2) for c in w] for w in u["waypoints"]] == last[u["id"]]
    # Only a running GPSO job can be finished early.
    again = httpx.post(f"{server.url}/api/jobs/{job['id']}/finish", headers=CLIENT)
    assert again.status_code == 409 and "only a running job" in again.json()["message"]
    rigid = httpx.post(f"{server.url}/api/jobs", json={"scenario": data, "algorithm": "rigid"})
    rid = rigid.json()["id"]
    wait_until(
        lambda: httpx.get(f"{server.url}/api/jobs/{rid}").json()["status"] != "queued",
        60,
        "the rigid job leaving the queue",
    )
    r = httpx.post(f"{server.url}/api/jobs/{rid}/finish", headers=CLIENT)
    assert r.status_code == 409 and "cancel it instead" in r.json()["message"]
    httpx.post(f"{server.url}/api/jobs/{rid}/cancel", headers=CLIENT)
