"""The ``gpso`` command: plan, serve, export, upload, schema, bench.

Errors in a scenario are printed as ``field: reason`` lines with exit code 2, never a traceback.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from gpso.catalog import ScenarioError, load_scenario
from gpso.scenario import Plan, SafetyMode, Scenario
from gpso.types import Algorithm, AltitudeFrame, Autopilot, Preset

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
console = Console(stderr=True)
out = Console()


def _load(name: str) -> tuple[Scenario, Path]:
    try:
        return load_scenario(name)
    except ScenarioError as e:
        for p in e.problems:
            console.print(f"[red]error[/red] {p}")
        raise typer.Exit(2) from None


def _fmt(v: float | None, unit: str = "", digits: int = 2) -> str:
    if v is None:
        return "—"
    if not math.isfinite(v):
        return "∞"
    return f"{v:.{digits}f}{unit}"


def summary_table(plan: Plan) -> Table:
    """Per-UAV lengths, costs and FFI, and the plan's metrics."""
    m = plan.metrics
    t = Table(title=f"{plan.scenario.name}: {plan.algorithm}, seed {plan.seed}")
    for col in ("UAV", "role", "length", "cost", "feasible", "max FFI", "BR gap"):
        t.add_column(col, justify="right" if col not in ("UAV", "role") else "left")
    for u in plan.uavs:
        t.add_row(
            u.id,
            u.role,
            _fmt(u.length_m, " m", 1),
            _fmt(u.cost, "", 2),
            "yes" if u.feasible else "[red]no[/red]",
            _fmt(max(u.ffi), "", 3),
            _gap(plan, u.id),
        )
    t.caption = (
        f"{safety_verdict(plan)}\n"
        f"total {_fmt(m.total_length_m, ' m', 1)} · min clearance "
        f"{_fmt(m.min_obstacle_clearance_m, ' m')} · min separation "
        f"{_fmt(m.min_separation_m, ' m')} · min AGL {_fmt(m.min_agl_m, ' m')} · "
        f"ε-Nash gap {_fmt(m.nash_gap)}"
        f"{_percent(m.nash_gap_relative)} · {m.evaluations:,} evaluations · {m.wall_s:.1f} s"
        + _layers(plan)
        + (f"\nBR gap: {plan.equilibrium.method}" if plan.equilibrium.method else "")
    )
    return t


def _layers(plan: Plan) -> str:
    """The largest relative gap per layer, for a hierarchy deeper than two layers."""
    layers = plan.equilibrium.layer_gaps
    if len(layers) < 2:
        return ""
    return "\nlargest gap per layer: " + ", ".join(
        f"layer {k}: {100 * v:.2f} %" for k, v in layers.items()
    )


def _percent(fraction: float | None) -> str:
    return "" if fraction is None else f" ({100 * fraction:.1f} % of that follower's cost)"


def _gap(plan: Plan, uav_id: str) -> str:
    """A follower's gap and its share of its cost, e.g. '2.41 (0.8 %)'."""
    gap = plan.equilibrium.follower_gaps.get(uav_id)
    share = plan.equilibrium.relative_gaps.get(uav_id)
    text = _fmt(gap, "", 2)
    return text if share is None else f"{text} ({100 * share:.1f} %)"


def safety_verdict(plan: Plan) -> str:
    """'field-safe', or which constraints fail and where (for the summary and the refusals)."""
    cert = plan.certificate
    if cert is None:
        return "[red]not certified[/red] (planned before safety certificates)"
    mode = (
        ""
        if cert.mode == "field"
        else " [yellow](paper mode: never flown without an override)[/yellow]"
    )
    if cert.field_safe:
        return f"[green]field-safe[/green] along the whole planned and flown trajectories{mode}"
    return "[red]NOT field-safe[/red]" + mode + ": " + "; ".join(c.message for c in cert.failures())


def _refuse_or_warn(plan: Plan, missions: list[Any], accept_risk: bool) -> None:
    """The release rule (gpso.mission.release_check): refuse with exit 2, or with
    ``--accept-risk`` go on and say what was accepted."""
    from gpso.mission import release_check
    from gpso.settings import Folders

    refusals = release_check(plan, missions, base_dir=Folders().dem_folders)
    for r in refusals:
        label = "[yellow]risk accepted[/yellow]" if accept_risk else "[red]refused[/red]"
        console.print(f"{label} {r.what}: {r.message}")
    if refusals and not accept_risk:
        console.print("nothing was written or sent; --accept-risk overrides (at your risk)")
        raise typer.Exit(2)


