"""The job queue's guarantees under concurrent submissions, checked the same way on SQLite
(tests/jobs) and PostgreSQL (tests/api/test_postgres.py)."""

from __future__ import annotations

import threading

from gpso.core.errors import QueueFull
from gpso.jobs.service import Jobs
from gpso.scenario import Scenario
from gpso.store import Store

__all__ = ["LIMIT", "SUBMITTERS", "assert_fifo_and_exact_limit"]

SUBMITTERS = 50
LIMIT = 40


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
