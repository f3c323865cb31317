"""Numba kernels of the planner: pure functions over arrays, no Python objects, no I/O.

All are ``@njit(cache=True, nogil=True)``; the compiled code is cached beside the sources so a
second process does not recompile.
"""
