"""The job lifecycle (gpso.jobs.service) on a real SQLite file: named transitions, FIFO numbers
and the queue limit under concurrent submissions, recovery after a server's death."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from gpso.catalog import ScenarioError, load_scenario
from gpso.jobs.errors import Conflict, NotFound, QueueFull
from gpso.jobs.service import MAX_ATTEMPTS, Jobs, Progress
from gpso.jobs.store import EventRow, Store
from gpso.scenario import Scenario

SUBMITTERS = 50
LIMIT = 40


@pytest.fixture
def store(tmp_path: Path) -> Iterator[Store]:
    s = Store(f"sqlite:///{tmp_path / 'jobs.sqlite'}")
    yield s
    s.dispose()


@pytest.fixture
def triangle_scenario() -> Scenario:
    return load_scenario("triangle")[0]


def submit_concurrently(jobs: Jobs, scenario: Scenario) -> tuple[list[int], int]:
    """SUBMITTERS threads submit one job each at the same moment; the numbers handed out and how
    many were refused as QueueFull."""
    barrier = threading.Barrier(SUBMITTERS)
    numbers: list[int] = []
    refused = 0
    lock = threading.Lock()

    def one() -> None:
        nonlocal refused
        barrier.wait()
        try:
            (row,) = jobs.submit(scenario, None, ["gpso"])
        except QueueFull:
            with lock:
                refused += 1
            return
        with lock:
            numbers.append(row.number)

    threads = [threading.Thread(target=one) for _ in range(SUBMITTERS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return numbers, refused


def assert_fifo_and_exact_limit(store: Store, scenario: Scenario) -> None:
    """The queue limit holds exactly, the numbers are distinct and gap-free, and jobs start in
    the order of their numbers (shared with the PostgreSQL test)."""
    jobs = Jobs(store, queue_limit=LIMIT)
    numbers, refused = submit_concurrently(jobs, scenario)
    assert refused == SUBMITTERS - LIMIT
    first = min(numbers)
    assert sorted(numbers) == list(range(first, first + LIMIT))
    assert jobs.count("queued") == LIMIT
    started = [jobs.get(jid).number for jid in iter(jobs.claim_next, None)]
    assert started == sorted(numbers)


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
    # claim → running; deleting a running job is refused; cancelling it only flags it
    assert jobs.claim_next() == a.id and jobs.claim_next() is None
    with pytest.raises(Conflict, match="running: cancel it first"):
        jobs.delete(a.id)
    assert jobs.cancel(a.id).status == "running"
    report = Progress(0, 10, {"leader": 1.0}, [1.0], 100)
    assert jobs.record_progress(a.id, report) is False  # the worker is told to stop
    jobs.finish(a.id, "cancelled", None, "cancelled at iteration 0")
    jobs.fail_ended(a.id, "worker process killed by signal 9")  # too late: it had finished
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
    # a process that ended without finishing its job fails it with the reason
    (other,) = jobs.submit(triangle_scenario, None, ["gpso"])
    assert jobs.claim_next() == other.id
    jobs.fail_ended(other.id, "worker process killed by signal 9")
    assert jobs.get(other.id).error == "worker process killed by signal 9"


def test_spso_on_a_formation_names_the_algorithm(store: Store, triangle_scenario: Scenario) -> None:
    with pytest.raises(ScenarioError) as e:
        Jobs(store).submit(triangle_scenario, None, ["gpso", "spso"])
    assert [p.loc for p in e.value.problems] == ["algorithm"]
    assert Jobs(store).count("queued") == 0  # all or none
