"""Clearance-aware paths: the clearance-weighted grid path, the pruning that keeps it, and
what they buy against the length-only planner."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from navigation.clearance import (
    clearance_at,
    clearance_factor,
    grid_path,
    prune_keeping_clearance,
    roomier_turn_side,
    segment_samples,
    sweep_hits,
    sweep_touches,
    things_swept,
    turn_sweep_hits,
    walk_end_hits,
)
from navigation.config import NavConfig, PlannerKind
from navigation.cspace import ConfigurationSpace
from navigation.planner import plan_path
from navigation.shortest import shortest_path
from sim.groundtruth import rasterize_venue
from sim.venues import parse_venue

BODY_M = NavConfig().body_radius_m
COMFORTABLE_M = NavConfig().comfortable_clearance_m
# A grid path is judged on the grid: clearances are read per 5 cm cell, so half a cell.
CELL_SLACK_M = 0.025

# A pillar in the middle of an open room: the straight line passes it at 0.1 m.
PILLAR = """
walls: [[0, 0], [7, 0], [7, 4], [0, 4]]
objects:
  - {id: pillar, class: box, pose: [3.5, 2.1, 0], size: [1.0, 1.0, 1.0]}
start: {pose: [1.0, 2.0, 0.0]}
"""
# A wall across the room with a 0.9 m door: no way keeps 0.5 m, the door's middle keeps most.
DOOR = """
walls: [[0, 0], [6, 0], [6, 5], [0, 5]]
objects:
  - {id: left, class: wall, pose: [1.3, 2.5, 0], size: [2.6, 0.2, 2.5]}
  - {id: right, class: wall, pose: [4.75, 2.5, 0], size: [2.5, 0.2, 2.5]}
