"""The numba decorator every kernel uses, so that they all compile the same way.

- ``cache=True``: compiled code is written beside the sources; a second process loads it.
- ``nogil=True``: kernels release the GIL, so threads (and numba's prange) run them in parallel.
- ``error_model="numpy"``: IEEE semantics for division (x / 0 is ±inf or nan, as the cost terms
  want) instead of a Python ZeroDivisionError check, whose branch also stops LLVM from
  vectorising any loop containing a division.

Note: numba's cache is keyed by each function's own source file; after editing a module that a
kernel calls into, delete the ``__pycache__/*.nbi``/``*.nbc`` files (``make clean-cache``).
"""

from collections.abc import Callable
from typing import Any

from numba import njit

__all__ = ["kernel", "parallel_kernel"]

_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


def kernel(fn: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """``@kernel`` or ``@kernel(inline=True)`` (inlined into its callers at numba IR level)."""
    options = {**_OPTIONS, **({"inline": "always"} if inline else {})}
    return njit(**options)(fn) if fn is not None else njit(**options)


def parallel_kernel(fn: Callable[..., Any]) -> Any:
    """A kernel whose ``prange`` loops run on numba's thread pool."""
    return njit(parallel=True, **_OPTIONS)(fn)
