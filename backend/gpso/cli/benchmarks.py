"""``gpso bench``: the benchmarks (gpso.bench), written to docs/benchmarks.md."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpso.cli.app import app, out
from gpso.core.types import Preset


@app.command()
def bench(
    out_path: Annotated[Path, typer.Option("--out", help="Markdown report.")] = Path(
        "docs/benchmarks.md"
    ),
    only: Annotated[
        str,
        typer.Option(
            help="Comma-separated sections: compile,a,b,c,d,e,f,field,equilibrium,quality."
        ),
    ] = "compile,a,b,c,d,e,f,field,equilibrium,quality",
    seeds: Annotated[int, typer.Option(help="Seeds per budget in (c).")] = 5,
    quality_trials: Annotated[
        int, typer.Option(help="Triangle seeds in the quality check and the equilibrium section.")
    ] = 35,
    quality_preset: Annotated[Preset, typer.Option(help="Budget of the quality check.")] = (
        "paper"
    ),
    equilibrium_preset: Annotated[
        Preset, typer.Option(help="Budget of the equilibrium section (10 seeds per diamond).")
    ] = "quick",
    time_limit_min: Annotated[
        float | None,
        typer.Option(
            min=0.0,
            help="Start no new seed of the equilibrium section after this many minutes (its "
            "seeds are kept in docs/bench-data/; the same command continues with the rest).",
        ),
    ] = None,
) -> None:
    """Run the benchmarks (paper-scale by default: long) and write the report."""
    from gpso.bench.run import run_benchmarks

    run_benchmarks(
        out_path,
        only=[s.strip() for s in only.split(",") if s.strip()],
        seeds=seeds,
        quality_trials=quality_trials,
        quality_preset=quality_preset,
        equilibrium_preset=equilibrium_preset,
        time_limit_s=None if time_limit_min is None else 60.0 * time_limit_min,
        console=out,
    )
