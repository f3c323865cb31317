"""(a): follower-cost evaluations per second on one core (diamond-s1), beside the time of the
transcendental calls each evaluation makes."""

from __future__ import annotations

import numba
import numpy as np

from gpso.bench.report import (
    Section,
)
from gpso.bench.timing import floor_us, per_eval_us
from gpso.planner.game import best_response
from gpso.planner.kernels.nash import score_swarm, scratch
from gpso.planner.problem import build_problem
from gpso.scenario import SafetyMode, SwarmSettings
from gpso.terrain import load_height_grid
from gpso.terrain.validation import load_scenario

__all__ = ["TARGET_US_PER_EVAL", "bench_eval_rate"]


#: µs per follower evaluation on one core: the paper model's, and field mode's with its
#: continuous checks (issue #9).
TARGET_US_PER_EVAL: dict[SafetyMode, float] = {"paper": 0.4, "field": 0.5}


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
        return per_eval_us(swarm, n_evals), per_eval_us(evaluate_only, particles * iterations)
    finally:
        numba.set_num_threads(previous)


def bench_eval_rate(particles: int = 150, iterations: int = 100) -> Section:
    """(a): one follower swarm of diamond-s1 on one core, the others on straight lines, in the
    paper's safety model and in field mode (continuous separation and terrain checks)."""
    full, cost_only = _eval_rates("paper", particles, iterations)
    field_full, field_only = _eval_rates("field", particles, iterations)
    floor_libm, floor_poly = floor_us(True, particles), floor_us(False, particles)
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
        s.rows.append(
            [
                name,
                f"{us:.3f}",
                f"{1e6 / us:,.0f}",
                f"{target:.1f}" if target else "—",
                f"{us / target:.2f}×" if target else "—",
            ]
        )
    s.notes.append(
        f"One swarm of {particles} particles, {iterations} iterations, K = 10, 4 UAVs, "
        "4 cylinders, bilinear DEM; numba threads = 1. The last two rows are the compute floor "
        "counted for that evaluation: the time of its transcendental calls alone. Field mode "
        f"costs {field_full / full:.2f}× the paper model's evaluation with the swarm update "
        "(J5 and the field checks run only for particles that J1..J4 leave below their "
        "personal best; the terrain check clears a gathered swarm against bounds its "
        "particles share, and stops once a particle cannot beat its best; the last field row "
        "checks every one). Since issue #33 the terrain check holds the band's ceiling h_max "
        "between waypoints as well as h_min (the same walk over the terrain turned upside "
        "down): diamond-s1's field candidates sit at h_max at many waypoints, where the "
        "ceiling's bounds cannot clear a piece and it is solved exactly, which took this "
        "row from 1.58× to about 2.5× the paper model's. "
        f"Targets: {TARGET_US_PER_EVAL['paper']} µs for the paper model, "
        f"{TARGET_US_PER_EVAL['field']} µs for field mode with its continuous checks "
        "(issue #9). Each row is the fastest of 15 runs. This machine's "
        "speed varies with its host: the libm row, pure arithmetic, reads about 0.47 µs when "
        "it is quiet (the speed gauge of every section's Run line, read on one core and on "
        "every core at once: the plans use both, and the host may load only the second)."
    )
    return s
