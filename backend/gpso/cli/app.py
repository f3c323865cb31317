"""The ``gpso`` command: plan, serve, export, vehicles, upload, fly, report, schema, bench.

Errors in a scenario are printed as ``field: reason`` lines with exit code 2, never a traceback.
"""

from __future__ import annotations

import math

import typer
from rich.console import Console

__all__ = ["app", "console", "fmt", "out"]

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
console = Console(stderr=True)
out = Console()


def fmt(v: float | None, unit: str = "", digits: int = 2) -> str:
    if v is None:
        return "—"
    if not math.isfinite(v):
        return "∞"
    return f"{v:.{digits}f}{unit}"
