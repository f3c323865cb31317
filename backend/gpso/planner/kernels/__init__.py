"""Numba kernels of the planner: pure functions over arrays, no Python objects, no I/O.

All are compiled by ``gpso.core.jit.kernel`` (cached, GIL released, IEEE division); the loops over a
swarm's particles are innermost and branch-free so that they vectorise.
"""
