"""A real ``gpso serve`` process on a loopback port, for the end-to-end and browser suites."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
from pathlib import Path

import httpx

from tests.support.scenarios import REPO
from tests.support.waiting import wait_until

#: The console script: on PATH, or the checkout's .venv.
GPSO = shutil.which("gpso") or str(REPO / ".venv/bin/gpso")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``gpso serve`` on 127.0.0.1:<free port> with its own data dir; the 3-D view off unless
    ``viz`` (its internal viser server then on any free port of a private loopback address)."""

    def __init__(
        self, data_dir: Path, workers: int = 2, viz: bool = False, env: dict[str, str] | None = None
    ) -> None:
        self.data_dir, self.workers = data_dir, workers
        self.port = free_port()
        self.viz_port = 0 if viz else -1
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {**os.environ, **(env or {})}
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> Server:
        self.proc = subprocess.Popen(
            [
                GPSO,
                "serve",
                "--port",
                str(self.port),
                "--data-dir",
                str(self.data_dir),
                "--workers",
                str(self.workers),
                "--viz-port",
                str(self.viz_port),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
            env=self.env,
        )

        def healthy() -> bool:
            try:
                return httpx.get(f"{self.url}/api/health", timeout=1).status_code == 200
            except httpx.HTTPError:
                return False

        wait_until(healthy, 60, f"gpso serve coming up on {self.url}", every=0.2)
        return self

    def kill(self) -> None:
        assert self.proc is not None
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill()
