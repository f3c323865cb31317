"""Plan jobs through the real app: worker processes, the SQLite store, SSE, cancel, crashes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gpso.core.settings import Settings
from gpso.planner import plan
from gpso.scenario import Plan, Scenario
from tests.support.api import api_client, app_of, wait_for, without_wall_time
from tests.support.scenarios import small_triangle
from tests.support.waiting import wait_until


def test_job_plans_like_the_planner_bit_for_bit(planner_client: TestClient) -> None:
    data = small_triangle()
    r = planner_client.post("/api/jobs", json={"scenario": data, "seed": 5})
    assert r.status_code == 202
    job = r.json()
    assert job["status"] in ("queued", "running")
    done = wait_for(planner_client, job["id"])
    assert done["status"] == "done", done["error"]
    assert done["progress"] == 1.0
    served = Plan.model_validate_json(planner_client.get(f"/api/jobs/{job['id']}/plan").content)
    local = plan(Scenario.model_validate(data), "gpso", 5)
    assert served.feasible
    assert without_wall_time(served) == without_wall_time(local)


def test_a_multi_trial_job_runs_its_trials_in_a_pool_of_its_own(planner_client: TestClient) -> None:
    r = planner_client.post(
        "/api/jobs", json={"scenario": small_triangle(), "seed": 3, "trials": 3}
    )
    done = wait_for(planner_client, r.json()["id"])
    assert done["status"] == "done", done["error"]
    served = Plan.model_validate_json(planner_client.get(f"/api/jobs/{done['id']}/plan").content)
    assert served.trials is not None and [t.seed for t in served.trials] == [3, 4, 5]


def test_events_stream_one_progress_per_outer_iteration_then_done(
    planner_client: TestClient,
) -> None:
    """One progress event per outer iteration, and one midway through the first (the best of
    half its leader candidates, with its paths); the job's history has one cost per iteration."""
    job = planner_client.post("/api/jobs", json={"scenario": small_triangle(iterations=6)}).json()
    kinds: list[str] = []
    events: list[dict[str, Any]] = []
    with planner_client.stream("GET", f"/api/jobs/{job['id']}/events") as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        event = None
        for line in r.iter_lines():
            if line.startswith("event:"):
                event = line.split(":", 1)[1].strip()
                kinds.append(event)
            elif line.startswith("data:") and event == "progress":
                events.append(json.loads(line.split(":", 1)[1]))
    assert kinds[-1] == "done"
    assert [e["iteration"] for e in events] == [0, *range(7)]
    assert [e.get("midway", False) for e in events] == [True] + [False] * 7
    assert "paths" in events[0] and events[0]["evaluations"] < events[1]["evaluations"]
    done = planner_client.get(f"/api/jobs/{job['id']}").json()
    assert len(done["history"]["leader"]) == 7


def test_rejected_before_queueing(client: TestClient) -> None:
    bad = small_triangle()
    bad["uavs"][0]["start"] = [40, 50, 20]  # inside cylinder c2
    r = client.post("/api/jobs", json={"scenario": bad})
    assert r.status_code == 422
    assert r.json()["errors"][0]["loc"] == "scenario.uavs[0].start"  # the path in the request
    assert client.get("/api/jobs").json()["total"] == 0
    r = client.post("/api/jobs", json={"scenario_id": "nope"})
    assert r.status_code == 404
    r = client.post("/api/jobs", json={"scenario_id": "triangle", "algorithm": "spso"})
    assert r.status_code == 422


def test_cancel_stops_at_the_next_outer_iteration_and_keeps_history(
    planner_client: TestClient,
) -> None:
    big = small_triangle(particles=60, iterations=1000)
    big["pso"]["inner"] = {"particles": 20, "iterations": 10}
    job = planner_client.post("/api/jobs", json={"scenario": big}).json()
    wait_until(
        lambda: planner_client.get(f"/api/jobs/{job['id']}").json()["iteration"] >= 2,
        30,
        "iteration 2",
    )
    r = planner_client.post(f"/api/jobs/{job['id']}/cancel")
    assert r.status_code == 200
    done = wait_for(planner_client, job["id"])
    assert done["status"] == "cancelled"
    assert len(done["history"]["leader"]) >= 3
    assert planner_client.get(f"/api/jobs/{job['id']}/plan").status_code == 409
    assert planner_client.post(f"/api/jobs/{job['id']}/cancel").status_code == 409
    assert planner_client.delete(f"/api/jobs/{job['id']}").status_code == 204