AcceptRisk = Annotated[
    bool,
    typer.Option(
        "--accept-risk",
        help="Go on although the plan is not certified field-safe (paper mode, or a failing "
        "margin): the reasons are printed as warnings.",
    ),
]


def _seeded(sc: Scenario, path: Path) -> Scenario:
    """``sc`` seeded with the plan.json at ``path`` (exit 2 naming the reason if it cannot be)."""
    try:
        earlier = Plan.model_validate_json(path.read_text())
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        console.print(f"[red]error[/red] --warm-start: {path} is not a plan.json ({where}: "
                      f"{first['msg']})")  # fmt: skip
        raise typer.Exit(2) from None
    except OSError as e:
        console.print(f"[red]error[/red] --warm-start: cannot read {path} ({e.strerror})")
        raise typer.Exit(2) from None
    seeded = sc.seeded_with({u.id: u.waypoints for u in earlier.uavs})
    if seeded is None:
        console.print(f"[red]error[/red] --warm-start: {path} shares no UAV with {sc.name} at "
                      f"{sc.waypoints} waypoints")  # fmt: skip
        raise typer.Exit(2)
    return seeded


@app.command()
def plan(
    scenario: Annotated[str, typer.Argument(help="Bundled scenario name or path to a JSON file.")],
    algorithm: Annotated[Algorithm, typer.Option(help="Planner.")] = "gpso",
    seed: Annotated[int | None, typer.Option(help="Seed (default: the scenario's).")] = None,
    trials: Annotated[int | None, typer.Option(help="Run this many seeds in parallel.")] = None,
    preset: Annotated[Preset | None, typer.Option(help="PSO budget preset.")] = None,
    out_path: Annotated[Path | None, typer.Option("--out", help="Write plan.json here.")] = None,
    plot: Annotated[Path | None, typer.Option(help="Write a picture of the plan (PNG).")] = None,
    safety_mode: Annotated[
        SafetyMode | None,
        typer.Option(help="Safety model (default: the scenario's; 'paper' reproduces the paper)."),
    ] = None,
    warm_start: Annotated[
        Path | None,
        typer.Option(help="Replan from an earlier plan.json: its paths seed the swarms."),
    ] = None,
) -> None:
    """Plan a scenario, with a progress bar and a summary table."""
    from gpso.planner import OuterProgress, apply_preset
    from gpso.planner import plan as run_plan

    sc, base_dir = _load(scenario)
    sc = apply_preset(sc, preset)
    if safety_mode is not None:
        sc = sc.in_safety_mode(safety_mode)
    if trials is not None:
        sc = sc.model_copy(update={"trials": trials})
    if warm_start is not None:
        sc = _seeded(sc, warm_start)
    total = sc.trials if sc.trials > 1 else sc.pso.outer.iterations + 1
    label = "trials" if sc.trials > 1 else "outer iterations"
    with Progress(
        TextColumn(f"[bold]{sc.name}[/bold] {algorithm}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[label]}"),
        TextColumn("{task.fields[costs]}"),
        TimeElapsedColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("plan", total=total, label=label, costs="")

        def progress(p: OuterProgress) -> None:
            costs = f"leader {_fmt(p.leader_cost)}"
            if p.follower_costs:
                costs += " · " + " ".join(f"{k} {_fmt(v)}" for k, v in p.follower_costs.items())
            shift = 0 if sc.trials > 1 else 1  # iterations count from 0, trials from 1
            bar.update(task, total=p.iterations + shift, completed=p.iteration + shift, costs=costs)

        try:
            result = run_plan(sc, algorithm, seed, progress, base_dir=base_dir)
        except ValueError as e:
            console.print(f"[red]error[/red] {e}")
            raise typer.Exit(2) from None
    out.print(summary_table(result))
    if result.trials:
        feasible = sum(t.feasible for t in result.trials)
        out.print(f"trials: {feasible}/{len(result.trials)} feasible")
    if out_path is not None:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        out_path.write_text(result.model_dump_json(indent=2))
        out.print(f"plan written to {out_path}")
    if plot is not None:
        from gpso.plotting import plot_plan
        from gpso.terrain import load_height_grid

        plot_plan(result, load_height_grid(sc, base_dir), plot)
        out.print(f"picture written to {plot}")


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
    from gpso.settings import Settings

    given: dict[str, Any] = {"host": host, "port": port, "data_dir": data_dir, "workers": workers,
             "dask_scheduler": dask, "viz_port": viz_port}  # fmt: skip
    try:
        settings = Settings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as e:
        for err in e.errors():
            where = ".".join(str(p) for p in err["loc"]) or "settings"
            console.print(f"[red]error[/red] {where}: {err['msg']}")
        raise typer.Exit(2) from None
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")


@app.command()
def export(
    plan_file: Annotated[Path, typer.Argument(help="A plan.json (gpso plan --out).")],
    fmt: Annotated[
        Literal["plan", "wpl", "zip"], typer.Option("--format", help="File format.")
    ] = "plan",
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the files.")] = Path("."),
    autopilot: Annotated[Autopilot, typer.Option()] = "ardupilot",
    altitude_frame: Annotated[AltitudeFrame, typer.Option()] = ("relative"),
    accept_risk: AcceptRisk = False,
) -> None:
    """Write each UAV's mission: QGroundControl .plan, QGC WPL 110 text, or a zip of both.

    Only for a plan certified field-safe, unless --accept-risk."""
    from gpso.mission import MissionSettings, build_missions, to_qgc_plan, to_wpl, zip_missions
    from gpso.settings import Folders

    try:
        plan = Plan.model_validate_json(plan_file.read_text())
    except (OSError, ValueError) as e:
        console.print(f"[red]error[/red] {plan_file}: {e}")
        raise typer.Exit(2) from None
    settings = MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame)
    missions = build_missions(plan, settings, base_dir=Folders().dem_folders)
    _refuse_or_warn(plan, missions, accept_risk)
    out_dir.mkdir(parents=True, exist_ok=True)
    for m in missions:
        for w in m.warnings:
            console.print(f"[yellow]warning[/yellow] {w}")
    if fmt == "zip":
        path = out_dir / f"{plan.scenario.name}-missions.zip"
        path.write_bytes(zip_missions(missions, settings))
        out.print(f"wrote {path}")
        return
    for m in missions:
        if fmt == "plan":
            path = out_dir / f"{m.uav_id}.plan"
            path.write_text(json.dumps(to_qgc_plan(m, settings), indent=2))
        else:
            path = out_dir / f"{m.uav_id}.waypoints"
            path.write_text(to_wpl(m))
        out.print(f"wrote {path} ({len(m.items)} items)")


