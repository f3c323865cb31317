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

import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numba
import numpy as np
from rich.console import Console
from rich.table import Table

from gpso.authors_spso import octave_available, run_authors_spso
from gpso.catalog import load_scenario
from gpso.formations import v_formation
from gpso.jit import kernel
from gpso.planner import PRESETS, OuterProgress, apply_preset, plan
from gpso.planner.equilibrium import GAP_METHOD, REFINE_TOLERANCE
from gpso.planner.game import best_response
from gpso.planner.kernels.nash import score_swarm, scratch
from gpso.planner.kernels.trig import atan2, sincos
from gpso.planner.problem import build_problem
from gpso.plotting import plot_gap_histograms, plot_plan
from gpso.runstore import RunStore, plan_fingerprint
from gpso.scenario import Plan, PsoSettings, SafetyMode, Scenario, SwarmSettings
from gpso.settings import Folders
from gpso.terrain import load_height_grid
from gpso.types import Algorithm, Preset

__all__ = ["run_benchmarks"]

#: µs per follower evaluation on one core: the paper model's, and field mode's with its
#: continuous checks (issue #9).
TARGET_US_PER_EVAL: dict[SafetyMode, float] = {"paper": 0.4, "field": 0.5}
TARGET_PAPER_S = {"triangle": 90.0, "diamond-s1": 180.0}


