"""The ``gpso`` console script (typer): one module per group of commands, each registering its
commands on ``gpso.cli.app.app``."""

from gpso.cli import benchmarks, flying, missions, planning, serving
from gpso.cli.app import app

__all__ = ["app", "benchmarks", "flying", "missions", "planning", "serving"]