@app.command()
def vehicles(
    vehicle: Annotated[
        list[str], typer.Option(help="UAV=CONNECTION@SYSID, e.g. leader=udpout:127.0.0.1:14551@1")
    ],
    listen: Annotated[float, typer.Option(help="Seconds to listen to each link.")] = 3.0,
) -> None:
    """Which vehicles answer, and whether each is ready for an upload (exit 1 if one is not)."""
    from gpso.mavlink import Vehicle
    from gpso.probe import probe_all

    try:
        fleet = [Vehicle.parse(v) for v in vehicle]
    except ValueError as e:
        console.print(f"[red]error[/red] {e}")
        raise typer.Exit(2) from None
    t = Table(title="Vehicles")
    for col in ("UAV", "system", "autopilot", "type", "armed", "GPS", "home", "battery", "ready"):
        t.add_column(col)
    states = probe_all(fleet, listen)
    for s in states:
        gps = "—" if s.gps_fix is None else f"fix {s.gps_fix}, {s.satellites} sats"
        battery = "—" if s.battery_percent is None else f"{s.battery_percent} %"
        ready = "[green]ready[/green]" if s.ready else "[red]not ready[/red]"
        t.add_row(s.uav_id, str(s.system_id), s.autopilot or "—", s.vehicle_type or "—",
                  _yes(s.armed), gps, _yes(s.home_set), battery, ready)  # fmt: skip
    out.print(t)
    for s in states:
        for p in s.problems:
            console.print(f"[red]{s.uav_id}[/red] {p}", soft_wrap=True)
    if not all(s.ready for s in states):
        raise typer.Exit(1)


