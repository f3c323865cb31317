"""``gpso serve`` (the ground-control service) and ``gpso schema`` (the models' JSON Schema)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

import typer

from gpso.cli.app import app, console, out
from gpso.scenario import Plan, Scenario


@app.command()
def serve(
    host: Annotated[str | None, typer.Option(help="Address to bind (default 127.0.0.1).")] = None,
    port: Annotated[int | None, typer.Option(help="Port (default 8000).")] = None,
    data_dir: Annotated[Path | None, typer.Option(help="Job store and uploads.")] = None,
    workers: Annotated[int | None, typer.Option(help="Worker processes (default: cores).")] = None,
    dask: Annotated[str | None, typer.Option(help="dask.distributed scheduler address.")] = None,
    viz_port: Annotated[
        int | None, typer.Option(help="Internal 3-D view port (default 0: any free; -1: off).")
    ] = None,
) -> None:
    """Run the ground-control service: the web client at /, the REST API (/docs), the 3-D view."""
    import uvicorn
    from pydantic import ValidationError

    from gpso.api import create_app
    from gpso.core.settings import Settings

    given: dict[str, Any] = {
        "host": host,
        "port": port,
        "data_dir": data_dir,
        "workers": workers,
        "dask_scheduler": dask,
        "viz_port": viz_port,
    }
    try:
        settings = Settings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as e:
        from gpso.scenario.wording import in_words

        for err in e.errors():
            console.print(f"[red]error[/red] {in_words(err)}")
        raise typer.Exit(2) from None
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")


@app.command()
def schema(
    kind: Annotated[Literal["scenario", "plan"], typer.Argument(help="Which model.")] = "scenario",
) -> None:
    """Print the JSON Schema of the Scenario (or Plan) model."""
    model = Scenario if kind == "scenario" else Plan
    out.print_json(json.dumps(model.model_json_schema()))