def test_a_killed_worker_is_retried_once_then_fails_and_the_next_job_runs(
    planner_client: TestClient,
) -> None:
    big = small_triangle(particles=60, iterations=1000)
    victim = planner_client.post("/api/jobs", json={"scenario": big}).json()
    runner = app_of(planner_client).state.runner
    for attempt in (1, 2):

        def running_and_killed(attempt: int = attempt) -> bool:
            job = planner_client.get(f"/api/jobs/{victim['id']}").json()
            return bool(
                job["status"] == "running"
                and job["attempts"] == attempt
                and runner.kill(victim["id"])
            )

        wait_until(running_and_killed, 30, f"attempt {attempt} running, then killed")
    failed = wait_for(planner_client, victim["id"])
    assert failed["status"] == "failed" and failed["attempts"] == 2
    assert failed["error"] == "worker process killed by signal 9"
    events = planner_client.get(f"/api/jobs/{victim['id']}/events").text
    assert "event: requeued" in events
    nxt = planner_client.post("/api/jobs", json={"scenario": small_triangle()}).json()
    assert wait_for(planner_client, nxt["id"])["status"] == "done"


def test_queue_limit_answers_429(tmp_path: Path) -> None:
    """No runner takes jobs off the queue: exactly the limit is accepted, then 429s that say
    when to try again."""
    settings = Settings(data_dir=tmp_path / "d", queue_limit=2)
    with api_client(settings, run_jobs=False) as client:
        codes = [
            client.post("/api/jobs", json={"scenario": small_triangle()}).status_code
            for _ in range(4)
        ]
        assert codes == [202, 202, 429, 429]
        r = client.post("/api/jobs", json={"scenario": small_triangle()})
        assert r.status_code == 429 and r.headers["Retry-After"] == "10"
        assert "limit 2" in r.json()["message"]


@pytest.mark.parametrize("header", [None, "Bearer wrong"])
def test_token_guards_every_request(tmp_path: Path, header: str | None) -> None:
    settings = Settings(data_dir=tmp_path / "d", api_token="s3cret")
    with api_client(settings, run_jobs=False) as client:
        headers = {"Authorization": header} if header else {}
        r = client.post("/api/jobs", json={"scenario_id": "triangle"}, headers=headers)
        assert r.status_code == 401
        assert client.get("/api/scenarios").status_code == 401  # reads need it too
        ok = client.post(
            "/api/scenarios",
            json=small_triangle(name="t"),
            headers={"Authorization": "Bearer s3cret"},
        )
        assert ok.status_code == 201


def test_binding_beyond_loopback_needs_a_token() -> None:
    with pytest.raises(ValueError, match="set GPSO_API_TOKEN"):
        Settings(host="0.0.0.0")


def test_health_and_version(client: TestClient, planner_client: TestClient) -> None:
    h = client.get("/api/health").json()
    assert h == {"status": "ok", "workers": 0, "running": 0, "queued": 0}  # no runner
    assert planner_client.get("/api/health").json()["workers"] == 2
    assert client.get("/api/version").json()["version"]


def test_comparison_runs_gpso_rigid_and_independent_on_one_scenario(
    planner_client: TestClient,
) -> None:
    r = planner_client.post("/api/comparisons", json={"scenario": small_triangle(), "seed": 2})
    assert r.status_code == 202
    cid = r.json()["id"]
    assert set(r.json()["jobs"]) == {"gpso", "rigid", "independent"}
    for job in r.json()["jobs"].values():
        wait_for(planner_client, job["id"])
    table = planner_client.get(f"/api/comparisons/{cid}").json()
    assert table["done"] is True
    rows = {row["algorithm"]: row for row in table["rows"]}
    assert set(rows) == {"gpso", "rigid", "independent"}
    assert rows["gpso"]["nash_gap"] is not None and rows["rigid"]["nash_gap"] is None
    assert set(rows["gpso"]["length_m"]) == {"leader", "f1", "f2"}
    assert all(row["algorithm"] == a and row["evaluations"] > 0 for a, row in rows.items())
    assert planner_client.get("/api/comparisons/nope").status_code == 404


