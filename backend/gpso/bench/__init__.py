"""``gpso bench``: speed and plan quality measured against targets, written to
docs/benchmarks.md. Outside the runtime's import path: nothing but the CLI imports it."""