start: {pose: [1.0, 1.0, 1.57]}
"""


def _cspace(text: str) -> ConfigurationSpace:
    return ConfigurationSpace(rasterize_venue(parse_venue(text)), BODY_M)


def _clearances(cspace: ConfigurationSpace, path: list[np.ndarray]) -> np.ndarray:
    samples = np.vstack([segment_samples(a, b, cspace.segment_step)
                         for a, b in itertools.pairwise(path)])
    return clearance_at(cspace, samples)


def test_the_factor_is_one_at_comfort_and_rises_to_one_plus_the_weight_at_the_body() -> None:
    clearance = np.array([0.2, BODY_M, 0.4, 0.45, COMFORTABLE_M, 1.0])
    factor = clearance_factor(clearance, BODY_M, COMFORTABLE_M, 4.0)
    assert factor[0] == factor[1] == pytest.approx(5.0)
    assert factor[4] == factor[5] == 1.0
    assert np.all(np.diff(factor) <= 0)   # never cheaper to walk closer


def test_the_path_past_a_pillar_keeps_the_comfortable_clearance_the_length_only_one_does_not(
) -> None:
    cspace = _cspace(PILLAR)
    start, goal = np.array([1.0, 2.0]), np.array([6.0, 2.0])
    ours = plan_path(cspace, start, goal, NavConfig())
    length_only = plan_path(cspace, start, goal, NavConfig(planner=PlannerKind.RRT_STAR,
                                                           seed=3, max_iterations=4000))
    assert ours.found and length_only.found
    ours_min = _clearances(cspace, ours.waypoints).min()
    assert ours_min >= COMFORTABLE_M - CELL_SLACK_M
    # The length-only path hugs the pillar (kept just clear of the body's limit).
    assert _clearances(cspace, length_only.waypoints).min() < 0.42
    # The price: a little length (the pillar is passed 0.15 m wider on both corners).
    shortest, _ = shortest_path(cspace, start, goal)
    assert ours.length_m / shortest < 1.06
    assert all(cspace.segment_free(a, b) for a, b in itertools.pairwise(ours.waypoints))


def test_a_narrow_door_is_passed_through_its_middle() -> None:
    cspace = _cspace(DOOR)
    start, goal = np.array([1.0, 1.0]), np.array([5.0, 4.0])
    plan = plan_path(cspace, start, goal, NavConfig())
    assert plan.found
    clearance = _clearances(cspace, plan.waypoints)
    # The door (x 2.6–3.5) leaves 0.45 m each side of its middle: the path uses it all.
    assert clearance.min() >= 0.45 - 2 * CELL_SLACK_M
    crossing = [p for p in _dense(plan.waypoints) if abs(p[1] - 2.5) < 0.05]
    assert crossing and all(abs(p[0] - 3.05) < 0.1 for p in crossing)


def _dense(path: list[np.ndarray]) -> list[np.ndarray]:
    return list(np.vstack([segment_samples(a, b, 0.01) for a, b in itertools.pairwise(path)]))


def test_pruning_keeps_the_clearance_the_dense_path_had_and_drops_the_rest() -> None:
    cspace = _cspace(PILLAR)
    raw = grid_path(cspace, np.array([1.0, 2.0]), np.array([6.0, 2.0]), COMFORTABLE_M, 4.0)
    assert raw is not None and len(raw) > 50
    pruned = prune_keeping_clearance(raw, cspace, COMFORTABLE_M)
    assert len(pruned) <= 6
    assert np.array_equal(pruned[0], raw[0]) and np.array_equal(pruned[-1], raw[-1])
    wanted = min(COMFORTABLE_M, _clearances(cspace, raw).min())
    assert _clearances(cspace, pruned).min() >= wanted - CELL_SLACK_M


def test_the_grid_path_is_deterministic_and_refuses_an_enclosed_goal() -> None:
    cspace = _cspace(PILLAR)
    start, goal = np.array([1.0, 2.0]), np.array([6.0, 2.0])
    first = grid_path(cspace, start, goal, COMFORTABLE_M, 4.0)
    second = grid_path(cspace, start, goal, COMFORTABLE_M, 4.0)
    assert first is not None and second is not None
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    # Inside the pillar: no free cell there.
    assert grid_path(cspace, start, np.array([3.5, 2.1]), COMFORTABLE_M, 4.0) is None


def test_every_segment_of_a_grid_path_is_free_for_the_body_even_past_corners() -> None:
    """A diagonal step between two free cells that cuts a blocked cell's corner is not a
    free segment: guidance would find its own path blocked and replan forever."""
    cspace = _cspace(DOOR)
    for goal in (np.array([5.0, 4.0]), np.array([1.0, 4.2]), np.array([3.0, 4.5])):
        raw = grid_path(cspace, np.array([1.0, 1.0]), goal, COMFORTABLE_M, 4.0)
        assert raw is not None
        assert all(cspace.segment_free(a, b) for a, b in itertools.pairwise(raw))
        plan = plan_path(cspace, np.array([1.0, 1.0]), goal, NavConfig())
        assert all(cspace.segment_free(a, b) for a, b in itertools.pairwise(plan.waypoints))


# Open floor, a 0.2 m post at (3.3, 2.0): 1.3 m ahead of a user standing at (2.0, 2.0).
POST = """
walls: [[0, 0], [6, 0], [6, 4], [0, 4]]
objects:
  - {id: post, class: box, pose: [3.3, 2.0, 0], size: [0.2, 0.2, 1.0]}
