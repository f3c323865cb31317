"""Child processes that never outlive their parent.

Linux's ``PR_SET_PDEATHSIG`` asks the kernel to kill a process (SIGKILL) the moment its parent
dies: a job's worker dies with the server, a trial process with its job's worker, so that a
requeued job never runs beside an orphan of its previous attempt. Elsewhere it does nothing (the
parents still end their children on a normal stop).

A job's worker is forked by multiprocessing's fork server, so its parent is that fork server,
not the server: the fork server exits when the last holder of its "alive" pipe closes it, and
every child it forks holds a copy. ``die_with_parent`` closes the child's copy, so the fork
server ends with the server and the kernel then kills the child.
"""

from __future__ import annotations

import ctypes
import multiprocessing.forkserver
import os
import signal
import sys

__all__ = ["die_with_parent"]

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Call first thing in a child process."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    _release_fork_server()


def _release_fork_server() -> None:
    """Close a fork-server child's end of the server's "alive" pipe (multiprocessing keeps it
    in ``forkserver._forkserver._forkserver_alive_fd``, in the children it forks too; only the
    process that started the fork server knows its pid). Nothing to do in other children."""
    server = multiprocessing.forkserver._forkserver
    fd = getattr(server, "_forkserver_alive_fd", None)
    if fd is not None and getattr(server, "_forkserver_pid", None) is None:
        os.close(fd)
        server._forkserver_alive_fd = None  # type: ignore[attr-defined]
