"""The job store on a real PostgreSQL server (a throw-away cluster started by the test)."""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from gpso.core.settings import Settings
from gpso.jobs.service import Jobs
from gpso.scenario import Plan
from gpso.store import JobRow, Store
from gpso.terrain.validation import load_scenario
from tests.support.api import api_client, wait_for
from tests.support.queue import assert_fifo_and_exact_limit
from tests.support.scenarios import small_triangle


def _pg_bin(name: str) -> str | None:
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}")) or [shutil.which(name) or ""]
    return found[-1] or None


def _run_as_postgres(cmd: list[str], check: bool = True) -> None:
    """PostgreSQL refuses to run as root, which .ci/run is: run it as the postgres user."""
    full = ["runuser", "-u", "postgres", "--", *cmd] if os.geteuid() == 0 else cmd
    r = subprocess.run(full, capture_output=True, text=True, cwd="/")
    if check and r.returncode != 0:
        raise AssertionError(f"{' '.join(full)} failed: {r.stdout}\n{r.stderr}")


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    initdb, pg_ctl = _pg_bin("initdb"), _pg_bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        pytest.fail(
            "PostgreSQL server binaries are missing: .ci/run installs them (apt postgresql)"
        )
    # Not under pytest's tmp dir: its folders are private to root, and the server runs as the
    # postgres user.
    base = Path(tempfile.mkdtemp(prefix="gpso-pg-"))
    data = base / "data"
    if os.geteuid() == 0:
        shutil.chown(base, "postgres")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    _run_as_postgres([initdb, "-D", str(data), "-U", "gpso", "--auth=trust"])
    opts = f"-p {port} -k {base} -c listen_addresses=127.0.0.1"
    start = [pg_ctl, "-D", str(data), "-o", opts, "-w", "-l", str(base / "log"), "start"]
    _run_as_postgres(start)
    try:
        yield f"postgresql+psycopg://gpso@127.0.0.1:{port}/postgres"
    finally:
        _run_as_postgres([pg_ctl, "-D", str(data), "-m", "immediate", "stop"], check=False)
        shutil.rmtree(base, ignore_errors=True)


def test_jobs_on_postgresql(postgres_url: str, tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "data", workers=2, database_url=postgres_url)
    with api_client(settings) as client:
        assert {s["id"] for s in client.get("/api/scenarios").json()} >= {"triangle"}
        job = client.post("/api/jobs", json={"scenario": small_triangle()}).json()
        done = wait_for(client, job["id"])
        assert done["status"] == "done", done["error"]
        assert done["created_at"].endswith("Z") or "+00:00" in done["created_at"]
        plan = Plan.model_validate_json(client.get(f"/api/jobs/{job['id']}/plan").content)
        assert plan.feasible
        slow = small_triangle(particles=60, iterations=1000)
        victim = client.post("/api/jobs", json={"scenario": slow}).json()
        client.post(f"/api/jobs/{victim['id']}/cancel")
        assert wait_for(client, victim["id"])["status"] == "cancelled"


def test_concurrent_submissions_on_postgresql(postgres_url: str) -> None:
    """The queue lock is the queue row FOR UPDATE here: the limit and FIFO hold as on SQLite."""
    store = Store(postgres_url)
    try:
        with store.session() as s:  # the module's other test left its jobs
            s.query(JobRow).delete()
        assert_fifo_and_exact_limit(store, load_scenario("triangle")[0])
    finally:
        store.dispose()


def test_a_cancel_racing_the_claim_is_never_lost_on_postgresql(postgres_url: str) -> None:
    """Under READ COMMITTED a cancel that read "queued" while the dispatcher was claiming the
    job used to write "cancelled" over "running" (the worker ran on, unflagged, to "done"). A
    cancel waits for the queue lock, as the claim holds it: it sees the job running and flags
    it, so the worker stops."""
    store = Store(postgres_url)
    try:
        jobs = Jobs(store)
        job_id = jobs.submit(load_scenario("triangle")[0], "triangle", ["gpso"])[0].id
        with store.locked() as s:  # the dispatcher's claim, caught half-way
            row = s.get(JobRow, job_id)
            assert row is not None and row.status == "queued"
            row.status = "running"
            s.flush()
            cancel = threading.Thread(target=jobs.cancel, args=(job_id,))
            cancel.start()
            cancel.join(0.5)
            assert cancel.is_alive()  # waiting for the claim to commit
        cancel.join(10)
        with store.session() as s:
            row = s.get(JobRow, job_id)
            assert row is not None
            assert (row.status, row.cancel_requested) == ("running", True)
    finally:
        store.dispose()