start: {pose: [1.0, 2.0, 0.0]}
"""
REACH_M = NavConfig().turn_sweep_reach_m


def test_a_turn_in_place_sweeps_out_to_the_canes_tip_past_the_hand() -> None:
    """The held cane reaches from the hand, 0.3 m ahead of the body, 1.1 m on: its tip 1.4 m
    out. A post 1.3 m off is in the sweep of a turn past it; one 1.6 m off is not."""
    cspace = _cspace(POST)
    user = np.array([2.0, 2.0])
    assert turn_sweep_hits(cspace, user, np.radians(-60), np.radians(60), REACH_M) > 0
    assert turn_sweep_hits(cspace, user, np.radians(30), np.radians(150), REACH_M) == 0
    farther = np.array([1.7, 2.0])
    assert turn_sweep_hits(cspace, farther, np.radians(-60), np.radians(60), REACH_M) == 0


def test_the_walking_cane_reaches_past_a_turn_short_of_what_is_ahead() -> None:
    """Walking in towards the post and turning 1.3 m short of it, the cane, swept ahead, has
    touched it before the body stands on the turn; walking in alongside it, not."""
    cspace = _cspace(POST)
    turn = np.array([2.0, 2.0])
    assert walk_end_hits(cspace, turn, 0.0, REACH_M, 20.0) > 0
    assert walk_end_hits(cspace, turn, np.radians(90), REACH_M, 20.0) == 0
    assert walk_end_hits(cspace, turn, 0.0, REACH_M, 0.0) > 0       # the cane held straight


def test_a_turn_whose_short_way_sweeps_the_post_goes_the_long_way_round() -> None:
    """Standing 1.3 m short of the post, facing 60° right of it, a turn to 60° left of it
    sweeps the held cane over it the short way (left, through 0°) and not the long way
    (right, through 180°: the room there is empty for 2 m): right, the long way. A turn
    whose short way is clear, or whose long way would add more than allowed, stays the
    short way."""
    cspace = _cspace(POST)
    user = np.array([2.0, 2.0])
    assert roomier_turn_side(cspace, user, np.radians(-60), np.radians(120), REACH_M,
                             360.0) == -1
    assert roomier_turn_side(cspace, user, np.radians(30), np.radians(100), REACH_M,
                             360.0) is None                  # past nothing the short way
    # The long way here is 120° more than the short: more than 90° is too far.
    assert roomier_turn_side(cspace, user, np.radians(-60), np.radians(120), REACH_M,
                             90.0) is None


def test_a_cane_resting_on_the_wall_at_the_start_of_a_turn_touches_nothing_new() -> None:
    """Facing the wall 1 m off (the cane's tip on it), a quarter turn away from it sweeps
    occupied cells (the wall, as the cane comes off it) yet comes onto nothing; turned on
    past the post, it comes onto the post once."""
    cspace = _cspace(POST)
    user = np.array([2.5, 1.0])   # the post 1.28 m off, 51° left of the wall's x axis
    assert sweep_hits(cspace, user, np.radians(-90), np.radians(90), REACH_M) > 0
    assert sweep_touches(cspace, user, np.radians(-90), np.radians(90), REACH_M) == 0
    assert sweep_touches(cspace, user, np.radians(-90), np.radians(150), REACH_M) == 1


ALCOVE = """
name: alcove
description: a room with a narrow alcove in its south wall, and a post
walls: [[0, 0], [2.1, 0], [2.1, -0.8], [2.5, -0.8], [2.5, 0], [6, 0], [6, 4], [0, 4]]
objects:
  - {id: post, class: box, pose: [2.3, 1.9, 0], size: [0.2, 0.2, 1.0]}
start: {pose: [2.3, 0.7, 0.0]}
"""
SAME_CONTACT_DEG = NavConfig().turning.same_contact_deg


def test_the_cane_back_on_the_same_wall_past_an_alcove_is_one_contact() -> None:
    """Standing 0.7 m from the south wall with the cane on it (facing 135° right of east),
    a turn left along the wall passes the alcove (the tip off the wall for a few degrees)
    and comes back onto it: the contact still going on, nothing new, where the cane coming
    back counts only past ``same_contact_deg``. So a turn to 60° goes that way, the long way
    round, and not the short way past the post 1.2 m north; counted ray run by ray run,
    the wall twice, it would not."""
    cspace = _cspace(ALCOVE)
    user = np.array([2.3, 0.7])
    heading = np.radians(-135)
    along_the_wall = np.radians(195)
    on_and_off = _runs_on_and_off(cspace, user, heading, along_the_wall)
    assert on_and_off == ["wall", "free", "wall", "free"]   # the alcove between
    assert sweep_touches(cspace, user, heading, along_the_wall, REACH_M, SAME_CONTACT_DEG) == 0
    assert sweep_touches(cspace, user, heading, along_the_wall, REACH_M, 0.0) == 1
    error = np.radians(60) - heading   # 195°: the short way is right, past the post
    assert roomier_turn_side(cspace, user, heading, error, REACH_M, 120.0,
                             SAME_CONTACT_DEG) == 1
    assert roomier_turn_side(cspace, user, heading, error, REACH_M, 120.0, 0.0) is None


def _runs_on_and_off(cspace: ConfigurationSpace, at: np.ndarray, heading: float,
                     turn: float) -> list[str]:
    """The sweep's rays, run by run: on the wall or free (nothing else lies that way)."""
    runs: list[str] = []
    for on in things_swept(cspace, at, heading, turn, REACH_M):
        state = "wall" if on else "free"
        if not runs or runs[-1] != state:
            runs.append(state)
    return runs
