"""Replanning from an earlier plan: its paths seed the swarms (``Scenario.initial_paths``)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pydantic import ValidationError

from gpso.planner import apply_preset, plan
from gpso.planner.kernels.geometry import through
from gpso.planner.problem import Problem, initial_profile
from gpso.scenario import Scenario
from gpso.terrain.validation import load_scenario
from tests.support.problems import problem


@pytest.fixture(scope="module")
def triangle() -> Scenario:
    return apply_preset(load_scenario("triangle")[0], "quick")


def _unclamped(prob: Problem, x: np.ndarray) -> bool:
    """Whether decoding ``x`` never clamps a waypoint into the window or the AGL band."""
    r, psi, phi = x[:, 0::3], x[:, 1::3], x[:, 2::3]
    steps = np.stack(
        [r * np.cos(psi) * np.cos(phi), r * np.cos(psi) * np.sin(phi), r * np.sin(psi)], axis=-1
    )
    raw = prob.arrays.start[:, None, :] + np.cumsum(steps, axis=1)
    b = prob.arrays.bounds
    lo, hi = np.array([b[0], b[2], b[4]]), np.array([b[1], b[3], b[5]])
    return bool(((raw >= lo) & (raw <= hi)).all())


@given(st.integers(0, 2**32 - 1), st.floats(0.05, 0.5))
def test_through_flies_any_decodable_path_exactly(seed: int, spread: float) -> None:
    """Any path the decision space flies without clamping (random bounded vectors around the
    straight lines) is flown again, to 1e-9 m, by the vector ``through`` its waypoints."""
    prob = problem(load_scenario("triangle")[0])
    rng = np.random.default_rng(seed)
    lo, hi = prob.arrays.lo, prob.arrays.hi
    x = np.clip(prob.straight + spread * (rng.random(lo.shape) - 0.5) * (hi - lo), lo, hi)
    assume(_unclamped(prob, x))
    pts, _ = prob.decode_all(x)
    again = prob.straight.copy()
    for n in range(prob.S):
        through(prob.arrays, n, pts[n], again[n])
    pts2, _ = prob.decode_all(again)
    assert np.abs(pts2 - pts).max() < 1e-9


@pytest.mark.slow
def test_a_replan_after_a_small_edit_is_as_good_for_a_fraction_of_the_work(
    triangle: Scenario,
) -> None:
    """Obstacle c1 moved by 3 m after a quick plan: seeded with that plan, the replan costs no
    more than a fresh plan of the edited scenario (within 0.5 %) for under half its work, it is
    field-safe, it says what it was seeded with, and it is the same plan for the same inputs."""
    first = plan(triangle)
    obstacles = [
        o.model_copy(update={"x": o.x + 3.0}) if o.name == "c1" else o for o in triangle.obstacles
    ]
    edited = triangle.model_copy(update={"obstacles": obstacles})
    cold = plan(edited)
    seeded = edited.seeded_with({u.id: u.waypoints for u in first.uavs})
    assert seeded is not None and set(seeded.initial_paths or {}) == {"leader", "f1", "f2"}
    warm = plan(seeded)
    assert warm.feasible and warm.certificate is not None and warm.certificate.field_safe
    assert warm.uavs[0].cost <= cold.uavs[0].cost * 1.005
    assert warm.metrics.evaluations < 0.5 * cold.metrics.evaluations
    assert warm.scenario.initial_paths == seeded.initial_paths  # plan.json says so
    again = plan(seeded)
    assert [u.waypoints for u in again.uavs] == [u.waypoints for u in warm.uavs]
    # The seed is the earlier plan, flown exactly (c1's move does not change where it goes).
    prob = problem(seeded)
    x = initial_profile(prob)
    assert x is not None
    pts, _ = prob.decode_all(x)
    for n, u in enumerate(first.uavs):
        assert np.abs(pts[n] - np.array(u.waypoints)).max() < 1e-6


def test_seeding_takes_the_uavs_the_two_share_at_the_same_k(triangle: Scenario) -> None:
    way = [tuple(triangle.uavs[0].start)] * (triangle.waypoints + 2)
    seeded = triangle.seeded_with({"leader": way, "f1": way[:-1], "ghost": way})
    assert seeded is not None and list(seeded.initial_paths or {}) == ["leader"]
    assert triangle.seeded_with({"ghost": way}) is None
    assert initial_profile(problem(triangle)) is None  # no initial paths: nothing seeded


def test_initial_paths_that_do_not_fit_name_the_uav_and_the_reason(triangle: Scenario) -> None:
    data = triangle.model_dump(mode="json")
    data["initial_paths"] = {"ghost": [[0, 0, 20]] * 12, "f1": [[0, 0, 20]] * 5}
    with pytest.raises(ValidationError) as e:
        Scenario.model_validate(data)
    problems = {".".join(map(str, err["loc"])): err["msg"] for err in e.value.errors()}
    assert problems == {
        "initial_paths.ghost": "no UAV 'ghost' in this scenario",
        "initial_paths.f1": "5 points; K + 2 = 12 expected (start, the K waypoints, target)",
    }
