"""One way to wait in a test: poll a predicate until it holds or a deadline passes, never a fixed
sleep (a fixed sleep is too short on a loaded machine and too long everywhere else)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

__all__ = ["wait_until"]

T = TypeVar("T")


def wait_until(
    predicate: Callable[[], T | None],
    timeout: float,
    what: str = "the condition",
    every: float = 0.05,
) -> T:
    """The first truthy value of ``predicate()``, polled every ``every`` seconds; an
    AssertionError naming ``what`` after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} did not happen within {timeout:g} s")
        time.sleep(every)
