"""``gpso bench``: speed and plan quality, measured, with ratios to targets; writes a report.

Sections (docs/benchmarks.md explains each):
  a: follower-cost evaluations per second on one core (diamond-s1), beside the time of the
     transcendental calls each evaluation makes (libm and inlined);
  b: the paper-scale budget end to end on all cores (triangle, diamond-s1);
  c: the quick preset against the paper budget: median final leader cost and evaluations;
  d: the authors' single-UAV SPSO problem (500 x 200) against their ~7 ms per evaluation;
  e: replanning after one obstacle moves by 20 m (diamonds, quick): seeded with the plan
     before the move against a fresh plan, time to the first field-safe plan and to within
     1 % of the fresh plan's cost;
  f: time and quality against the formation's size (V of 3 … 32 UAVs) and depth (a three-layer
     formation of 7 beside a flat one), with the growth of the time per doubling;
  field: field mode (the default safety model) against the paper's on the same budgets;
  quality: feasibility over many seeds (triangle), GPSO against the rigid body (diamonds), in
     the paper's model and in field mode;
  compile: numba's compile time, and that a second process loads the cache instead.
Timing lives here, never in tests.
"""

from __future__ import annotations

import platform
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from rich.console import Console

from gpso.bench.authors import bench_authors_spso
from gpso.bench.budgets import bench_paper_scale, bench_quick_vs_paper
from gpso.bench.compilation import bench_compile
from gpso.bench.equilibrium import bench_equilibrium
from gpso.bench.evaluations import bench_eval_rate
from gpso.bench.field import bench_field_mode, bench_field_quality
from gpso.bench.formation_size import bench_formation_size
from gpso.bench.plans import compile_planner
from gpso.bench.quality import bench_quality
from gpso.bench.replanning import bench_replanning
from gpso.bench.report import (
    MARK,
    ORDER,
    REPORT,
    Section,
    cpu_ticks,
    existing_sections,
    joined,
    machine,
    section_key,
    stolen_share,
)
from gpso.bench.timing import speed_gauge
from gpso.core.settings import Folders
from gpso.core.types import Preset
from gpso.scenario import Plan

__all__ = ["run_benchmarks"]


def run_benchmarks(
    out: Path,
    *,
    only: list[str],
    seeds: int = 5,
    quality_trials: int = 35,
    quality_preset: Preset = "paper",
    equilibrium_preset: Preset = "quick",
    time_limit_s: float | None = None,
    console: Console | None = None,
) -> Path:
    """Run the chosen sections, print each, and write them into the markdown report ``out``.

    Sections not run this time keep their text from the previous report; each section names
    the command and the date of the run that produced it.
    """
    console = console or Console()
    command = " ".join(["gpso", *sys.argv[1:]]) if sys.argv[1:] else "gpso bench"
    sections = existing_sections(out)
    plans: dict[str, Plan] = {}
    runners: dict[str, Callable[[], Section]] = {
        "compile": bench_compile,
        "a": bench_eval_rate,
        "c": lambda: bench_quick_vs_paper(seeds, plans),
        "d": lambda: bench_authors_spso(Folders().authors_spso_dir),
        "e": bench_replanning,
        "f": bench_formation_size,
        "field": lambda: joined(bench_field_mode(), bench_field_quality()),
        "equilibrium": lambda: bench_equilibrium(
            equilibrium_preset,
            quality_trials,
            10,
            out.parent / "figures" / f"equilibrium-gaps-{equilibrium_preset}.png",
            out.parent / "bench-data" / f"equilibrium-{equilibrium_preset}.json",
            time_limit_s,
        ),
        "quality": lambda: bench_quality(
            quality_trials,
            quality_preset,
            out.parent / "figures" / f"fig7-triangle-trials-{quality_preset}.png",
        ),
    }
    if set(only) - {"compile"}:
        compile_planner()
    for key in ORDER:
        if key not in only:
            continue
        started, ticks, gauge = time.perf_counter(), cpu_ticks(), speed_gauge()
        if key == "b":
            section, found = bench_paper_scale(["triangle", "diamond-s1"])
            plans.update(found)
        else:
            section = runners[key]()
        console.print(section.table())
        for n in section.notes:
            console.print(n)
        section.notes.append(
            f"Run: `{command}` on {datetime.now(UTC):%Y-%m-%d %H:%M} UTC "
            f"({time.perf_counter() - started:.0f} s{stolen_share(ticks)}; speed gauge "
            f"{gauge} before, {speed_gauge()} after), Linux "
            f"{platform.release()}."
        )
        sections[section_key(key, equilibrium_preset)] = "\n" + section.markdown()
    header = [
        "# Benchmarks",
        "",
        f"Machine: {machine()}.",
        "",
        "Regenerate with `make bench` (every section, about 1.5 h on 2 cores) or "
        "`gpso bench --only a,d` for a part; a partial run updates only its sections.",
        "",
    ]
    body = "".join(MARK.format(k) + sections[k] for k in REPORT if k in sections)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(header) + "\n" + body)
    console.print(f"report written to {out}")
    return out