def test_a_comparison_with_the_stag_hunt_baseline(planner_client: TestClient) -> None:
    """The researcher's comparison of section IV.A: GPSO beside the Stag Hunt game."""
    body = {"scenario": small_triangle(), "seed": 1, "algorithms": ["gpso", "stag-hunt"]}
    r = planner_client.post("/api/comparisons", json=body)
    assert r.status_code == 202, r.text
    for job in r.json()["jobs"].values():
        wait_for(planner_client, job["id"])
    rows = {
        row["algorithm"]: row
        for row in planner_client.get(f"/api/comparisons/{r.json()['id']}").json()["rows"]
    }
    assert set(rows) == {"gpso", "stag-hunt"}
    assert set(rows["stag-hunt"]["length_m"]) == {"leader", "f1", "f2"}
    assert rows["stag-hunt"]["nash_gap"] is None and rows["stag-hunt"]["evaluations"] > 0


@pytest.mark.integration
def test_jobs_start_in_submission_order(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "d", workers=1)
    with api_client(settings) as client:
        ids = [
            client.post("/api/jobs", json={"scenario": small_triangle(6, 3), "seed": n}).json()[
                "id"
            ]
            for n in range(4)
        ]
        jobs = [wait_for(client, i) for i in ids]
        started = [j["started_at"] for j in jobs]
        assert started == sorted(started)  # FIFO
        assert all(j["status"] == "done" for j in jobs)


def test_a_job_replans_from_a_finished_jobs_plan(planner_client: TestClient) -> None:
    """``warm_start_from``: the finished job's paths seed the new job (they are in its plan's
    scenario, so the plan reproduces from plan.json alone); anything else is a 422 naming it."""
    data = small_triangle()
    first = wait_for(
        planner_client, planner_client.post("/api/jobs", json={"scenario": data}).json()["id"]
    )
    earlier = planner_client.get(f"/api/jobs/{first['id']}/plan").json()
    data["obstacles"][0]["x"] += 2.0
    r = planner_client.post("/api/jobs", json={"scenario": data, "warm_start_from": first["id"]})
    assert r.status_code == 202, r.text
    done = wait_for(planner_client, r.json()["id"])
    assert done["status"] == "done", done["error"]
    replan = Plan.model_validate_json(planner_client.get(f"/api/jobs/{done['id']}/plan").content)
    assert replan.scenario.initial_paths == {
        u["id"]: [tuple(w) for w in u["waypoints"]] for u in earlier["uavs"]
    }
    local = plan(replan.scenario, "gpso", replan.seed)
    assert without_wall_time(replan) == without_wall_time(local)

    def refused(body: dict[str, object]) -> str:
        r = planner_client.post("/api/jobs", json={"scenario": data, **body})
        assert r.status_code == 422, r.text
        (problem,) = r.json()["errors"]
        assert problem["loc"] == "warm_start_from"
        return str(problem["message"])

    assert refused({"warm_start_from": "0" * 32}) == f"no job {'0' * 32!r}"
    slow = small_triangle(particles=30, iterations=400)
    running = planner_client.post("/api/jobs", json={"scenario": slow}).json()
    assert "only a finished plan seeds a replan" in refused({"warm_start_from": running["id"]})
    planner_client.post(f"/api/jobs/{running['id']}/cancel")
    other_k = {**data, "waypoints": 6}
    r = planner_client.post("/api/jobs", json={"scenario": other_k, "warm_start_from": first["id"]})
    assert r.status_code == 422 and "shares no UAV with this scenario at 6" in r.text


def test_every_done_job_says_whether_its_plan_is_field_safe(client: TestClient) -> None:
    # "done" is not "safe": the job list carries each done plan's verdict (the paper-mode plan
    # is not certified for flight), and a deleted job takes its verdict with it.
    from tests.support.api import finished_job
    from tests.support.plans import PAPER_TRIANGLE, load_plan

    safe = finished_job(client, load_plan())
    paper = finished_job(client, load_plan(PAPER_TRIANGLE))
    queued = client.post("/api/jobs", json={"scenario": small_triangle()}).json()["id"]
    listed = {j["id"]: j["field_safe"] for j in client.get("/api/jobs").json()["items"]}
    assert listed == {safe: True, paper: False, queued: None}
    assert client.get(f"/api/jobs/{paper}").json()["field_safe"] is False
    assert client.delete(f"/api/jobs/{paper}").status_code == 204
    assert paper not in {j["id"] for j in client.get("/api/jobs").json()["items"]}
