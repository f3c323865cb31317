"""The work a plan may take, counted before it runs: cost evaluations at the full budget.

The service refuses a job whose estimate exceeds its budget (``Settings.max_job_evaluations``)
with a 422 naming both, so that no accepted job runs for years. The count is the budget's
ceiling (patience may stop a swarm earlier):

- a player's swarm of N particles over I iterations evaluates N (I + 1) strategies, and each
  strategy of a player with followers starts the game of every UAV under it (one game at any
  depth: ``game._followers_game``) at the inner budget for that many players
  (``SwarmSettings.for_players``); each of its particles is first scored on its own terms in
  every iteration after the first (``game._TopLevel`` skips the games of those that cannot beat
  their personal best, which the ceiling does not count on);
- GPSO then refines the followers' equilibrium (at most ``refine_rounds_bound`` of
  ``pso.equilibrium_rounds`` rounds of one strong best response per follower) and measures
  their gaps (one more), each response ``RESPONSE_STARTS`` searches at ``GAP_SEARCH``;
- the baselines run one swarm at the outer budget (per UAV for ``independent`` and
  ``stag-hunt``);
- trials multiply it all.
"""

from __future__ import annotations

from gpso.core.types import Algorithm
from gpso.planner.equilibrium import GAP_SEARCH, RESPONSE_STARTS, refine_rounds_bound
from gpso.scenario import Scenario, SwarmSettings

__all__ = ["evaluations_estimate"]


def _swarm(s: SwarmSettings) -> int:
    return s.particles * (s.iterations + 1)


def _game(scenario: Scenario, players: list[str], swarm: SwarmSettings) -> int:
    """Evaluations of one game of ``players`` at ``swarm``, the games below them included."""
    total = 0
    for p in players:
        below = scenario.below(p)
        inner = scenario.pso.inner.for_players(len(below))
        per_strategy = 1 + (_swarm(inner) * len(below) if below else 0)
        total += _swarm(swarm) * per_strategy
        if below:
            total += swarm.particles * swarm.iterations
    return total


def evaluations_estimate(scenario: Scenario, algorithm: Algorithm) -> int:
    """The most cost evaluations ``algorithm`` spends on ``scenario`` (all trials)."""
    outer = scenario.pso.outer
    if algorithm == "gpso":
        followers = len(scenario.uavs) - 1
        search = _swarm(GAP_SEARCH) * followers
        rounds = refine_rounds_bound(scenario.pso.equilibrium_rounds)
        after = search * RESPONSE_STARTS * (rounds + 1)
        one = _game(scenario, [scenario.root().id], outer) + after
    elif algorithm in ("independent", "stag-hunt"):
        one = _swarm(outer) * len(scenario.uavs)
    else:
        one = _swarm(outer)
    return one * scenario.trials
