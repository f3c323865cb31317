"""What the local runner's fork server loads before it forks any job: the worker and every
kernel's compiled code (``gpso.core.jit.load_cached``), so that each job, a fresh process,
starts planning in milliseconds instead of loading its kernels for ~1 s first (a replan after
a drag shows its first plan that much sooner).

Loading a parallel kernel initialises numba's threading layer in the fork server, and GNU
OpenMP (numba's default on Linux) cannot be used in a process forked after that. The fork
server and the jobs it forks therefore use a fork-safe layer (numba's "forksafe": TBB where it
is installed, else numba's own workqueue): the same plans bit for bit; measured on diamond-s1's
quick plan, 4 % slower than OpenMP over 13 s, against the second saved at every job's start.
"""

import numba

numba.config.THREADING_LAYER = "forksafe"  # type: ignore[attr-defined]

from gpso.core.jit import load_cached  # noqa: E402  (after the threading layer is chosen)
from gpso.jobs import worker  # noqa: E402

__all__ = ["worker"]

load_cached()
