"""The flown check's point-mass model against hand-computed flights."""

from __future__ import annotations

import numpy as np
import pytest

from gpso.safety import fly, leg_commands
from gpso.scenario import FlightModel

MODEL = FlightModel()  # ArduCopter's defaults: 2.5 m/s², 2 m radius, 2.5 / 1.5 m/s up / down


def test_a_straight_leg_takes_its_length_over_the_speed_plus_the_acceleration() -> None:
    wp = np.array([[(0.0, 0.0, 20.0), (100.0, 0.0, 20.0)]])
    flight = fly(wp, np.array([[5.0]]), np.zeros((1, 1)), MODEL, planned_s=20.0)
    # 100 m at 5 m/s is 20 s, plus the time lost getting up to speed (a first-order lag of
    # 0.5 s at most 2.5 m/s²) and braking to stop on the target: a second or two.
    assert 20.0 < flight.arrivals[0, 0] < 20.0 + 3.0
    # It stops on the target.
    np.testing.assert_allclose(flight.xyz[0, -1], (100.0, 0.0, 20.0), atol=0.1)
    assert np.abs(flight.xyz[0, :, 1]).max() < 1e-9  # never off the line


def test_the_commanded_speed_is_horizontal() -> None:
    # A climbing leg: 40 m horizontally, 30 m up (50 m long). At 1 m/s horizontal it takes
    # 40 s, not the 50 s a 3-D speed would take; its climb rate (0.75 m/s) is inside the limit.
    wp = np.array([[(0.0, 0.0, 20.0), (40.0, 0.0, 50.0), (80.0, 0.0, 50.0)]])
    flight = fly(wp, np.array([[1.0, 1.0]]), np.zeros((1, 2)), MODEL, planned_s=90.0)
    assert flight.arrivals[0, 0] == pytest.approx(40.0, abs=1.5)


def test_the_climb_limit_slows_a_steep_leg() -> None:
    # 10 m horizontally and 60 m up at a requested 5 m/s horizontal: 30 m/s up is asked,
    # WPNAV_SPEED_UP allows 2.5 m/s, so the leg takes about 60 / 2.5 = 24 s.
    wp = np.array([[(0.0, 0.0, 20.0), (10.0, 0.0, 80.0), (20.0, 0.0, 80.0)]])
    flight = fly(wp, np.array([[5.0, 5.0]]), np.zeros((1, 2)), MODEL, planned_s=30.0)
    assert flight.arrivals[0, 0] == pytest.approx(60.0 / 2.5, abs=1.5)


def test_a_corner_is_cut_inside_the_waypoint_radius() -> None:
    wp = np.array([[(0.0, 0.0, 20.0), (50.0, 0.0, 20.0), (50.0, 50.0, 20.0)]])
    flight = fly(wp, np.array([[2.0, 2.0]]), np.zeros((1, 2)), MODEL, planned_s=50.0)
    xy = flight.xyz[0, :, :2]
    corner = np.hypot(xy[:, 0] - 50.0, xy[:, 1]).min()
    assert 0.0 < corner < MODEL.waypoint_radius_m  # turned before reaching it
    assert (xy[:, 0] < 50.0 + 0.5).all()  # and hardly overshot at 2 m/s


def test_leg_commands_keep_the_planned_times() -> None:
    # UAV 0 flies 50 m horizontally (and 10 m up) in 100 s: 0.5 m/s horizontal, no hold.
    # UAV 1 flies 10 m in 100 s: below the 0.2 m/s minimum, so 0.2 m/s and a 50 s hold.
    # UAV 2 hovers: the minimum speed and the whole 100 s as a hold.
    xyz = np.array(
        [
            [(0.0, 0.0, 0.0), (30.0, 40.0, 10.0)],
            [(0.0, 10.0, 0.0), (10.0, 10.0, 0.0)],
            [(0.0, 20.0, 0.0), (0.0, 20.0, 0.0)],
        ]
    )
    speeds, holds = leg_commands(xyz, np.array([100.0]), MODEL)
    np.testing.assert_allclose(speeds, [[0.5], [0.2], [0.2]])
    np.testing.assert_allclose(holds, [[0.0], [50.0], [100.0]])


def test_a_uav_that_should_hover_waits_for_the_formation() -> None:
    # Leg 0: UAV 0 flies 20 m, UAV 1 stays put; leg 1: both fly 20 m. Without the hold UAV 1
    # would leave at once and reach its last waypoint about 100 s early.
    xyz = np.array(
        [
            [(0.0, 0.0, 20.0), (20.0, 0.0, 20.0), (40.0, 0.0, 20.0)],
            [(0.0, 10.0, 20.0), (0.0, 10.0, 20.0), (20.0, 10.0, 20.0)],
        ]
    )
    times = np.array([100.0, 20.0])
    speeds, holds = leg_commands(xyz, times, MODEL)
    flight = fly(xyz, speeds, holds, MODEL, planned_s=120.0)
    assert flight.arrivals[1, 1] == pytest.approx(120.0, abs=3.0)
    # UAV 0 starts its faster leg inside the waypoint radius, 2 m early at 0.2 m/s: up to 10 s
    # ahead, as ArduCopter would be; without the hold UAV 1 would be 100 s ahead.
    assert abs(flight.arrivals[0, 1] - flight.arrivals[1, 1]) < 10.0
    unheld = fly(xyz, speeds, np.zeros_like(holds), MODEL, planned_s=120.0)
    assert unheld.arrivals[1, 1] < 30.0