def _yes(v: bool | None) -> str:
    return "—" if v is None else ("yes" if v else "no")


@app.command()
def upload(
    plan_file: Annotated[Path, typer.Argument(help="A plan.json (gpso plan --out).")],
    vehicle: Annotated[
        list[str], typer.Option(help="UAV=CONNECTION@SYSID, e.g. leader=udpout:127.0.0.1:14551@1")
    ],
    dry_run: Annotated[bool, typer.Option(help="Print the items; send nothing.")] = False,
    autopilot: Annotated[Autopilot, typer.Option()] = "ardupilot",
    altitude_frame: Annotated[
        AltitudeFrame,
        typer.Option(
            help="relative: above each UAV's start; terrain: above the ground (the "
            "autopilot's own terrain data between waypoints); amsl. As gpso export."
        ),
    ] = "relative",
    heartbeat_timeout: Annotated[float, typer.Option(help="Seconds to wait for a vehicle.")] = 5.0,
    accept_risk: AcceptRisk = False,
) -> None:
    """Upload every UAV's mission to its vehicle at once, and verify it by reading it back.

    Only for a plan certified field-safe, unless --accept-risk."""
    from rich.live import Live

    from gpso.fleet import FleetUpload, UploadState
    from gpso.mavlink import Timeouts, Vehicle, preflight
    from gpso.mission import MissionSettings, build_missions
    from gpso.settings import Folders

    try:
        plan = Plan.model_validate_json(plan_file.read_text())
        vehicles = [Vehicle.parse(v) for v in vehicle]
    except (OSError, ValueError) as e:
        console.print(f"[red]error[/red] {e}")
        raise typer.Exit(2) from None
    problems = preflight(plan, vehicles)
    if problems:
        for p in problems:
            console.print(f"[red]refused[/red] {p}")
        raise typer.Exit(2)
    ms = MissionSettings(autopilot=autopilot, altitude_frame=altitude_frame)
    missions = build_missions(plan, ms, base_dir=Folders().dem_folders)
    _refuse_or_warn(plan, missions, accept_risk)
    if dry_run:
        for m in missions:
            t = Table(title=f"{m.uav_id}: {len(m.items)} items")
            for col in ("seq", "frame", "command", "p1", "p2", "lat", "lon", "alt"):
                t.add_column(col, justify="right")
            for it in m.items:
                t.add_row(str(it.seq), str(it.frame), str(it.command), f"{it.param1:g}",
                          f"{it.param2:.3f}", f"{it.lat_deg:.7f}", f"{it.lon_deg:.7f}",
                          f"{it.alt_m:.2f}")  # fmt: skip
            out.print(t)
        return
    labels = {"verified": "[green]verified[/green]", "failed": "[red]failed[/red]",
              "unknown": "[yellow]unknown[/yellow]"}  # fmt: skip

    def table(state: UploadState) -> Table:
        t = Table(title="Upload to the fleet")
        for col in ("UAV", "items", "status"):
            t.add_column(col)
        for d in state.drones:
            t.add_row(d.uav_id, f"{d.sent}/{d.total}",
                      f"{labels.get(d.status, d.status)} {d.message}".strip())  # fmt: skip
        return t

    upload = FleetUpload(plan_file.name, vehicles, missions, [])
    with Live(table(upload.state), console=out, refresh_per_second=8) as live:
        upload.on_change = lambda state: live.update(table(state))
        final = upload.run(Timeouts(heartbeat_s=heartbeat_timeout))
    for d in final.drones:
        for w in d.warnings:
            console.print(f"[yellow]warning[/yellow] {w}")
    if any(d.status != "verified" for d in final.drones):
        raise typer.Exit(1)


@app.command()
def schema(
    kind: Annotated[Literal["scenario", "plan"], typer.Argument(help="Which model.")] = "scenario",
) -> None:
    """Print the JSON Schema of the Scenario (or Plan) model."""
    model = Scenario if kind == "scenario" else Plan
    out.print_json(json.dumps(model.model_json_schema()))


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
    from gpso.bench import run_benchmarks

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


if __name__ == "__main__":  # pragma: no cover
    app()