@dataclass
class Section:
    """One section of the report: a title, a markdown table and notes."""

    title: str
    header: list[str]
    rows: list[list[str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        lines = [f"## {self.title}", ""]
        lines.append("| " + " | ".join(self.header) + " |")
        lines.append("|" + "---|" * len(self.header))
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        lines += [""] + [f"{n}" for n in self.notes] + [""]
        return "\n".join(lines)

    def table(self) -> Table:
        t = Table(title=self.title)
        for h in self.header:
            t.add_column(h)
        for r in self.rows:
            t.add_row(*r)
        return t


# ----------------------------------------------------------------------------- (a)
@kernel
def _transcendentals(x, libm, out):  # type: ignore[no-untyped-def]
    """The transcendental calls of one follower evaluation (K = 10): 20 sin/cos pairs and
    21 atan2, for every column of x (24, N), particles innermost as in the real kernels."""
    N = x.shape[1]
    for i in range(N):
        out[i] = 0.0
    for k in range(10):
        a = x[k]
        b = x[k + 1]
        for i in range(N):
            if libm:
                out[i] += np.sin(a[i]) + np.cos(a[i]) + np.sin(b[i]) + np.cos(b[i])
            else:
                s1, c1 = sincos(a[i])
                s2, c2 = sincos(b[i])
                out[i] += s1 + c1 + s2 + c2
    for k in range(21):
        a = x[k]
        b = x[k + 1]
        for i in range(N):
            out[i] += np.arctan2(a[i], b[i]) if libm else atan2(a[i], b[i])


def _per_eval_us(fn: Callable[[], object], evaluations: int, repeats: int = 15) -> float:
    """µs per evaluation of the fastest of ``repeats`` runs of ``fn`` (after one warm-up):
    interference only ever adds time, so the fastest run is the code's own speed (as
    ``timeit`` advises)."""
    fn()
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best / evaluations * 1e6


def _floor_us(libm: bool, particles: int = 150) -> float:
    """µs per evaluation of the transcendental calls alone of one follower evaluation."""
    cols = np.random.default_rng(0).uniform(-1.0, 1.0, (24, particles))
    acc = np.empty(particles)
    return _per_eval_us(lambda: [_transcendentals(cols, libm, acc) for _ in range(200)],
                        200 * particles)  # fmt: skip


def _speed_gauge() -> str:
    """The libm floor of (a), pure arithmetic, as a gauge of the machine's own speed at this
    moment: its host can slow it by half with no steal reported. Read on one core, then on
    every core at once (the slowest core's reading): a host that loads this machine's other
    core slows the plans, which use them all, and shows only in the second reading."""
    one = _floor_us(True)
    with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
        every = max(pool.map(lambda _: _floor_us(True), range(os.cpu_count() or 1)))
    return f"{one:.2f} µs (one core), {every:.2f} (every core)"


def _eval_rates(mode: SafetyMode, particles: int, iterations: int) -> tuple[float, float]:
    """µs per evaluation of one follower swarm of diamond-s1 on one core (with the swarm update,
    and the evaluation alone: every constraint checked for every particle)."""
    sc, base = load_scenario("diamond-s1")
    sc = sc.in_safety_mode(mode)
    prob = build_problem(sc, load_height_grid(sc, base))
    P, u = prob.arrays, 1
    pts, gnd = prob.decode_all(prob.straight)
    ref = prob.straight[u].copy()
    x = prob.straight.copy()
    swarm_settings = SwarmSettings(particles=particles, iterations=iterations)

    def swarm() -> None:
        # The planner's own inner-loop kernel with one player (f1) and everyone else fixed.
        best_response(prob, u, x, swarm_settings, seed=3)

    def evaluate_only() -> None:
        cost = np.empty(particles)
        work = scratch(P, particles)
        pos = np.repeat(ref[:, None], particles, axis=1)
        exact = np.full(particles, np.inf)
        for _ in range(iterations):
            score_swarm(P, u, pos, pts, gnd, exact, cost, work)

    n_evals = particles * (iterations + 1) + 1
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _per_eval_us(swarm, n_evals), _per_eval_us(evaluate_only, particles * iterations)
    finally:
        numba.set_num_threads(previous)


def bench_eval_rate(particles: int = 150, iterations: int = 100) -> Section:
    """(a): one follower swarm of diamond-s1 on one core, the others on straight lines, in the
    paper's safety model and in field mode (continuous separation and terrain checks)."""
    full, cost_only = _eval_rates("paper", particles, iterations)
    field_full, field_only = _eval_rates("field", particles, iterations)
    floor_libm, floor_poly = _floor_us(True, particles), _floor_us(False, particles)
    s = Section(
        "(a) Follower-cost evaluations on one core (diamond-s1, f1)",
        ["measure", "µs / evaluation", "evaluations / s / core", "target (µs)", "ratio"],
    )
    rows: tuple[tuple[str, float, SafetyMode | None], ...] = (
        ("paper model: evaluation + swarm update", full, "paper"),
        ("paper model: evaluation only (decode + J1..J5)", cost_only, None),
        ("field mode: evaluation + swarm update", field_full, "field"),
        ("field mode: evaluation only, every check for every particle", field_only, None),
        ("transcendentals alone, libm (20 sin/cos pairs, 21 atan2)", floor_libm, None),
        ("transcendentals alone, inlined polynomials (kernels/trig.py)", floor_poly, None),
    )
    for name, us, mode in rows:
        target = TARGET_US_PER_EVAL[mode] if mode else None
        s.rows.append([
            name, f"{us:.3f}", f"{1e6 / us:,.0f}", f"{target:.1f}" if target else "—",
            f"{us / target:.2f}×" if target else "—",
        ])  # fmt: skip
    s.notes.append(
        f"One swarm of {particles} particles, {iterations} iterations, K = 10, 4 UAVs, "
        "4 cylinders, bilinear DEM; numba threads = 1. The last two rows are the compute floor "
        "counted for that evaluation: the time of its transcendental calls alone. Field mode "
        f"costs {field_full / full:.2f}× the paper model's evaluation with the swarm update "
        "(J5 and the field checks run only for particles that J1..J4 leave below their "
        "personal best; the terrain check clears a gathered swarm against bounds its "
        "particles share, and stops once a particle cannot beat its best; the last field row "
        f"checks every one). Targets: {TARGET_US_PER_EVAL['paper']} µs for the paper model, "
        f"{TARGET_US_PER_EVAL['field']} µs for field mode with its continuous checks "
        "(issue #9). Each row is the fastest of 15 runs. This machine's "
        "speed varies with its host: the libm row, pure arithmetic, reads about 0.47 µs when "
        "it is quiet (the speed gauge of every section's Run line, read on one core and on "
        "every core at once: the plans use both, and the host may load only the second)."
    )
    return s


# ----------------------------------------------------------------------------- (b), (c)
def _timed_plan(
    name: str,
    preset: Preset | None,
    seed: int,
    algorithm: Algorithm = "gpso",
    mode: SafetyMode = "paper",
) -> Plan:
    """A bundled scenario planned in ``mode``: the reproduction rows use the paper's model."""
    sc, base = load_scenario(name)
    sc = apply_preset(sc, preset).in_safety_mode(mode)
    return plan(sc, algorithm, seed, base_dir=base)


def bench_paper_scale(names: list[str]) -> tuple[Section, dict[str, Plan]]:
    """(b): the paper's budget (150 x 100 in both loops) end to end on every core."""
    s = Section(
        "(b) Paper-scale budget end to end (150 × 100 outer, 150 × 100 inner, all cores)",
        ["scenario", "wall (s)", "target (s)", "ratio", "evaluations", "µs / eval (wall)",
         "feasible", "leader cost"],
    )  # fmt: skip
    plans = {}
    for name in names:
        p = _timed_plan(name, "paper", 0)
        plans[name] = p
        m = p.metrics
        s.rows.append([
            name, f"{m.wall_s:.1f}", f"{TARGET_PAPER_S[name]:.0f}",
            f"{m.wall_s / TARGET_PAPER_S[name]:.2f}×", f"{m.evaluations:,}",
            f"{m.wall_s / m.evaluations * 1e6:.3f}", str(p.feasible), f"{p.root.cost:.2f}",
        ])  # fmt: skip
    s.notes.append(
        f"{os.cpu_count()} cores; seed 0. The leader's particles that their own terms already "
        "put at or above their personal best have no followers' game played (exact: the same "
        'plans; docs/interpretation.md, "Games the leader skips").'
    )
    return s, plans


def bench_quick_vs_paper(seeds: int, reuse: dict[str, Plan]) -> Section:
    """(c): median final leader cost of the quick preset against the paper budget."""
    s = Section(
        "(c) Equal quality for a fraction of the work (triangle)",
        ["budget", "seeds", "median leader cost", "median evaluations", "work vs paper",
         "cost vs paper"],
    )  # fmt: skip
    results: dict[str, list[Plan]] = {}
    for preset in ("paper", "quick"):
        runs = []
        for seed in range(seeds):
            cached = reuse.get("triangle") if preset == "paper" and seed == 0 else None
            runs.append(cached or _timed_plan("triangle", preset, seed))
        results[preset] = runs
    paper_cost = statistics.median(p.root.cost for p in results["paper"])
    paper_work = statistics.median(p.metrics.evaluations for p in results["paper"])
    for preset, runs in results.items():
        cost = statistics.median(p.root.cost for p in runs)
        work = statistics.median(p.metrics.evaluations for p in runs)
        s.rows.append([
            preset, str(len(runs)), f"{cost:.2f}", f"{work:,.0f}",
            f"{work / paper_work:.3f}", f"{(cost / paper_cost - 1) * 100:+.2f} %",
        ])  # fmt: skip
    s.notes.append(
        "Target: the quick preset within 1 % of the paper-scale median with ≤ 10 % of its "
        "evaluations. Quick = warm-started inner games of 40 × 60 that stop after 8 iterations "
        "without improvement, a 150 × 67 outer loop with patience 20 (gpso.planner.presets)."
    )
    return s


# ----------------------------------------------------------------------------- field
def bench_field_mode() -> Section:
    """Field mode (the default) against the paper's model: the same budgets, both models."""
    s = Section(
        "Field mode (separation and terrain along the segments, hard d_s) vs the paper's model",
        ["scenario", "budget", "paper model (s)", "field mode (s)", "field / paper",
         "target (s)", "met", "field-safe", "field length (m)"],
    )  # fmt: skip
    rows: tuple[tuple[str, Preset, float], ...] = (
        ("triangle", "paper", 90.0), ("diamond-s1", "paper", 180.0), ("diamond-s1", "quick", 10.0)
    )  # fmt: skip
    for name, preset, target in rows:
        paper_plan = _timed_plan(name, preset, 0, mode="paper")
        field_plan = _timed_plan(name, preset, 0, mode="field")
        pw, fw = paper_plan.metrics.wall_s, field_plan.metrics.wall_s
        safe = field_plan.certificate is not None and field_plan.certificate.field_safe
        s.rows.append([
            name, preset, f"{pw:.1f}", f"{fw:.1f}", f"{fw / pw:.2f}×", f"{target:.0f}",
            "yes" if fw <= target else "no", str(safe), f"{field_plan.metrics.total_length_m:.1f}",
        ])  # fmt: skip
    s.notes.append(
        f"{os.cpu_count()} cores; seed 0. The time targets are issue #9's, set on the machine of "
        "the earlier (b) runs; the paper-model column is this machine's baseline."
    )
    return s


def bench_field_quality(preset: Preset = "quick", seeds: int = 5) -> Section:
    """Field mode on the diamonds: length against the straight lines and the rigid body, for
    every seed (issue #9 asks it of every plan the default mode returns, not of the best)."""
    s = Section(
        f"Field mode on the diamonds ({preset} budget, seeds 0–{seeds - 1})",
        ["scenario", "GPSO, best / worst seed (m)", "rigid (m)", "straight lines (m)",
         "GPSO vs straight, best / worst", "target (every seed)", "met", "field-safe GPSO / rigid"],
    )  # fmt: skip
    for name in ("diamond-s1", "diamond-s2"):
        plans = [_timed_plan(name, preset, seed, mode="field") for seed in range(seeds)]
        lengths = sorted(p.metrics.total_length_m for p in plans)
        r = _timed_plan(name, preset, 0, "rigid", mode="field")
        lr = r.metrics.total_length_m
        straight = sum(
            float(np.linalg.norm(np.subtract(u.target, u.start))) for u in plans[0].scenario.uavs
        )
        narrow = name == "diamond-s2"
        target = "≤ +6 % of straight" + (", ≥ 10 % shorter than rigid" if narrow else "")
        worst = lengths[-1]
        met = (all(p.feasible for p in plans) and worst <= 1.06 * straight
               and (not narrow or worst <= 0.9 * lr))  # fmt: skip
        over = [(v / straight - 1) * 100 for v in (lengths[0], worst)]
        s.rows.append([
            name, f"{lengths[0]:.1f} / {worst:.1f}", f"{lr:.1f}", f"{straight:.1f}",
            f"{over[0]:+.1f} % / {over[1]:+.1f} %", target, "yes" if met else "no",
            f"{sum(p.feasible for p in plans)}/{seeds} / {r.feasible}",
        ])  # fmt: skip
        longer = [f"seed {p.seed}: {p.metrics.total_length_m:.1f} m" for p in plans
                  if p.metrics.total_length_m > 1.06 * straight]  # fmt: skip
        if longer:
            s.notes.append(f"{name}, longer than +6 %: " + ", ".join(longer) + ".")
    s.notes.append("d_s = 5 m hard; the rigid body's obstacles are inflated by its radius.")
    return s


# ----------------------------------------------------------------------------- (d)
def bench_authors_spso(reference: Path) -> Section:
    """(d): the authors' single-UAV problem with their cost (``cost_model: authors``), their
    SPSO_MAIN under GNU Octave beside the project's ``spso``: same function, same budget, this
    machine, one run."""
    s = Section(
        "(d) The authors' SPSO problem and cost (500 × 200, Christmas Island, pixel units): "
        "their code and ours",
        ["program", "wall (s)", "evaluations", "ms / evaluation", "best cost", "feasible"],
    )
    sc, base = load_scenario("spso-christmas")
    # A tiny run first compiles the kernels, which is not part of the time.
    tiny = sc.model_copy(update={"pso": sc.pso.model_copy(update={"outer": SwarmSettings(
        particles=4, iterations=2)})})  # fmt: skip
    plan(tiny, "spso", 0, base_dir=base)
    p = plan(sc, "spso", 0, base_dir=base)
    m = p.metrics
    ours_ms = m.wall_s / m.evaluations * 1e3
    s.rows.append([
        "gpso spso (numba, seed 0)", f"{m.wall_s:.2f}", f"{m.evaluations:,}", f"{ours_ms:.5f}",
        f"{p.root.cost:.2f}", str(p.feasible),
    ])  # fmt: skip
    if not octave_available() or not (reference / "SPSO_MAIN.m").is_file():
        why = "GNU Octave is not installed" if not octave_available() else f"no {reference}"
        s.rows.append(["authors' SPSO_MAIN.m (Octave)", f"not run: {why}", "", "", "", ""])
        return s
    theirs = run_authors_spso(reference, load_height_grid(sc, base).heights)
    their_ms = theirs.wall_s / theirs.evaluations * 1e3
    s.rows.append([
        "authors' SPSO_MAIN.m (GNU Octave, its own random stream)", f"{theirs.wall_s:.2f}",
        f"{theirs.evaluations:,}", f"{their_ms:.5f}", f"{theirs.best_cost:.2f}",
        str(np.isfinite(theirs.best_cost)),
    ])  # fmt: skip
    s.notes.append(
        f"Speed-up, measured in this run: {their_ms / ours_ms:,.0f}× per evaluation, "
        f"{theirs.wall_s / m.wall_s:,.0f}× in wall time; best costs {p.root.cost:.2f} (ours) "
        f"vs {theirs.best_cost:.2f} (theirs) on the same function (tests/reference checks it "
        "against their MyCost.m to 1e-9). Both on one core (one swarm is not split; Octave "
        "is single-threaded). Their time runs from the swarm's start to the end of its loop, "
        "ours is the whole plan; their paths are parametrised with sin and cos of the azimuth "
        "swapped, ours from the east, over the same bounds."
    )
    return s


# ----------------------------------------------------------------------------- quality
#: Which inputs of the quality rows are the paper's (section IV) and which are chosen here.
TRIANGLE_INPUTS = "the paper's (IV.A); d_s, r_n, h_min, β1, β2 chosen here"
DIAMOND_INPUTS = (
    "starts, targets, weights the paper's (IV.B); obstacles, DEM patch, d_s chosen here"
)


def bench_quality(trials: int, preset: Preset, figure: Path) -> Section:
    """Feasibility and final costs over many seeds (triangle; their histograms, Fig. 7, into
    ``figure``) and GPSO against the rigid body (diamonds)."""
    s = Section(
        f"Plan quality ({preset} budget)",
        ["check", "result", "paper", "inputs", "target", "met"],
    )
    sc, base = load_scenario("triangle")
    sc = apply_preset(sc, preset).in_safety_mode("paper").model_copy(update={"trials": trials})
    t0 = time.perf_counter()
    multi = plan(sc, "gpso", 0, base_dir=base)
    feasible = sum(t.feasible for t in multi.trials or [])
    need = int(np.ceil(trials * 34 / 35))
    s.rows.append([
        f"triangle feasible over {trials} seeds", f"{feasible}/{trials}", "35 trials (Fig. 7)",
        TRIANGLE_INPUTS, f"≥ {need}", "yes" if feasible >= need else "no",
    ])  # fmt: skip
    for uav_id, stats in trial_statistics(multi).items():
        s.rows.append([
            f"triangle {uav_id}: final cost over the feasible seeds (Fig. 7), mean ± std "
            "[min, max]", stats, "histograms only", TRIANGLE_INPUTS, "reported", "—",
        ])  # fmt: skip
    plot_plan(multi, load_height_grid(sc, base), figure)
    s.notes.append(
        f"Fig. 7 as a picture (the histograms in the right-hand column): `{figure.as_posix()}`."
    )
    m0 = multi.metrics  # the first seed's plan
    s.rows.append([
        "triangle convergence iteration, leader / followers (seed 0): settled within 0.1 % of "
        "the final cost (the paper's measure); last strict improvement",
        f"{m0.leader_settled_iteration} / {m0.follower_settled_iteration}; "
        f"{m0.leader_convergence_iteration} / {m0.follower_convergence_iteration}",
        "50 / 55", TRIANGLE_INPUTS, "reported", "—",
    ])  # fmt: skip
    for name, paper_g, paper_r in (("diamond-s1", 4391.0, 4397.8), ("diamond-s2", 4389.1, 5228.0)):
        g = _timed_plan(name, preset, 0)
        r = _timed_plan(name, preset, 0, "rigid")
        lg, lr = g.metrics.total_length_m, r.metrics.total_length_m
        if name == "diamond-s1":
            target, met = "GPSO ≤ rigid", lg <= lr
        else:
            target, met = "GPSO ≥ 10 % shorter", lg <= 0.9 * lr
        s.rows.append([
            f"{name} total length GPSO / rigid (feasible {g.feasible} / {r.feasible})",
            f"{lg:.1f} / {lr:.1f} m ({(1 - lg / lr) * 100:+.1f} %)",
            f"{paper_g} / {paper_r} m", DIAMOND_INPUTS, target,
            "yes" if met and g.feasible else "no",
        ])  # fmt: skip
        s.rows.append([f"{name} max FFI (GPSO)", f"{g.metrics.max_ffi:.3f}",
                       "< 0.1" if name == "diamond-s1" else "0.28", DIAMOND_INPUTS, "reported",
                       "—"])  # fmt: skip
    s.notes.append(
        "Inputs: 'the paper's' where section IV gives them; 'chosen here' lists what it does "
        "not give (docs/interpretation.md), so the numbers beside the paper's are our own "
        "experiment on similar inputs, not a reproduction of the same run."
    )
    s.notes.append(
        "Reproduction: planned in the paper's safety model (waypoint checks, soft d_s); the "
        "default field mode is measured in its own section."
    )
    s.notes.append(f"Wall time of this section: {time.perf_counter() - t0:.0f} s.")
    return s


# ----------------------------------------------------------------------------- equilibrium
#: Issue #14's bound on each follower's ε-Nash gap, as a fraction of its cost, per budget.
GAP_TARGET = {"paper": 0.01, "quick": 0.03}


def bench_equilibrium(
    preset: Preset,
    triangle_seeds: int,
    diamond_seeds: int,
    figure: Path,
    store_path: Path,
    time_limit_s: float | None = None,
) -> Section:
    """Each follower's ε-Nash gap (equilibrium.method) over many seeds, in the default field
    mode, as a distribution: quantiles in the table, histograms in ``figure``.

    Each seed's gaps are kept in the store at ``store_path`` (``gpso.runstore``, under each
    scenario's plan fingerprint) as soon as it is planned, and seeds already there are not
    planned again; no new seed starts after ``time_limit_s``. A distribution that does not yet
    have all its seeds says so (and is never "met")."""
    target = GAP_TARGET[preset]
    s = Section(
        f"ε-Nash gap per follower ({preset} budget, field mode)",
        ["scenario", "follower", "seeds", "min", "median", "90 %", "max", f"≤ {target:.0%}",
         "met"],
    )  # fmt: skip
    started = time.perf_counter()
    counts = {"triangle": triangle_seeds, "diamond-s1": diamond_seeds, "diamond-s2": diamond_seeds}
    scenarios: dict[str, tuple[Scenario, Path]] = {}
    for name in counts:
        sc, base = load_scenario(name)
        scenarios[name] = (apply_preset(sc, preset), base)
    store = RunStore(
        store_path, {name: plan_fingerprint(sc, base) for name, (sc, base) in scenarios.items()}
    )
    gaps: dict[str, dict[str, list[float]]] = {}
    missing = 0
    for name, seeds in counts.items():
        sc, base = scenarios[name]
        for seed in range(seeds):
            if _late(started, time_limit_s):
                break
            if store.get(name, seed) is None:
                gaps_at = plan(sc, "gpso", seed, base_dir=base).equilibrium.relative_gaps
                store.put(name, seed, gaps_at)
        per: dict[str, list[float]] = {}
        stored = [g for seed in range(seeds) if (g := store.get(name, seed)) is not None]
        missing += seeds - len(stored)
        for gap in stored:
            for fid, share in gap.items():
                per.setdefault(fid, []).append(share)
        gaps[name] = per
        for fid, values in per.items():
            v = np.array(values) * 100
            inside = int((v <= target * 100).sum())
            s.rows.append([
                name, fid, f"{len(v)}/{seeds}",
                *(f"{q:.2f} %" for q in np.quantile(v, [0, 0.5, 0.9, 1])), f"{inside}/{len(v)}",
                "no" if inside < len(v) else ("yes" if len(v) == seeds else "so far"),
            ])  # fmt: skip
        if not per:
            s.rows.append([name, "—", f"0/{seeds}", "", "", "", "", "", "not run yet"])
    if any(gaps.values()):
        plot_gap_histograms({k: v for k, v in gaps.items() if v}, target, figure)
    s.notes.append(
        f"Gap: {GAP_METHOD}; shown as a share of that follower's cost at the plan. Followers' "
        "equilibria refined by best-response rounds after the outer loop, until none improves "
        f"by {REFINE_TOLERANCE:.2%} (at most {PRESETS[preset].equilibrium_rounds} rounds on this "
        "preset: `pso.equilibrium_rounds`, docs/interpretation.md). Histograms: "
        f"`{figure.as_posix()}`. Each seed's gaps are kept "
        f"in `{store.path.as_posix()}` under each scenario's plan fingerprint ("
        + ", ".join(f"{name} {fp}" for name, fp in store.fingerprints.items())
        + "; `gpso.runstore`): the same command plans only the seeds not stored yet."
        + (f" {missing} seeds are still to run: the distribution is partial." if missing else "")
    )
    return s


def _late(started: float, limit_s: float | None) -> bool:
    return limit_s is not None and time.perf_counter() - started > limit_s


def trial_statistics(multi: Plan) -> dict[str, str]:
    """Per UAV, 'mean ± std [min, max]' of the final costs of a multi-trial plan's feasible
    seeds (the paper's Fig. 7 shows their histograms)."""
    feasible = [t for t in multi.trials or [] if t.feasible]
    out = {}
    for u in multi.uavs:
        c = np.array([t.costs[u.id] for t in feasible])
        out[u.id] = (
            f"{c.mean():.2f} ± {c.std(ddof=1) if c.size > 1 else 0.0:.2f} "
            f"[{c.min():.2f}, {c.max():.2f}] over {c.size}"
            if c.size
            else "no feasible seed"
        )
    return out


# ----------------------------------------------------------------------------- compile
def bench_compile() -> Section:
    """Compile time in a fresh process with an empty cache, then with the cache filled."""
    code = (
        "import time; t = time.perf_counter();"
        "from gpso.catalog import load_scenario; from gpso.planner import plan;"
        "from gpso.scenario import PsoSettings, SwarmSettings;"
        "s = SwarmSettings(particles=4, iterations=2);"
        "sc = load_scenario('triangle')[0];"
        "sc = sc.model_copy(update={'pso': PsoSettings(outer=s, inner=s)});"
        "plan(sc); print(time.perf_counter() - t)"
    )
    s = Section("Numba compile time", ["process", "import + tiny plan (s)"])
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("first (empty cache: compiles)", "second (loads the cache)"):
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)  # fmt: skip
            s.rows.append([label, f"{float(out.stdout.strip().splitlines()[-1]):.2f}"])
    return s


def _compile_planner() -> None:
    """Plan a tiny diamond in every configuration the timed sections use (both safety models,
    with and without warm starts, GPSO and the rigid body), so that no timed row pays for
    numba's compilation: in a fresh clone the first plan of each configuration compiled for
    25-100 s inside its own wall time (the compile section measures that on its own)."""
    sc, base = load_scenario("diamond-s1")
    tiny = SwarmSettings(particles=4, iterations=2)
    for mode in ("paper", "field"):
        for warm in (False, True):
            pso = PsoSettings(outer=tiny, inner=tiny, warm_start=warm, equilibrium_rounds=1)
            for algorithm in ("gpso", "rigid"):
                plan(sc.in_safety_mode(mode).model_copy(update={"pso": pso}), algorithm, 0,
                     base_dir=base)  # fmt: skip


def _joined(first: Section, second: Section) -> Section:
    """Two tables reported as one section of the report."""
    first.notes.append("\n" + second.markdown())
    return first


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores · Python {platform.python_version()} · numpy "
        f"{np.__version__} · numba {numba.__version__} · {platform.system()} "
        f"{platform.release()}"
    )


