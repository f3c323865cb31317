"""Child processes that never outlive their parent.

Linux's ``PR_SET_PDEATHSIG`` asks the kernel to kill a process (SIGKILL) the moment its parent
dies: a job's worker dies with the server, a trial process with its job's worker, so that a
requeued job never runs beside an orphan of its previous attempt. Elsewhere it does nothing (the
parents still end their children on a normal stop).
"""

from __future__ import annotations

import ctypes
import signal
import sys

__all__ = ["die_with_parent"]

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Call first thing in a child process."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
