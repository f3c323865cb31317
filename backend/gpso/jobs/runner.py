"""The local job runner: a dispatcher thread that starts one worker process per job.

Jobs are rows in the store. The dispatcher takes queued jobs in submission order (FIFO) while
fewer than ``workers`` run, starts each in its own spawned process (``worker.run_job``), and
reaps the processes: one that exits without having finished its job (killed, crashed) marks the
job failed with the reason, and the others carry on. At start-up it recovers from a previous
server's death: jobs that were running are queued again once, then failed.

A process per job (rather than a pool) isolates crashes and lets a job's process be killed
without touching the others; its start-up cost (~1 s with numba's cache) is small next to a plan.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from multiprocessing.process import BaseProcess
from pathlib import Path

from sqlalchemy import func, select, update

from gpso.jobs.store import JobRow, Store, now
from gpso.jobs.worker import run_job

__all__ = ["MAX_ATTEMPTS", "LocalRunner"]

#: A job interrupted by server restarts this many times is failed instead of run again.
MAX_ATTEMPTS = 2


class LocalRunner:
    """Runs queued jobs in worker processes on this machine."""

    def __init__(
        self, store: Store, workers: int, dem_folders: list[Path], poll_s: float = 0.2
    ) -> None:
        self.store = store
        self.dem_folders = [str(f) for f in dem_folders]
        self.workers = workers
        self.poll_s = poll_s
        self.threads = max(1, (os.cpu_count() or 1) // workers)
        self._procs: dict[str, BaseProcess] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="gpso-dispatcher", daemon=True)
        self._ctx = multiprocessing.get_context("spawn")

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self.recover()
        self._thread.start()

    def stop(self) -> None:
        """Stop dispatching and end the running workers (their jobs re-queue at next start)."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5)
        for p in self._procs.values():
            p.kill()
            p.join(timeout=5)

    def recover(self) -> None:
        """Jobs left running by a server that died: queue them again once, then fail them."""
        with self.store.session() as s:
            for job in s.scalars(select(JobRow).where(JobRow.status == "running")):
                if job.attempts < MAX_ATTEMPTS:
                    job.status, job.progress, job.iteration = "queued", 0.0, 0
                    self.store.add_event(s, job.id, "requeued", {"attempts": job.attempts})
                else:
                    job.status, job.finished_at = "failed", now()
                    job.error = f"interrupted {job.attempts} times by server restarts"
                    self.store.add_event(s, job.id, "failed", {"error": job.error})

    def notify(self) -> None:
        """Wake the dispatcher (a job was queued or cancelled)."""
        self._wake.set()

    # ------------------------------------------------------------------ control
    def cancel(self, job_id: str) -> None:
        """A queued job is cancelled now; a running one at its next outer iteration."""
        with self.store.session() as s:
            job = s.get(JobRow, job_id)
            if job is None:
                return
            if job.status == "queued":
                job.status, job.finished_at = "cancelled", now()
                self.store.add_event(s, job_id, "cancelled", {"status": "cancelled"})
            elif job.status == "running":
                job.cancel_requested = True

    def kill(self, job_id: str) -> bool:
        """Kill a job's worker process (tests and operators); the job ends failed."""
        p = self._procs.get(job_id)
        if p is None or p.pid is None:
            return False
        os.kill(p.pid, signal.SIGKILL)
        return True

    def running(self) -> int:
        return len(self._procs)

    # ------------------------------------------------------------------ dispatcher
    def _loop(self) -> None:
        while not self._stop.is_set():
            self._reap()
            self._dispatch()
            self._wake.wait(self.poll_s)
            self._wake.clear()

    def _dispatch(self) -> None:
        while len(self._procs) < self.workers and not self._stop.is_set():
            with self.store.session() as s:
                job = s.scalars(
                    select(JobRow).where(JobRow.status == "queued").order_by(JobRow.number)
                ).first()
                if job is None:
                    return
                job.status, job.started_at, job.attempts = "running", now(), job.attempts + 1
                job_id = job.id
            p = self._ctx.Process(
                target=run_job,
                args=(job_id, self.store.url, self.threads, self.dem_folders),
                daemon=True,
            )
            p.start()
            self._procs[job_id] = p

    def _reap(self) -> None:
        for job_id, p in list(self._procs.items()):
            if p.is_alive():
                continue
            p.join()
            del self._procs[job_id]
            code = p.exitcode
            reason = (
                f"worker process killed by signal {-code}"
                if code is not None and code < 0
                else f"worker process exited with code {code}"
            )
            with self.store.session() as s:
                updated = s.execute(
                    update(JobRow)
                    .where(JobRow.id == job_id, JobRow.status == "running")
                    .values(status="failed", error=reason, finished_at=now())
                ).rowcount  # type: ignore[attr-defined]
                if updated:
                    self.store.add_event(s, job_id, "failed", {"error": reason})

    def queued(self) -> int:
        with self.store.session() as s:
            return int(s.scalar(select(func.count()).where(JobRow.status == "queued")) or 0)
