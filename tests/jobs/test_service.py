"""The job lifecycle (gpso.jobs.service) on a real SQLite file: named transitions, FIFO numbers
and the queue limit under concurrent submissions, recovery after a server's death."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from gpso.core.errors import Conflict, NotFound
from gpso.jobs.service import MAX_ATTEMPTS, Jobs, Progress
from gpso.planner.budget import evaluations_estimate
from gpso.planner.presets import PRESETS
from gpso.scenario import Scenario
from gpso.scenario.problems import ScenarioError
from gpso.store import EventRow, Store
from gpso.terrain.validation import load_scenario
from tests.support.queue import assert_fifo_and_exact_limit
from tests.support.waiting import wait_until


@pytest.fixture
def store(tmp_path: Path) -> Iterator[Store]:
    s = Store(f"sqlite:///{tmp_path / 'jobs.sqlite'}")
    yield s
    s.dispose()


@pytest.fixture
def triangle_scenario() -> Scenario:
    return load_scenario("triangle")[0]


def test_concurrent_submissions_keep_fifo_and_the_limit(
    store: Store, triangle_scenario: Scenario
) -> None:
    assert_fifo_and_exact_limit(store, triangle_scenario)


def test_each_transition_and_its_refusals(store: Store, triangle_scenario: Scenario) -> None:
    jobs = Jobs(store)
    woken: list[int] = []
    jobs.on_change(lambda: woken.append(1))
    a, b = (jobs.submit(triangle_scenario, None, ["gpso"])[0] for _ in range(2))
    assert woken == [1, 1] and a.status == b.status == "queued"
    # cancel: a queued job at once, with its event; a finished one refused
    assert jobs.cancel(b.id).status == "cancelled"
    with pytest.raises(Conflict, match="already cancelled"):
        jobs.cancel(b.id)
    # claim → running; cancelling a running job only flags it
    assert jobs.claim_next() == a.id and jobs.claim_next() is None
    assert jobs.cancel(a.id).status == "running"
    report = Progress(0, 10, {"leader": 1.0}, [1.0], 100)
    assert jobs.record_progress(a.id, report) is False  # the worker is told to stop
    jobs.finish(a.id, "cancelled", None, "cancelled at iteration 0")
    jobs.ended(a.id, "worker process killed by signal 9", killed=True)  # too late: finished
    assert jobs.get(a.id).status == "cancelled"
    with pytest.raises(Conflict, match="is cancelled: no plan"):
        jobs.plan_json(a.id)
    jobs.delete(a.id)
    with pytest.raises(NotFound, match="no job"):
        jobs.get(a.id)
    with store.session() as s:
        kinds = [e.kind for e in s.query(EventRow).filter_by(job_id=b.id)]
    assert kinds == ["cancelled"]


def test_recovery_requeues_once_then_fails(store: Store, triangle_scenario: Scenario) -> None:
    jobs = Jobs(store)
    (job,) = jobs.submit(triangle_scenario, None, ["gpso"])
    for attempt in range(1, MAX_ATTEMPTS + 1):
        assert jobs.claim_next() == job.id
        assert jobs.get(job.id).attempts == attempt
        jobs.recover()  # the server died while it ran
        expected = "queued" if attempt < MAX_ATTEMPTS else "failed"
        assert jobs.get(job.id).status == expected
    assert "interrupted 2 times" in (jobs.get(job.id).error or "")
    # a process killed by a signal: its job is queued again once, then failed with the reason
    (other,) = jobs.submit(triangle_scenario, None, ["gpso"])
    for attempt in range(1, MAX_ATTEMPTS + 1):
        assert jobs.claim_next() == other.id
        jobs.ended(other.id, "worker process killed by signal 9", killed=True)
        assert jobs.get(other.id).status == ("queued" if attempt < MAX_ATTEMPTS else "failed")
    assert jobs.get(other.id).error == "worker process killed by signal 9"
    # a process that exited with an error is failed at once
    (third,) = jobs.submit(triangle_scenario, None, ["gpso"])
    assert jobs.claim_next() == third.id
    jobs.ended(third.id, "worker process exited with code 1")
    assert jobs.get(third.id).status == "failed"


def test_a_cancel_survives_a_restart_and_delete_cancels_first(
    store: Store, triangle_scenario: Scenario
) -> None:
    jobs = Jobs(store)
    (job,) = jobs.submit(triangle_scenario, None, ["gpso"])
    assert jobs.claim_next() == job.id
    jobs.cancel(job.id)
    assert jobs.cancel_requested(job.id)
    jobs.recover()  # the server died before the worker saw the flag: never run again
    assert jobs.get(job.id).status == "cancelled" and jobs.claim_next() is None
    # deleting a running job cancels it, and deletes it once its worker has stopped
    (running,) = jobs.submit(triangle_scenario, None, ["gpso"])
    assert jobs.claim_next() == running.id

    def worker() -> None:
        wait_until(lambda: jobs.cancel_requested(running.id), 10, "the cancel flag", every=0.01)
        jobs.finish(running.id, "cancelled", None, "cancelled at iteration 3")

    t = threading.Thread(target=worker)
    t.start()
    jobs.delete(running.id)
    t.join()
    with pytest.raises(NotFound):
        jobs.get(running.id)
    # a worker that does not stop in time: Conflict, and the job is still there
    (stuck,) = jobs.submit(triangle_scenario, None, ["gpso"])
    assert jobs.claim_next() == stuck.id
    with pytest.raises(Conflict, match="still stopping"):
        jobs.delete(stuck.id, wait_s=0.2)
    assert jobs.get(stuck.id).status == "running" and jobs.cancel_requested(stuck.id)


def test_the_work_budget_names_the_estimate(store: Store, triangle_scenario: Scenario) -> None:
    """The paper's triangle at its own budget: 150 × 101 leader strategies, each a game of two
    followers at 150 × 101, each leader strategy after the first iteration's also scored on its
    own terms (150 × 100, to skip the games of those that cannot beat their personal best),
    plus the refinement (at most 2 × 100 rounds: 100 after a late route switch) and the gap
    search, each a strong response of 8 starts (4 over the whole bounds, 4 near the incumbent)
    of 150 × 101 per follower: 15150 × 30301 + 15000 + 30300 × 8 × 201 = 507,797,550."""
    paper = triangle_scenario.model_copy(update={"pso": PRESETS["paper"]})
    assert evaluations_estimate(paper, "gpso") == 15150 * 30301 + 15000 + 30300 * 8 * 201
    assert evaluations_estimate(paper, "rigid") == 15150
    assert evaluations_estimate(paper, "independent") == 3 * 15150
    jobs = Jobs(store, max_evaluations=471_000_000)
    with pytest.raises(ScenarioError) as e:
        jobs.submit(paper, None, ["gpso"])
    (problem,) = e.value.problems
    assert problem.loc == "pso" and "507,797,550" in problem.message
    assert "471,000,000" in problem.message
    assert jobs.submit(paper, None, ["rigid"])  # within it
    with pytest.raises(ScenarioError):  # trials multiply the work
        jobs.submit(paper, None, ["rigid"], trials=40_000)


def test_spso_on_a_formation_names_the_algorithm(store: Store, triangle_scenario: Scenario) -> None:
    with pytest.raises(ScenarioError) as e:
        Jobs(store).submit(triangle_scenario, None, ["gpso", "spso"])
    assert [p.loc for p in e.value.problems] == ["algorithm"]
    assert Jobs(store).count("queued") == 0  # all or none
