"""The approach to a seat from its open side, the last stretch straight at it, and guidance
that brings a veered user back onto the line and turns at the waypoint, not past it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from navigation.config import NavConfig
from navigation.guidance import Guidance
from navigation.plan import plan_to_seat
from seatcane_common.grid import open_side
from sim.groundtruth import rasterize_venue
from sim.venues import parse_venue

# A chair at a table, its back to the room's north half; another chair against the east
# wall, facing west. The user starts south of the table: the straight way to the first chair
# runs past the table's corner. The north wall is 2.1 m past the lead-in point, beyond the
# walking cane's reach there (1.4 m from the body).
CAFE_CORNER = """
walls: [[0, 0], [6, 0], [6, 6], [0, 6]]
objects:
  - {id: table, class: dining table, pose: [2.5, 2.5, 0], size: [0.8, 0.8, 0.75]}
  - {id: chair, class: chair, pose: [2.5, 3.25, -1.5708]}
  - {id: by_wall, class: chair, pose: [5.7, 1.5, 3.1416]}
start: {pose: [2.5, 0.8, 1.5708]}
"""
CHAIR_RADIUS_M = 0.32   # the session's chair footprint (``session.seat_radius``)


def _angle_deg(a: float, b: float) -> float:
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


def test_the_open_side_is_away_from_the_table_and_from_the_wall() -> None:
    grid = rasterize_venue(parse_venue(CAFE_CORNER))
    at_table = open_side(grid, np.array([2.5, 3.25]), CHAIR_RADIUS_M)
    by_wall = open_side(grid, np.array([5.7, 1.5]), CHAIR_RADIUS_M)
    assert at_table is not None and by_wall is not None
    # North, away from the table (south of it), within the fan's half-width.
    assert _angle_deg(at_table, math.pi / 2) < 30.0
    # West, away from the wall.
    assert _angle_deg(by_wall, math.pi) < 30.0


def test_the_walk_ends_straight_at_the_seats_open_side() -> None:
    grid = rasterize_venue(parse_venue(CAFE_CORNER))
    seat = np.array([2.5, 3.25])
    plan = plan_to_seat(grid, (2.5, 0.8, math.pi / 2), (2.5, 3.25), CHAIR_RADIUS_M, "chair",
                        NavConfig())
    assert plan.plan.found
    waypoints = plan.plan.waypoints
    goal = np.asarray(waypoints[-1])
    # The approach point is on the open (north) side, not at the table.
    assert goal[1] > seat[1] + CHAIR_RADIUS_M
    # The last stretch comes in along the approach line (seat → approach point).
    axis = math.atan2(*(goal - seat)[::-1])
    last = np.asarray(waypoints[-1]) - np.asarray(waypoints[-2])
    assert _angle_deg(math.atan2(last[1], last[0]) + math.pi, axis) <= \
        NavConfig().approach_straight_deg + 1.0
    assert all(plan.cspace.segment_free(a, b) for a, b in itertools.pairwise(waypoints))


def test_without_a_lead_in_the_last_stretch_comes_in_from_the_side() -> None:
    """What the lead-in changes: with it off, the path turns onto the seat at the corner."""
    grid = rasterize_venue(parse_venue(CAFE_CORNER))
    plan = plan_to_seat(grid, (2.5, 0.8, math.pi / 2), (2.5, 3.25), CHAIR_RADIUS_M, "chair",
                        NavConfig(approach_lead_in_m=0.0))
    waypoints = plan.plan.waypoints
    goal, seat = np.asarray(waypoints[-1]), np.array([2.5, 3.25])
    axis = math.atan2(*(goal - seat)[::-1])
    last = np.asarray(waypoints[-1]) - np.asarray(waypoints[-2])
    assert _angle_deg(math.atan2(last[1], last[0]) + math.pi, axis) > \
        NavConfig().approach_straight_deg


def test_no_lead_in_whose_cane_would_meet_the_wall_beyond_it() -> None:
    """The same room a metre shallower: the north wall 0.5 m past the lead-in point. Walked
    in to it, the cane's tip would meet the wall before the user turns for the seat, so
    the walk comes in from the side, as the plain path does, its cane over free floor past
    the approach point (``navigation.plan._lead_in_touches_less``)."""
    shallow = CAFE_CORNER.replace("[6, 6], [0, 6]", "[6, 5], [0, 5]")
    grid = rasterize_venue(parse_venue(shallow))
    seat = np.array([2.5, 3.25])
    led = plan_to_seat(grid, (2.5, 0.8, math.pi / 2), tuple(seat), CHAIR_RADIUS_M, "chair",
                       NavConfig())
    plain = plan_to_seat(grid, (2.5, 0.8, math.pi / 2), tuple(seat), CHAIR_RADIUS_M,
                         "chair", NavConfig(approach_lead_in_m=0.0))
    assert led.plan.found
    assert np.allclose(np.asarray(led.plan.waypoints), np.asarray(plain.plan.waypoints))
    # In the deep room the lead-in is taken (the test above): the same seat, the same start.
    deep = plan_to_seat(rasterize_venue(parse_venue(CAFE_CORNER)), (2.5, 0.8, math.pi / 2),
                        tuple(seat), CHAIR_RADIUS_M, "chair", NavConfig())
    assert len(deep.plan.waypoints) != len(plain.plan.waypoints) or not np.allclose(
        np.asarray(deep.plan.waypoints), np.asarray(plain.plan.waypoints))


def test_a_veered_user_is_steered_back_onto_the_line() -> None:
    waypoints = [np.array([0.0, 0.0]), np.array([4.0, 0.0]), np.array([4.0, 3.0])]
    config = NavConfig()
    guidance = Guidance(waypoints, np.array([4.0, 4.0]), 0.3, config)
    # 0.4 m left of the line, heading along it: the waypoint 3 m ahead is 8° off, the line
    # (a metre on) 22° off — a soft right turn back onto it.
    step = guidance.update((1.0, 0.4, 0.0))
    assert math.degrees(step.bearing_error) == pytest.approx(-math.degrees(math.atan2(0.4, 1.0)),
                                                             abs=0.5)
    plain = Guidance(waypoints, np.array([4.0, 4.0]), 0.3, config.model_copy(
        update={"lookahead_m": 0.0})).update((1.0, 0.4, 0.0))
    assert abs(plain.bearing_error) < abs(step.bearing_error)


def test_a_waypoint_counts_as_reached_where_the_user_will_be_when_the_code_is_felt() -> None:
    waypoints = [np.array([0.0, 0.0]), np.array([4.0, 0.0]), np.array([4.0, 3.0])]
    # 0.7 m short of the corner, walking at it: 0.56 m more before a code given now is felt.
    early = Guidance(waypoints, np.array([4.0, 4.0]), 0.3, NavConfig())
    assert early.update((3.3, 0.0, 0.0), lead_m=0.56).target_index == 2
    late = Guidance(waypoints, np.array([4.0, 4.0]), 0.3, NavConfig())
    assert late.update((3.3, 0.0, 0.0), lead_m=0.0).target_index == 1
