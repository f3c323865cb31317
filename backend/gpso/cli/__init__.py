"""The ``gpso`` console script (typer): one module per group of commands, each registering its
commands on ``gpso.cli.app.app``."""

from gpso.cli import benchmarks, missions, planning, serving
from gpso.cli.app import app

__all__ = ["app", "benchmarks", "missions", "planning", "serving"]
