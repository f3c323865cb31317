"""Peak resident memory of this process over a stretch of work (a bench row).

Linux keeps the process's peak resident set (``VmHWM`` in /proc/self/status) and lets the
process reset it to the current resident set (writing ``5`` to /proc/self/clear_refs, since
Linux 4.0), so each row's peak is its own, not the largest of the rows before it. Elsewhere
the peak is the process's since it started (``getrusage``), and ``Peak.own`` says so.
"""

from __future__ import annotations

import resource
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Peak", "peak_since_reset", "reset_peak"]

_STATUS = Path("/proc/self/status")
_CLEAR_REFS = Path("/proc/self/clear_refs")


@dataclass(frozen=True)
class Peak:
    """A peak resident set in MiB; ``own``: since the last ``reset_peak`` (else since start)."""

    mib: float
    own: bool


def reset_peak() -> bool:
    """Reset the process's peak resident set to what it holds now; False where it cannot be."""
    try:
        _CLEAR_REFS.write_text("5")
    except OSError:
        return False
    return True


def peak_since_reset(reset: bool) -> Peak:
    """The peak resident set since ``reset_peak`` (whose result is ``reset``), or since start."""
    if reset:
        for line in _STATUS.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return Peak(int(line.split()[1]) / 1024.0, True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux, bytes on macOS
    return Peak(peak / (1024.0**2 if sys.platform == "darwin" else 1024.0), False)
