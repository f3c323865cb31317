"""Foundations every layer may use: settings (the only reader of the environment and the owner of
every folder), the shared enumerations, the shared refusals, the numba decorator, child
processes."""
