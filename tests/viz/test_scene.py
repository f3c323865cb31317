"""The 3-D view: timed positions (Algorithm 4), the scene's nodes, and obstacles dragged in it."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gpso.planner import plan
from gpso.scenario import Plan
from gpso.terrain.validation import load_scenario
from gpso.viz.scene import SPEEDS, Scene3D, clock_text, margin_label, positions_at, true_waypoints
from tests.support.plans import PAPER_TRIANGLE, load_plan
from tests.support.scenarios import small_budget
from tests.support.viser_client import click_node, drag_gizmo
from tests.support.waiting import wait_until


@pytest.fixture(scope="module")
def triangle_plan() -> Plan:
    return plan(small_budget(load_scenario("triangle")[0], 10, 6), seed=2)


@pytest.fixture
def scene() -> Iterator[Scene3D]:
    s = Scene3D(port=0)
    yield s
    s.close()


def test_uavs_are_at_waypoint_k_at_the_sum_of_the_first_k_segment_times(
    triangle_plan: Plan,
) -> None:
    times = np.concatenate([[0.0], np.cumsum(triangle_plan.segment_times)])
    for k, t in enumerate(times):
        want = [true_waypoints(u)[k] for u in triangle_plan.uavs]
        np.testing.assert_allclose(positions_at(triangle_plan, float(t)), want, atol=1e-9)
    # Half-way through segment 3, half-way between waypoints 3 and 4; after the end, the target.
    mid = positions_at(triangle_plan, float((times[3] + times[4]) / 2))
    for n, u in enumerate(triangle_plan.uavs):
        xyz = true_waypoints(u)
        np.testing.assert_allclose(mid[n], (xyz[3] + xyz[4]) / 2, atol=1e-9)
        np.testing.assert_allclose(positions_at(triangle_plan, times[-1] + 99)[n], xyz[-1])


@given(fraction=st.floats(0.0, 1.0))
def test_speed_along_a_segment_is_the_planned_one(triangle_plan: Plan, fraction: float) -> None:
    """Between waypoints a UAV moves straight at its segment speed ν_n(k) = |ΔP| / T_k."""
    times = np.concatenate([[0.0], np.cumsum(triangle_plan.segment_times)])
    t = fraction * times[-1]
    k = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
    dt = min(1e-3, (times[k + 1] - t) / 2)
    if dt <= 1e-9:
        return
    step = positions_at(triangle_plan, t + dt) - positions_at(triangle_plan, t)
    speeds = np.linalg.norm(step, axis=1) / dt
    for n, u in enumerate(triangle_plan.uavs):
        xyz = true_waypoints(u)
        planned = np.linalg.norm(xyz[k + 1] - xyz[k]) / triangle_plan.segment_times[k]
        assert speeds[n] == pytest.approx(planned, rel=1e-6, abs=1e-9)


def test_the_scene_has_the_plans_nodes_and_animates(scene: Scene3D, triangle_plan: Plan) -> None:
    scene.show(triangle_plan.scenario, triangle_plan, "job1")
    state = scene.state()
    assert state.job_id == "job1" and state.scenario_name == "triangle"
    for name in (
        "/terrain",
        "/formation/edges",
        "/obstacles/c1",
        "/obstacles/c1/cylinder",
        "/obstacles/c1/safety",
        "/uav/leader/path",
        "/uav/f2/waypoints",
        "/uav/f1/body",
        "/uav/f1/start",
        "/uav/f1/target",
    ):
        assert name in state.nodes
    # Where each safety margin is smallest, a numbered callout, and the legend in the panel
    # says what each number is; numbers of margins near one another stacked, never at one
    # height.
    assert triangle_plan.certificate is not None
    heights: dict[tuple[float, float, float], list[float]] = {}
    legend = scene._legend.content.splitlines()
    assert legend[0].startswith("**Margins**")
    checks = [c for c in triangle_plan.certificate.checks if c.where is not None]
    assert len(checks) >= 3
    for number, check in enumerate(checks, 1):
        assert f"/safety/{check.constraint}" in state.nodes
        label = scene._nodes[f"/safety/{check.constraint}/label"]
        assert label.text == str(number) and check.passed
        assert f"{number}. {margin_label(check)}" in legend
        assert f"{check.value_m:.2f} m" in margin_label(check)
        assert check.where is not None
        spot = (round(check.where.x_m), round(check.where.y_m), 0.0)
        heights.setdefault(spot, []).append(float(label.position[2]))
    for stacked in heights.values():
        assert len(set(stacked)) == len(stacked), stacked
    assert state.duration_s == pytest.approx(sum(triangle_plan.segment_times))
    camera = scene.server.initial_camera  # far enough for the whole window (100 m here)
    assert camera.far >= 5 * 100 and camera.near <= 0.1
    scene.set_time(state.duration_s)
    body = scene._nodes["/uav/f1/body"]
    np.testing.assert_allclose(body.position, true_waypoints(triangle_plan.uavs[1])[-1], atol=1e-4)
    # A scenario without a plan: no paths, no bodies, no margins, the slider off.
    scene.show(triangle_plan.scenario)
    assert not [n for n in scene.state().nodes if n.endswith(("/path", "/body"))]
    assert scene._legend.content == ""


def test_each_uav_is_labelled_and_the_clock_says_where_the_flight_is(
    scene: Scene3D, triangle_plan: Plan
) -> None:
    scene.show(triangle_plan.scenario, triangle_plan, "job1")
    for u in triangle_plan.uavs:
        assert scene._nodes[f"/uav/{u.id}/body/label"].text == u.id
    times = np.cumsum(triangle_plan.segment_times)
    total, k = float(times[-1]), len(times)
    # Hand-computed: just after the end of segment 1 is segment 2; the end is the last segment.
    assert clock_text(triangle_plan, float(times[0]) + 1e-6) == (
        f"**t = {times[0]:.1f} s** of {total:.1f} s · segment 2 of {k}"
    )
    assert (
        clock_text(triangle_plan, total + 50)
        == f"**t = {total:.1f} s** of {total:.1f} s · segment {k} of {k}"
    )
    scene.set_time(float(times[0]) + 1e-6)
    assert scene._clock.content == clock_text(triangle_plan, float(times[0]) + 1e-6)


def test_playback_runs_at_the_speed_chosen(scene: Scene3D, triangle_plan: Plan) -> None:
    scene.show(triangle_plan.scenario, triangle_plan, "job1")
    assert list(SPEEDS)[:2] == ["auto", "1×"] and SPEEDS["100×"] == 100.0
    scene._speed.value = "1×"  # type: ignore[misc]  # (viser types it read-only; it is settable)
    started = time.monotonic()
    scene._toggle_play()
    wait_until(lambda: scene.state().time_s >= 0.3, 5, "0.3 s of flight at 1×", every=0.01)
    scene._toggle_play()
    # At 1× the flight clock never runs ahead of the wall clock.
    assert 0.3 <= scene.state().time_s <= time.monotonic() - started + 0.05
    scene.set_time(0.0)
    scene._speed.value = "100×"  # type: ignore[misc]
    started = time.monotonic()
    scene._toggle_play()
    wait_until(lambda: scene.state().time_s >= 5.0, 5, "5 s of flight at 100×", every=0.01)
    scene._toggle_play()
    # 100 flight seconds per wall second: 5 s of flight in well under the 5 s of 1×.
    assert time.monotonic() - started < 1.0


def test_only_the_selected_obstacle_has_arrows_and_moves(
    scene: Scene3D, triangle_plan: Plan
) -> None:
    scene.show(triangle_plan.scenario, triangle_plan, "job1")
    assert scene.state().selected is None
    assert all(
        scene._nodes[f"/obstacles/{o.name}"].active_axes == (False, False, False)
        for o in triangle_plan.scenario.obstacles
    )
    before = scene.state().revision
    gizmo = scene._nodes["/obstacles/c2"]
    # No arrows on it: the server takes the gizmo's pose, but it is not a move of the obstacle.
    drag_gizmo(
        scene.internal_url,
        "/obstacles/c2",
        (33.5, 47.25, 45.0),
        lambda: tuple(gizmo.position[:2]) == (33.5, 47.25),
    )
    assert scene.state().revision == before
    # the operator clicks c2
    click_node(scene.internal_url, "/obstacles/c2/cylinder", lambda: scene.state().selected == "c2")
    assert scene._nodes["/obstacles/c2"].active_axes == (True, True, False)
    assert scene._nodes["/obstacles/c1"].active_axes == (False, False, False)
    drag_gizmo(
        scene.internal_url,
        "/obstacles/c2",
        (33.5, 47.25, 45.0),
        lambda: scene.state().revision != before,
    )
    moved = {o.name: (o.x, o.y) for o in scene.state().obstacles}
    assert moved["c2"] == (33.5, 47.25)
    assert moved["c1"] == (60.0, 20.0)
    scene.select(None)
    assert scene._nodes["/obstacles/c2"].active_axes == (False, False, False)


def test_the_3d_view_and_the_web_client_colour_uavs_alike() -> None:
    from gpso.viz.scene import PALETTE
    from tests.support.scenarios import REPO

    text = (REPO / "frontend/src/palette.js").read_text()
    hexes = re.findall(r"'#([0-9a-f]{6})'", text)
    assert [tuple(int(h[i : i + 2], 16) for i in (0, 2, 4)) for h in hexes] == PALETTE


def test_the_formation_flying_is_shown_with_its_trails(scene: Scene3D, triangle_plan: Plan) -> None:
    from gpso.vehicle.flights import FlightLive, UavLive

    scene.show(triangle_plan.scenario, triangle_plan)

    def uav(name: str, lost: bool) -> UavLive:
        return UavLive(
            uav=name,
            heard=True,
            lost=lost,
            armed=True,
            mode="auto",
            satellites=12,
            battery_pct=80,
            lat=0.0,
            lon=0.0,
            alt_amsl_m=21.0,
            x_m=30.0,
            y_m=31.0,
            cross_m=0.1,
            along_m=0.0,
            ahead_s=0.0,
            planned_x_m=30.0,
            planned_y_m=31.0,
            trail=[(20.0, 20.0, 20.0), (25.0, 25.0, 20.5), (30.0, 31.0, 21.0)],
            texts=[],
            margins=[],
        )

    live = FlightLive(
        id="f",
        status="flying",
        mission_time_s=12.0,
        uavs=[uav("leader", False), uav("f1", True)],
        close_pairs=[],
        alarms=[],
        tolerances={},
    )
    scene.show_flight(live)
    scene.show_flight(live)  # again: the same nodes, moved
    nodes = scene.state().nodes
    for name in ("leader", "f1"):
        assert f"/flight/{name}/vehicle" in nodes and f"/flight/{name}/trail" in nodes
    assert nodes.count("/flight/leader/trail") == 1


def test_a_margin_that_fails_says_so_on_its_callout_and_in_the_legend(scene: Scene3D) -> None:
    """The triangle planned in the paper's model fails field mode's obstacle clearance: its
    callout reads "n: FAILS" (red) and the legend's line n says which margin and by how much."""
    paper = load_plan(PAPER_TRIANGLE)
    assert paper.certificate is not None
    shown = [c for c in paper.certificate.checks if c.where is not None]
    failing = [(n, c) for n, c in enumerate(shown, 1) if not c.passed]
    assert failing
    scene.show(paper.scenario, paper, "job2")
    legend = scene._legend.content.splitlines()
    for number, check in failing:
        assert scene._nodes[f"/safety/{check.constraint}/label"].text == f"{number}: FAILS"
        line = f"{number}. {margin_label(check)}"
        assert line in legend and line.endswith(": FAILS")