def _cpu_ticks() -> tuple[int, int] | None:
    """(stolen, all) CPU ticks since boot from /proc/stat (None off Linux): on a shared virtual
    machine the hypervisor's steal time slows every timing, so each section reports its share."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7], sum(fields[:8])) if len(fields) >= 8 else None


def _stolen_share(before: tuple[int, int] | None) -> str:
    after = _cpu_ticks()
    if before is None or after is None or after[1] == before[1]:
        return ""
    share = (after[0] - before[0]) / (after[1] - before[1])
    return f", {share:.0%} of the CPU time taken by the hypervisor (steal)"


ORDER = ["compile", "a", "b", "c", "d", "e", "f", "field", "equilibrium", "quality"]
#: The report's sections in order: the equilibrium section once per budget.
_REPORT = [*ORDER[:-1], "equilibrium-paper", ORDER[-1]]
_MARK = "<!-- section: {} -->"


def _section_key(key: str, equilibrium_preset: Preset) -> str:
    """Where a run of section ``key`` goes in the report: the paper budget's equilibrium
    distribution beside the quick one, not over it."""
    return "equilibrium-paper" if key == "equilibrium" and equilibrium_preset == "paper" else key


# ----------------------------------------------------------------------------- (e)
@dataclass(frozen=True)
class _Run:
    """A plan with the moments its best plan so far changed: (seconds, leader cost)."""

    plan: Plan
    marks: list[tuple[float, float]]

    def first_below(self, limit: float) -> float | None:
        """Seconds to the first best plan so far costing less than ``limit`` (∞: the first
        feasible one; infeasible costs are reported as ∞)."""
        return next((t for t, c in self.marks if c < limit), None)


def _watched(sc: Scenario, base: Path) -> _Run:
    marks: list[tuple[float, float]] = []
    started = time.perf_counter()

    def progress(p: OuterProgress) -> None:
        marks.append((time.perf_counter() - started, p.leader_cost))

    return _Run(plan(sc, "gpso", sc.seed, progress, base_dir=base), marks)


def bench_replanning(names: tuple[str, ...] = ("diamond-s1", "diamond-s2")) -> Section:
    """(e): after obstacle c1 moves 20 m east, a replan seeded with the plan before the move
    (``initial_paths``) against a fresh plan of the moved scenario, quick preset, field mode.

    "First field-safe" is the first best plan so far on the event stream that the kernels
    grade feasible (field mode: every continuous constraint holds; its plan's certificate
    cross-checks it); "within 1 %" compares the leader's cost with the fresh plan's final one."""
    s = Section(
        "(e) Replanning after moving one obstacle by 20 m (quick preset, field mode, 2 cores)",
        ["scenario", "start", "first field-safe (s)", "within 1 % of fresh (s)", "final (s)",
         "evaluations", "leader cost", "field-safe", "target"],
    )  # fmt: skip
    misses: list[str] = []
    for name in names:
        sc, base = load_scenario(name)
        sc = apply_preset(sc, "quick").in_safety_mode("field")
        before = plan(sc, "gpso", sc.seed, base_dir=base)
        moved = sc.model_copy(update={"obstacles": [
            o.model_copy(update={"x": o.x + 20.0}) if i == 0 else o
            for i, o in enumerate(sc.obstacles)]})  # fmt: skip
        cold = _watched(moved, base)
        seeded = moved.seeded_with({u.id: u.waypoints for u in before.uavs})
        assert seeded is not None
        warm = _watched(seeded, base)
        fresh = cold.plan.uavs[0].cost
        for label, run in (("fresh", cold), ("seeded", warm)):
            first, close = run.first_below(math.inf), run.first_below(1.01 * fresh)
            cert = run.plan.certificate
            met = (label == "seeded" and first is not None and first <= 2.0
                   and close is not None and close <= 5.0)  # fmt: skip
            if label == "seeded" and close is None:
                above = 100 * (run.plan.uavs[0].cost / fresh - 1)
                misses.append(
                    f"{name}: the seeded replan ends {above:.1f} % above the fresh plan. It stays "
                    f"near the route of the plan before the move (leader cost "
                    f"{before.uavs[0].cost:.1f}), and the fresh plan found a cheaper one: a seed "
                    "holds on to a route, it does not look for another."
                )
            s.rows.append([
                name, label, _seconds(first), _seconds(close), f"{run.plan.metrics.wall_s:.1f}",
                f"{run.plan.metrics.evaluations:,}", f"{run.plan.uavs[0].cost:.1f}",
                str(cert is not None and cert.field_safe),
                ("≤ 2 s and ≤ 5 s: " + ("met" if met else "not met")) if label == "seeded" else "",
            ])  # fmt: skip
    s.notes.append(
        "The seeded replan starts from the plan before the move (`initial_paths`: one particle "
        "of each swarm, the leader's and its followers' games); the fresh plan starts from "
        "nothing. Targets (issue #15): first field-safe plan ≤ 2 s, within 1 % of the fresh "
        "quick plan's cost ≤ 5 s after the move; the client draws each best plan so far as it "
        "comes (anytime plans) and *Finish now* keeps it."
    )
    s.notes += misses
    return s


# ----------------------------------------------------------------------------- (f)
#: Formation sizes of (f), and its targets (issue #15): seconds at 16 and 32 UAVs, the growth
#: of the time per doubling of the UAV count, the three-layer formation of 7.
SIZES = (3, 5, 9, 17, 32)
TARGET_SIZE_S = {16: 30.0, 32: 90.0}
TARGET_DOUBLING = 2.2
TARGET_DEEP_S = 60.0


def _size_template() -> tuple[Scenario, Path]:
    """v-16's flight and obstacles moved 100 m north-east in a 500 m window, so that a V of
    32 (8 m spacing: 111 m deep, 128 m wide) starts inside it."""
    sc, base = load_scenario("v-16")
    shift = [o.model_copy(update={"x": o.x + 100.0, "y": o.y + 100.0}) for o in sc.obstacles]
    lead = sc.root()
    moved = lead.model_copy(update={
        "start": (lead.start[0] + 100.0, lead.start[1] + 100.0, lead.start[2]),
        "target": (lead.target[0] + 100.0, lead.target[1] + 100.0, lead.target[2])})  # fmt: skip
    window = sc.window.model_copy(update={"x_max_m": 500.0, "y_max_m": 500.0})
    return sc.model_copy(update={"uavs": [moved], "obstacles": shift, "window": window}), base


def _size_row(label: str, layers: int, run: _Run, growth: str, target: str) -> list[str]:
    p = run.plan
    gaps = p.equilibrium.layer_gaps
    cert = p.certificate
    return [
        label, str(len(p.uavs)), str(layers), _seconds(run.marks[0][0] if run.marks else None),
        f"{p.metrics.wall_s:.1f}", f"{p.metrics.evaluations:,}", f"{p.root.cost:.1f}",
        ", ".join(f"{k}: {v:.2%}" for k, v in gaps.items()) or "—",
        str(cert is not None and cert.field_safe), growth, target,
    ]  # fmt: skip


def bench_formation_size() -> Section:
    """(f): time and quality against the formation's size (V formations of 3 … 32 UAVs on one
    flight, the bundled v-16 and grid-32) and depth (the three-layer tree-7 beside a flat V of
    7), quick preset, field mode, seed 0."""
    s = Section(
        "(f) Time and quality vs formation size and depth (quick preset, field mode, 2 cores)",
        ["formation", "UAVs", "layers", "first progress (s)", "wall (s)", "evaluations",
         "leader cost", "largest gap per layer", "field-safe", "time per doubling", "target"],
    )  # fmt: skip
    template, base = _size_template()
    # The kernels compiled (or loaded from the cache) before anything is timed.
    tiny = SwarmSettings(particles=4, iterations=2)
    warm_up = apply_preset(v_formation(template, 3, 8.0), "quick")
    pso = warm_up.pso.model_copy(update={"outer": tiny, "inner": tiny, "equilibrium_rounds": 0})
    plan(warm_up.model_copy(update={"pso": pso}), "gpso", 0, base_dir=base)
    walls: list[float] = []
    for n in SIZES:
        run = _watched(apply_preset(v_formation(template, n, 8.0), "quick"), base)
        wall = run.plan.metrics.wall_s
        growth = ""
        if walls:
            m, before = SIZES[len(walls) - 1], walls[-1]
            growth = f"{(wall / before) ** (1 / math.log2(n / m)):.2f}×"
        walls.append(wall)
        met = ""
        if (limit := TARGET_SIZE_S.get(n)) is not None:
            met = f"≤ {limit:.0f} s: " + ("met" if wall <= limit else "not met")
        s.rows.append(_size_row("V, 8 m", 1, run, growth, met))
    for name, layers in (("v-16", 1), ("grid-32", 1), ("tree-7", 3)):
        sc, base = load_scenario(name)
        run = _watched(apply_preset(sc, "quick"), base)
        target = TARGET_DEEP_S if name == "tree-7" else TARGET_SIZE_S[len(sc.uavs)]
        met = "met" if run.plan.metrics.wall_s <= target else "not met"
        s.rows.append(_size_row(name, layers, run, "", f"≤ {target:.0f} s: {met}"))
        if name == "tree-7":
            flat = _watched(apply_preset(v_formation(sc, 7, 10.0), "quick"), base)
            s.rows.append(_size_row("V of 7 (flat, same flight)", 1, flat, "", ""))
    # Growth per doubling: 2 to the slope of log t against log n, least squares over the sizes.
    slope = float(np.polyfit(np.log2(SIZES), np.log2(walls), 1)[0])
    s.notes.append(
        f"Time per doubling of the UAV count, fitted over {SIZES[0]}–{SIZES[-1]} UAVs "
        f"(2^slope of log t against log n): {2**slope:.2f}× against the target ≤ "
        f"{TARGET_DOUBLING}×: {'met' if 2**slope <= TARGET_DOUBLING else 'not met'}; the column "
        "gives it between successive sizes, (t_n / t_m)^(1 / log2(n / m)). First progress: "
        "the first progress event (the best plan after the first outer iteration) after the "
        "start, kernels already compiled. The V formations fly v-16's "
        "flight moved 100 m north-east in a 500 m window (gpso.formations.v_formation, the "
        "client's V preset). The quick preset shares the inner game's work: ⌈540 / F²⌉ "
        "iterations for F players (`shared_work`: 60 for 2 or 3 followers, 9 for 8, 4 for 15 or "
        "more; the paper preset runs all 100); below a "
        "sub-leader the hierarchy plays one game in which each sub-leader anticipates that its "
        "followers keep their places relative to it (docs/interpretation.md, deep hierarchies). "
        f"Gap per layer: the largest relative ε-Nash gap of a layer's UAVs ({GAP_METHOD})."
    )
    return s


def _seconds(v: float | None) -> str:
    return "—" if v is None else f"{v:.2f}"


def _existing_sections(out: Path) -> dict[str, str]:
    """The sections of an earlier report, by key, so that a partial run updates only its own."""
    if not out.is_file():
        return {}
    text = out.read_text()
    found = {}
    for key in _REPORT:
        mark = _MARK.format(key)
        if mark in text:
            body = text.split(mark, 1)[1]
            nxt = [body.index(_MARK.format(k)) for k in _REPORT if _MARK.format(k) in body]
            found[key] = body[: min(nxt)] if nxt else body
    return found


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
    sections = _existing_sections(out)
    plans: dict[str, Plan] = {}
    runners: dict[str, Callable[[], Section]] = {
        "compile": bench_compile,
        "a": bench_eval_rate,
        "c": lambda: bench_quick_vs_paper(seeds, plans),
        "d": lambda: bench_authors_spso(Folders().authors_spso_dir),
        "e": bench_replanning,
        "f": bench_formation_size,
        "field": lambda: _joined(bench_field_mode(), bench_field_quality()),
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
        _compile_planner()
    for key in ORDER:
        if key not in only:
            continue
        started, ticks, gauge = time.perf_counter(), _cpu_ticks(), _speed_gauge()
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
            f"({time.perf_counter() - started:.0f} s{_stolen_share(ticks)}; speed gauge "
            f"{gauge} before, {_speed_gauge()} after), Linux "
            f"{platform.release()}."
        )
        sections[_section_key(key, equilibrium_preset)] = "\n" + section.markdown()
    header = ["# Benchmarks", "", f"Machine: {_machine()}.", "",
              "Regenerate with `make bench` (every section, about 1.5 h on 2 cores) or "
              "`gpso bench --only a,d` for a part; a partial run updates only its sections.",
              ""]  # fmt: skip
    body = "".join(_MARK.format(k) + sections[k] for k in _REPORT if k in sections)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(header) + "\n" + body)
    console.print(f"report written to {out}")
    return out
