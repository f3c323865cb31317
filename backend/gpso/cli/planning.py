"""``gpso plan``: plan a scenario with a progress bar, a summary table and, on request, the
plan.json and its picture."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from gpso.cli.app import app, console, fmt, out
from gpso.core.types import Algorithm, Preset
from gpso.scenario import Plan, SafetyMode, Scenario
from gpso.scenario.problems import ScenarioError
from gpso.terrain.validation import load_scenario

__all__ = ["safety_verdict", "summary_table"]


def _load(name: str) -> tuple[Scenario, Path]:
    try:
        return load_scenario(name)
    except ScenarioError as e:
        for p in e.problems:
            console.print(f"[red]error[/red] {p}")
        raise typer.Exit(2) from None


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
            fmt(u.length_m, " m", 1),
            fmt(u.cost, "", 2),
            "yes" if u.feasible else "[red]no[/red]",
            fmt(max(u.ffi), "", 3),
            _gap(plan, u.id),
        )
    t.caption = (
        f"{safety_verdict(plan)}\n"
        f"total {fmt(m.total_length_m, ' m', 1)} · min clearance "
        f"{fmt(m.min_obstacle_clearance_m, ' m')} · min separation "
        f"{fmt(m.min_separation_m, ' m')} · min AGL {fmt(m.min_agl_m, ' m')} · "
        f"ε-Nash gap {fmt(m.nash_gap)}"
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
    text = fmt(gap, "", 2)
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
        tolerates = "" if cert.robustness is None else f"; {cert.robustness.in_words()}"
        return (
            f"[green]field-safe[/green] along the whole planned and flown trajectories{mode}"
            f"{tolerates}"
        )
    return "[red]NOT field-safe[/red]" + mode + ": " + "; ".join(c.message for c in cert.failures())


def _seeded(sc: Scenario, path: Path) -> Scenario:
    """``sc`` seeded with the plan.json at ``path`` (exit 2 naming the reason if it cannot be)."""
    try:
        earlier = Plan.model_validate_json(path.read_text())
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        console.print(
            f"[red]error[/red] --warm-start: {path} is not a plan.json ({where}: {first['msg']})"
        )
        raise typer.Exit(2) from None
    except OSError as e:
        console.print(f"[red]error[/red] --warm-start: cannot read {path} ({e.strerror})")
        raise typer.Exit(2) from None
    seeded = sc.seeded_with({u.id: u.waypoints for u in earlier.uavs})
    if seeded is None:
        console.print(
            f"[red]error[/red] --warm-start: {path} shares no UAV with {sc.name} at "
            f"{sc.waypoints} waypoints"
        )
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
            costs = f"leader {fmt(p.leader_cost)}"
            if p.follower_costs:
                costs += " · " + " ".join(f"{k} {fmt(v)}" for k, v in p.follower_costs.items())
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
        from gpso.terrain import load_height_grid
        from gpso.viz.plots import plot_plan

        plot_plan(result, load_height_grid(sc, base_dir), plot)
        out.print(f"picture written to {plot}")
