"""The plan's tolerances (start skew, along- and across-track error) against hand-computed
formations, and the skew against dense sampling of the shifted timed motion."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from gpso.safety import TimedPaths, certify
from gpso.safety.robustness import SKEW_CAP_S, SKEW_STEP_S, robustness, steepest_slope
from gpso.scenario import Scenario
from gpso.terrain import HeightGrid
from tests.support.scenarios import REPO

FLAT = HeightGrid(np.zeros((3, 3)), -1000.0, -1000.0, 1000.0, 1000.0)


def _triangle(**changes: object) -> Scenario:
    """The bundled triangle without its obstacles: bodies 0.5 m, d_s 1 m, so every pair
    needs 2 m; band 5–35 m."""
    data = json.loads((REPO / "scenarios/triangle.json").read_text())
    data.update(obstacles=[], **changes)
    return Scenario.model_validate(data)


def _in_line() -> tuple[np.ndarray, np.ndarray]:
    """f1 30 m behind the leader on the same line, both at 10 m/s for 10 s; f2 far off."""
    xyz = np.array(
        [
            [(0.0, 0.0, 20.0), (50.0, 0.0, 20.0), (100.0, 0.0, 20.0)],
            [(-30.0, 0.0, 20.0), (20.0, 0.0, 20.0), (70.0, 0.0, 20.0)],
            [(0.0, 500.0, 20.0), (50.0, 500.0, 20.0), (100.0, 500.0, 20.0)],
        ]
    )
    return xyz, np.array([5.0, 5.0])


def test_one_uav_behind_another_tolerates_the_gap_over_the_speed() -> None:
    # The gap closes at 10 m/s per second of skew: 30 m − 2 m needed → 2.8 s. The along-track
    # error is half of what that skew covers at the slowest speed (10 m/s): 14 m each. Before
    # contact (2·0.5 m of bodies) either may be (30 − 1) / 2 = 14.5 m off.
    xyz, times = _in_line()
    scenario = _triangle()
    paths = TimedPaths(["leader", "f1", "f2"], xyz.copy(), np.zeros(xyz.shape[:2]), times)
    cert = certify(scenario, paths, FLAT)
    r = cert.robustness
    assert r is not None
    # never more than the exact 2.8 s, and within one step of the shift grid below it
    assert 2.8 - SKEW_STEP_S - 1e-9 <= r.start_skew_s <= 2.8 and not r.start_skew_capped
    assert r.start_skew_pair == ["leader", "f1"]
    assert r.slowest_speed_mps == pytest.approx(10.0)
    assert r.along_track_m == pytest.approx(r.start_skew_s * 10.0 / 2)  # 14 m at 2.8 s
    # 20 m over flat ground, 14.5 m to contact between the pair: the ceiling's 15 m margin
    # (35 m band) is larger, so the pair limits.
    assert r.across_track_limited_by == "separation"
    assert r.across_track_m == pytest.approx(14.5)


def test_the_across_track_bound_is_the_smallest_distance_to_contact() -> None:
    # Flown 8 m above a slope of 1 in 1 (x rises 1 m per metre, the paths with it): an error of
    # e moves the UAV e down and over e of ground, so 8 / (1 + 1) = 4 m, smaller than the
    # pair's 14.5 m and the ceiling's (35 − 8) / 2 = 13.5 m.
    xyz, times = _in_line()
    xs = np.tile(np.arange(4.0), (3, 1))
    slope = HeightGrid(xs * 100.0, -100.0, -100.0, 100.0, 100.0)  # h = x + 100
    xyz[..., 2] = xyz[..., 0] + 100.0 + 8.0
    scenario = _triangle()
    paths = TimedPaths(["leader", "f1", "f2"], xyz, np.zeros(xyz.shape[:2]), times)
    r = certify(scenario, paths, slope).robustness
    assert r is not None and r.terrain_slope == pytest.approx(1.0)
    assert r.across_track_limited_by == "terrain_clearance"
    assert r.across_track_m == pytest.approx(4.0)


def test_side_by_side_uavs_tolerate_any_skew() -> None:
    # Parallel lines 10 m apart never come within the 2 m needed: no timing can break them.
    xyz = np.array(
        [
            [(0.0, 0.0, 20.0), (100.0, 0.0, 20.0)],
            [(0.0, 10.0, 20.0), (100.0, 10.0, 20.0)],
            [(0.0, 20.0, 20.0), (100.0, 20.0, 20.0)],
        ]
    )
    scenario = _triangle()
    r = robustness(scenario, xyz, np.array([10.0]), [], FLAT)
    assert r.start_skew_s == SKEW_CAP_S and r.start_skew_capped and r.start_skew_pair is None


def test_the_steepest_slope_of_a_tilted_plane() -> None:
    # h = 3x + 4y on 1 m cells: |∇h| = 5.
    ys, xs = np.mgrid[0:4, 0:5].astype(float)
    assert steepest_slope(HeightGrid(3 * xs + 4 * ys, 0.0, 0.0, 1.0, 1.0)) == pytest.approx(5.0)


def _position(xyz: np.ndarray, clock: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(t, clock, xyz[:, c]) for c in range(3)], axis=-1)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-40, 40), st.floats(-40, 40), st.floats(15, 25)),
        min_size=6,
        max_size=6,
    ),
    st.lists(st.floats(1.0, 15.0), min_size=2, max_size=2),
)
def test_within_the_skew_every_shift_keeps_the_separation(
    points: list[tuple[float, float, float]], legs: list[float]
) -> None:
    # Two random 3-waypoint paths, separated as planned; every shift up to the tolerance,
    # sampled densely in time, keeps the 2 m, and just past it (within two grid steps) some
    # shift comes within reach.
    a = np.array(points[:3])
    b = np.array(points[3:])
    far = np.array([(500.0, 500.0, 20.0)] * 3)
    xyz = np.stack([a, b, far])
    times = np.array(legs)
    clock = np.concatenate([[0.0], np.cumsum(times)])
    scenario = _triangle()
    r = robustness(scenario, xyz, times, [], FLAT)
    t = np.linspace(-SKEW_CAP_S - 1, clock[-1] + 1, 3000)
    pa = _position(a, clock, t)
    assume(np.linalg.norm(pa - _position(b, clock, t), axis=1).min() > 2.5)  # a separated plan
    vmax = max(np.linalg.norm(np.diff(p, axis=0), axis=1).max() / times.min() for p in (a, b))
    for delta in np.linspace(-r.start_skew_s, r.start_skew_s, 41):
        gap = np.linalg.norm(pa - _position(b, clock, t + delta), axis=1).min()
        assert gap >= 2.0 - 1e-9
    if not r.start_skew_capped and r.start_skew_s > 0:
        worst = min(
            np.linalg.norm(pa - _position(b, clock, t + sign * d), axis=1).min()
            for sign in (1, -1)
            for d in np.linspace(r.start_skew_s, r.start_skew_s + 2 * SKEW_STEP_S, 9)
        )
        # the time grid's own coarseness (4000 samples) and the Lipschitz slack
        assert worst < 2.0 + vmax * (SKEW_STEP_S + 2 * (t[1] - t[0]))


def test_a_plan_carries_its_tolerances_and_they_survive_json() -> None:
    from gpso.scenario import Plan

    plan = Plan.model_validate_json((REPO / "tests/support/plans/triangle.json").read_text())
    paths = TimedPaths.of(plan)
    cert = certify(plan.scenario, paths, FLAT)
    again = type(cert).model_validate_json(cert.model_dump_json())
    assert again.robustness == cert.robustness
    assert cert.robustness is not None and cert.robustness.start_skew_s > 0
