"""The numba decorator every kernel uses, so that they all compile the same way.

- ``cache=True``: compiled code is written beside the sources; a second process loads it.
- ``nogil=True``: kernels release the GIL, so threads (and numba's prange) run them in parallel.
- ``error_model="numpy"``: IEEE semantics for division (x / 0 is ±inf or nan, as the cost terms
  want) instead of a Python ZeroDivisionError check, whose branch also stops LLVM from
  vectorising any loop containing a division.

Note: numba's cache is keyed by each function's own source file; after editing a module that a
kernel calls into, delete the ``__pycache__/*.nbi``/``*.nbc`` files (``make clean-cache``).
"""

import sys
from collections.abc import Callable
from typing import Any

from numba import njit
from numba.core.dispatcher import Dispatcher

__all__ = ["kernel", "load_cached", "parallel_kernel"]

_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


def kernel(fn: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """``@kernel`` or ``@kernel(inline=True)`` (inlined into its callers at numba IR level)."""
    options = {**_OPTIONS, **({"inline": "always"} if inline else {})}
    return njit(**options)(fn) if fn is not None else njit(**options)


def parallel_kernel(fn: Callable[..., Any]) -> Any:
    """A kernel whose ``prange`` loops run on numba's thread pool."""
    return njit(parallel=True, **_OPTIONS)(fn)


def load_cached() -> int:
    """Load the compiled code of every kernel of the imported ``gpso`` modules from numba's
    cache, running none of them; the number of compiled signatures loaded.

    For the job runner's fork server: a job forked from it then starts planning at once
    instead of spending ~1 s loading the kernels itself. Nothing is executed, so no OpenMP
    parallel region has run in the fork server, and the children may use numba's thread pool
    (GNU OpenMP cannot survive a fork after one; numba's workqueue and TBB layers are fork-safe
    anyway). Numba has no public call for "the signatures in the cache", so this reads its
    cache index; if that ever changes, it loads nothing and each job loads its kernels on first
    use, as without it."""
    loaded = 0
    seen: set[int] = set()
    for name, module in list(sys.modules.items()):
        if not name.startswith("gpso.") or module is None:
            continue
        for value in list(vars(module).values()):
            if not isinstance(value, Dispatcher) or id(value) in seen:
                continue
            seen.add(id(value))
            try:
                index = value._cache._cache_file._load_index()  # type: ignore[attr-defined]
                signatures = [key[0] for key in index]
            except Exception:  # numba's internals moved: load on first use instead
                continue
            for signature in signatures:
                value.compile(signature)
                loaded += 1
    return loaded
