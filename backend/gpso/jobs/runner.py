"""Job runners: a dispatcher thread that starts queued jobs and watches them finish.

Jobs are rows in the store. The dispatcher takes queued jobs in submission order (FIFO) while
fewer than the runner's capacity run, starts each (``worker.run_job`` writes its own progress and
result to the store), and reaps them: a job whose process or task ended without finishing it
(killed, crashed) is failed with the reason, and the others carry on. At start-up it recovers
from a previous server's death. Every change of a job's state is a transition of
``gpso.jobs.service.Jobs``; the runner only decides when. Cancellation is a flag in the job's
row that the worker reads, so it works wherever the job runs.

- ``LocalRunner``: one process per job on this machine, forked by a fork server that has
  imported the planner (a crash or a kill touches no other job, and a job starts in
  milliseconds instead of the ~2-3 s a spawned interpreter takes to import numba and load the
  kernels; gpso.jobs.preload).
- ``DaskRunner``: one task per job on a dask.distributed cluster; a multi-trial job spreads its
  trials over the cluster's workers. The workers need the package installed and must reach the
  job store (a PostgreSQL URL for workers on other machines; the SQLite file for a cluster on
  this machine).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.forkserver
import os
import signal
import threading
from multiprocessing.context import ForkServerContext, SpawnContext
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any

from gpso.jobs.service import Jobs
from gpso.jobs.worker import run_job, run_job_in_child

__all__ = ["DaskRunner", "LocalRunner", "Runner"]


class Runner:
    """The dispatcher shared by both runners; subclasses launch and watch the jobs."""

    def __init__(
        self, jobs: Jobs, dem_folders: list[Path], poll_s: float = 0.2, timeout_s: float = 7200.0
    ) -> None:
        self.jobs = jobs
        self.db_url = jobs.store.url
        self.dem_folders = [str(f) for f in dem_folders]
        self.timeout_s = timeout_s
        self.poll_s = poll_s
        self._handles: dict[str, Any] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="gpso-dispatcher", daemon=True)

    # ------------------------------------------------------------------ to provide
    @property
    def workers(self) -> int:
        """How many jobs run at once."""
        raise NotImplementedError

    def _launch(self, job_id: str) -> Any:
        raise NotImplementedError

    def _ended(self, handle: Any) -> tuple[str, bool] | None:
        """None while the job runs; else why its process or task ended ("" if normally) and
        whether a signal killed it."""
        raise NotImplementedError

    def _shutdown(self) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self.jobs.recover()
        self.jobs.on_change(self._wake.set)
        self._thread.start()

    def stop(self) -> None:
        """Stop dispatching and end the running jobs (they are queued again at next start)."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5)
        self._shutdown()

    def running(self) -> int:
        return len(self._handles)

    # ------------------------------------------------------------------ dispatcher
    def _loop(self) -> None:
        while not self._stop.is_set():
            self._reap()
            self._dispatch()
            self._wake.wait(self.poll_s)
            self._wake.clear()

    def _dispatch(self) -> None:
        while len(self._handles) < self.workers and not self._stop.is_set():
            job_id = self.jobs.claim_next()
            if job_id is None:
                return
            self._handles[job_id] = self._launch(job_id)

    def _reap(self) -> None:
        for job_id, handle in list(self._handles.items()):
            ended = self._ended(handle)
            if ended is None:
                continue
            del self._handles[job_id]
            reason, killed = ended
            if reason:
                self.jobs.ended(job_id, reason, killed=killed)


class LocalRunner(Runner):
    """Runs jobs in worker processes on this machine, ``workers`` at a time."""

    def __init__(
        self,
        jobs: Jobs,
        workers: int,
        dem_folders: list[Path],
        poll_s: float = 0.2,
        timeout_s: float = 7200.0,
    ) -> None:
        super().__init__(jobs, dem_folders, poll_s, timeout_s)
        self._workers = workers
        self.threads = max(1, (os.cpu_count() or 1) // workers)
        # A fork server that has imported the worker (numpy, numba, the planner) and loaded
        # the kernels' compiled code (gpso.jobs.preload: on a fork-safe threading layer) forks
        # each job: a fresh process per job as with spawn, without ~1-2 s of imports and ~1 s
        # of kernel loading per job. (Spawn where there is no fork server, on Windows.)
        self._ctx: ForkServerContext | SpawnContext = multiprocessing.get_context("spawn")
        if "forkserver" in multiprocessing.get_all_start_methods():
            self._ctx = multiprocessing.get_context("forkserver")
            multiprocessing.set_forkserver_preload(["gpso.jobs.preload"])

    @property
    def workers(self) -> int:
        return self._workers

    def start(self) -> None:
        super().start()
        # The fork server now, not with the first job: its imports and kernel loading (~3 s)
        # are over by the time the operator's first plan is asked for.
        if isinstance(self._ctx, ForkServerContext):
            multiprocessing.forkserver.ensure_running()

    def _launch(self, job_id: str) -> BaseProcess:
        p = self._ctx.Process(
            target=run_job_in_child,
            args=(job_id, self.db_url, self.threads, self.dem_folders, self.timeout_s),
            # Not daemonic: a multi-trial job starts its own process pool, which a daemonic
            # process may not. It still dies with the server (PR_SET_PDEATHSIG, _shutdown).
            daemon=False,
        )
        p.start()
        return p

    def _ended(self, handle: BaseProcess) -> tuple[str, bool] | None:
        if handle.is_alive():
            return None
        handle.join()
        code = handle.exitcode
        if code == 0:
            return "", False
        if code is not None and code < 0:
            return f"worker process killed by signal {-code}", True
        return f"worker process exited with code {code}", False

    def kill(self, job_id: str) -> bool:
        """Kill a job's worker process (tests and operators): the job is queued again once,
        then failed (Jobs.ended)."""
        p = self._handles.get(job_id)
        if p is None or p.pid is None:
            return False
        os.kill(p.pid, signal.SIGKILL)
        return True

    def _shutdown(self) -> None:
        for p in self._handles.values():
            p.kill()
            p.join(timeout=5)


class DaskRunner(Runner):
    """Runs jobs as tasks on the dask.distributed scheduler at ``address``."""

    def __init__(
        self,
        jobs: Jobs,
        address: str,
        dem_folders: list[Path],
        poll_s: float = 0.2,
        timeout_s: float = 7200.0,
    ) -> None:
        super().__init__(jobs, dem_folders, poll_s, timeout_s)
        from distributed import Client

        self.client = Client(address, timeout=30)

    @property
    def workers(self) -> int:
        """One job per worker thread of the cluster (at least one)."""
        threads: dict[str, int] = self.client.nthreads()
        return max(1, sum(threads.values()))

    def _launch(self, job_id: str) -> Any:
        return self.client.submit(
            run_job, job_id, self.db_url, 1, self.dem_folders, self.timeout_s, pure=False
        )

    def _ended(self, handle: Any) -> tuple[str, bool] | None:
        if not handle.done():
            return None
        if handle.status == "finished":
            return "", False
        return f"dask task {handle.status}: {handle.exception()!r}", False

    def _shutdown(self) -> None:
        self.client.cancel(list(self._handles.values()), force=True)
        self.client.close()
