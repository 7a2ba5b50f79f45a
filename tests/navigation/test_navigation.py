"""Planning, pruning, approach points, guidance and the verbal overview."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from navigation.config import NavConfig, PlannerKind
from navigation.cspace import ConfigurationSpace
from navigation.goal import approach_candidates
from navigation.guidance import Guidance, ReplanReason, bearing_error
from navigation.overview import clock_hour, overview_sentence
from navigation.planner import NoPathReason, plan_path
from navigation.prune import path_length, prune_path
from navigation.shortest import shortest_path
from seatcane.runners.nav_venue import plan_in_venue
from seatcane_common.grid import CellState, GridMap
from sim.groundtruth import rasterize_venue
from sim.venues import Venue, load_venue, parse_venue

# Reproducible plans: a seed and an iteration cap instead of a wall-clock budget.
CONFIG = NavConfig(planner=PlannerKind.RRT_STAR, seed=3, max_iterations=4000)
# The acceptance: pruned paths within 5 % of the shortest (Lazy Theta*, itself within a
# fraction of a percent of the Euclidean optimum on the grid).
MAX_RATIO = 1.05


def _cspace(venue: Venue) -> ConfigurationSpace:
    return ConfigurationSpace(rasterize_venue(venue), CONFIG.body_radius_m)


def _all_segments_free(cspace: ConfigurationSpace, path: list[np.ndarray]) -> bool:
    return all(cspace.segment_free(a, b) for a, b in itertools.pairwise(path))


@pytest.mark.parametrize("room", ["room1", "room2", "room3"])
def test_paths_to_the_expected_seats_are_free_short_and_reach_the_approach(room: str) -> None:
    venue = load_venue(room)
    seat_id = venue.expected_preferred[0]
    run = plan_in_venue(venue, CONFIG, seat_id=seat_id)
    cspace = _cspace(venue)
    assert run.plan.found, run.plan.reason
    assert _all_segments_free(cspace, run.plan.waypoints)
    assert _all_segments_free(cspace, run.plan.raw)
    assert np.allclose(run.plan.waypoints[-1], run.goal)
    seat = venue.object(seat_id)
    reach = math.dist(run.goal, seat.position) - seat.footprint_radius()
    assert reach <= CONFIG.seat_reach_m + 1e-9  # the cane can touch the seat from there
    assert run.plan.length_m <= MAX_RATIO * run.shortest_m


OBSTACLE_COURSE = """
walls: [[0, 0], [6, 0], [6, 6], [0, 6]]
objects:
  - {id: w1, class: wall, pose: [2.0, 2.2, 0], size: [4.0, 0.2, 2.5]}
  - {id: w2, class: wall, pose: [4.0, 4.0, 0], size: [4.0, 0.2, 2.5]}
  - {id: b1, class: box, pose: [4.8, 1.0, 0], size: [0.5, 0.5, 0.5]}
start: {pose: [1.0, 0.8, 1.57]}
"""


@pytest.mark.parametrize("planner", list(PlannerKind))
def test_a_winding_course(planner: PlannerKind) -> None:
    venue = parse_venue(OBSTACLE_COURSE)
    cspace = _cspace(venue)
    start, goal = np.array([1.0, 0.8]), np.array([1.0, 5.2])
    config = NavConfig(seed=2, planner=planner, time_budget_s=0.5)
    plan = plan_path(cspace, start, goal, config)
    shortest, _ = shortest_path(cspace, start, goal)
    assert plan.found and _all_segments_free(cspace, plan.waypoints)
    assert len(plan.waypoints) < len(plan.raw)  # pruning dropped waypoints
    assert plan.length_m <= MAX_RATIO * shortest, (plan.length_m, shortest)
    assert plan.tree  # the planner data is kept for the viewer


@pytest.mark.parametrize("planner", [PlannerKind.RRT_STAR, PlannerKind.BIT_STAR])
def test_reproducible_with_a_seed(planner: PlannerKind) -> None:
    cspace = _cspace(parse_venue(OBSTACLE_COURSE))
    config = NavConfig(planner=planner, seed=5, max_iterations=3000)
    a = plan_path(cspace, np.array([1.0, 0.8]), np.array([1.0, 5.2]), config)
    b = plan_path(cspace, np.array([1.0, 0.8]), np.array([1.0, 5.2]), config)
    assert a.found and [p.tolist() for p in a.raw] == [p.tolist() for p in b.raw]


def test_no_path_is_a_clear_result_never_a_path_through_a_wall() -> None:
    closed = parse_venue("walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\n"
                         "objects: [{id: w, class: wall, pose: [3, 3, 1.5708], "
                         "size: [6.0, 0.2, 2.5]}]\nstart: {pose: [1, 3, 0]}\n")
    cspace = _cspace(closed)
    behind = plan_path(cspace, np.array([1.0, 3.0]), np.array([5.0, 3.0]), CONFIG)
    assert not behind.found and behind.reason is NoPathReason.GOAL_ENCLOSED
    assert behind.waypoints == []
    assert plan_path(cspace, np.array([2.9, 3.0]), np.array([1.0, 1.0]), CONFIG).reason is \
        NoPathReason.START_IN_COLLISION
    assert plan_path(cspace, np.array([1.0, 3.0]), np.array([3.0, 3.0]), CONFIG).reason is \
        NoPathReason.GOAL_IN_COLLISION


def test_unknown_space_is_blocked_by_default() -> None:
    states = np.zeros((60, 60), dtype=np.int8)
    states[:, 28:32] = CellState.UNKNOWN  # a band the camera never saw
    grid = GridMap(states, 0.05, (0.0, 0.0))
    blocked = ConfigurationSpace(grid, 0.2)
    assert plan_path(blocked, np.array([0.5, 1.5]), np.array([2.5, 1.5]), CONFIG).reason is \
        NoPathReason.GOAL_ENCLOSED
    open_space = ConfigurationSpace(grid, 0.2, unknown_is_obstacle=False)
    assert plan_path(open_space, np.array([0.5, 1.5]), np.array([2.5, 1.5]), CONFIG).found


def test_pruning_drops_what_it_can_and_keeps_corners() -> None:
    zigzag = [np.array([0.0, 0.0]), np.array([1.0, 0.2]), np.array([2.0, -0.1]),
              np.array([3.0, 0.0])]
    assert len(prune_path(zigzag, lambda a, b: True)) == 2
    corner = [np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([1.0, 1.0])]
    assert len(prune_path(corner, lambda a, b: False)) == 3
    assert path_length(corner) == pytest.approx(2.0)


def test_approach_point_prefers_the_front_then_the_open_side() -> None:
    free_room = parse_venue("walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\n"
                            "objects: [{id: c1, class: chair, pose: [3, 3, 0]}]\n"
                            "start: {pose: [1, 1, 0]}\n")
    cspace = _cspace(free_room)
    seat = free_room.object("c1")
    best = approach_candidates(cspace, np.array(seat.position), seat.footprint_radius(),
                               np.array([1.0, 1.0]), 0.6, seat.yaw)[0]
    assert best[0] > 3.3 and abs(best[1] - 3.0) < 0.2  # in front (+x), facing it
    blocked = parse_venue("walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\n"
                          "objects: [{id: c1, class: chair, pose: [3, 3, 0]},"
                          " {id: b1, class: box, pose: [3.75, 3, 0], size: [1.2, 0.3, 0.5]}]\n"
                          "start: {pose: [1, 1, 0]}\n")
    cspace = _cspace(blocked)
    candidates = approach_candidates(cspace, np.array([3.0, 3.0]), 0.32,
                                     np.array([1.0, 1.0]), 0.6, 0.0)
    assert candidates and candidates[0][0] < 3.4  # the front is taken: a side instead
    unknown_yaw = approach_candidates(_cspace(free_room), np.array([3.0, 3.0]), 0.32,
                                      np.array([1.0, 1.0]), 0.6, None)[0]
    assert unknown_yaw[0] < 3.0 and unknown_yaw[1] < 3.0  # the side nearest the user


def test_guidance_bearing_waypoints_arrival_and_replanning() -> None:
    assert bearing_error((0.0, 0.0, 0.0), np.array([1.0, 1.0])) == pytest.approx(math.pi / 4)
    assert bearing_error((0.0, 0.0, 0.0), np.array([-1.0, 0.0])) == pytest.approx(math.pi)
    assert bearing_error((0.0, 0.0, math.pi / 2), np.array([1.0, 0.0])) == \
        pytest.approx(-math.pi / 2)
    path = [np.array([0.5, 0.5]), np.array([2.5, 0.5]), np.array([2.5, 2.5])]
    guidance = Guidance(path, np.array([2.5, 3.2]), 0.3, NavConfig())
    step = guidance.update((0.5, 0.5, 0.0))
    assert step.target_index == 1 and step.bearing_error == pytest.approx(0.0)
    assert step.distance_to_go_m == pytest.approx(4.0)
    assert step.time_to_go_s == pytest.approx(4.0 / 0.7)
    step = guidance.update((2.3, 0.55, 0.0))
    assert step.waypoint_reached and step.target_index == 2
    assert step.bearing_error == pytest.approx(math.pi / 2, abs=0.2)
    assert guidance.update((2.5, 2.4, math.pi / 2)).arrived
    off = Guidance(path, np.array([2.5, 3.2]), 0.3).update((1.5, 1.6, 0.0))
    assert off.replan is ReplanReason.OFF_PATH
    # The turn reached ahead of time (0.7 m on, where a code given now takes effect): the
    # user, 0.7 m short of it on the segment into it, is on the path, not 0.7 m off it.
    early = Guidance(path, np.array([2.5, 3.2]), 0.3)
    step = early.update((1.8, 0.5, 0.0), lead_m=0.7)
    assert step.waypoint_reached and step.target_index == 2 and step.replan is None
    assert early.update((1.9, 0.5, 0.0), lead_m=0.7).replan is None
    # Walked on past the turn along the old line: off the path once 0.6 m past it.
    assert early.update((2.9, 0.5, 0.0)).replan is None
    assert early.update((3.2, 0.5, 0.0)).replan is ReplanReason.OFF_PATH
    # A box appears on the path: the map changes and guidance asks for a new plan.
    room = parse_venue("walls: [[0, 0], [4, 0], [4, 4], [0, 4]]\nobjects: []\n"
                       "start: {pose: [0.5, 0.5, 0]}\n")
    boxed = parse_venue("walls: [[0, 0], [4, 0], [4, 4], [0, 4]]\n"
                        "objects: [{id: b, class: box, pose: [1.5, 0.55, 0]}]\n"
                        "start: {pose: [0.5, 0.5, 0]}\n")
    clear = Guidance(path, np.array([2.5, 3.2]), 0.3)
    assert clear.update((0.6, 0.55, 0.0), _cspace(room)).replan is None
    assert clear.update((0.6, 0.55, 0.0), _cspace(boxed)).replan is ReplanReason.BLOCKED
    replanned = plan_path(_cspace(boxed), np.array([0.6, 0.9]), np.array([2.5, 2.5]), CONFIG)
    assert replanned.found and _all_segments_free(_cspace(boxed), replanned.waypoints)


@pytest.mark.parametrize(("bearing_deg", "hour"), [
    (0, 12), (-30, 1), (-90, 3), (-100, 3), (-106, 4), (180, 6), (-180, 6), (90, 9), (30, 11),
    (14, 12), (-14, 12), (16, 11), (345, 12), (-345, 12),
])
def test_clock_directions(bearing_deg: float, hour: int) -> None:
    assert clock_hour(math.radians(bearing_deg)) == hour


def test_overview_sentences() -> None:
    assert overview_sentence("chair", (0.0, 0.0, 0.0), (1.5, -2.6), False) == \
        "Chair found about 3 meters away in the 2 o'clock direction"
    assert overview_sentence("couch", (1.0, 1.0, math.pi / 2), (1.1, 1.6), True) == \
        "Couch found about 1 meter away in the 12 o'clock direction, with obstacles in the path"
    assert overview_sentence("chair", (0.0, 0.0, 0.0), (0.1, 0.0), False).startswith(
        "Chair found about 1 meter away")  # never "0 meters"
    assert overview_sentence("chair", (0.0, 0.0, 0.0), (3.0, 0.0), False, True) == \
        "Chair found about 3 meters away in the 12 o'clock direction, with a narrow passage"
    assert overview_sentence("chair", (0.0, 0.0, 0.0), (3.0, 0.0), True, True).endswith(
        ", with obstacles in the path and a narrow passage")


def _two_rooms(door_m: float) -> GridMap:
    """Two 3 × 4 m rooms side by side (x 0–3 and 3.2–6.2), joined by a door ``door_m`` wide
    in the 0.2 m wall between them; 5 cm cells, walls round both."""
    states = np.zeros((80, 124), dtype=np.int8)            # 6.2 m × 4 m
    states[[0, -1], :] = CellState.OCCUPIED
    states[:, [0, -1]] = CellState.OCCUPIED
    states[:, 60:64] = CellState.OCCUPIED                  # the wall, x 3.0–3.2
    half = round(door_m / 0.05 / 2)
    states[40 - half:40 + half, 60:64] = CellState.FREE    # the door, centred at y = 2
    return GridMap(states, 0.05, (0.0, 0.0))


@pytest.mark.parametrize(("door_m", "narrow"), [(0.9, True), (1.6, False)])
def test_a_narrow_door_on_the_way_is_said_aloud(door_m: float, narrow: bool) -> None:
    """Through a 0.9 m door the cane (±0.41 m of sweep) cannot swing freely: the user is told
    ("… with a narrow passage"); through a 1.6 m door there is room. The seat's own
    surroundings do not count: the user walks up to it."""
    from navigation.plan import plan_to_seat

    config = NavConfig(max_iterations=3000)
    plan = plan_to_seat(_two_rooms(door_m), (1.0, 2.0, 0.0), (5.2, 2.0), 0.3, "chair",
                        config)
    assert plan.plan.found
    assert plan.narrow is narrow and plan.narrowest_m is not None
    assert ("narrow passage" in plan.overview) is narrow
    if narrow:
        assert plan.narrowest_m == pytest.approx(0.45, abs=0.06)   # half the door, ± a cell


def _tucked_in(partition: bool) -> GridMap:
    """A seat at (3, 3) at the end of a corridor 0.6 m wide running 1.1 m west from it (a
    chair between a desk's end and a seated person): a body 0.7 m across stops where the
    corridor opens, 1.05 m from the seat's edge. Optionally a partition across it."""
    states = np.zeros((120, 120), dtype=np.int8)          # 6 m × 6 m at 5 cm
    yy, xx = np.mgrid[0:120, 0:120]
    x, y = (xx + 0.5) * 0.05, (yy + 0.5) * 0.05
    states[(np.abs(y - 3.0) >= 0.3) & (np.abs(y - 3.0) < 1.0) & (x > 1.9) & (x < 4.0)] = \
        CellState.OCCUPIED                                  # the corridor's sides
    states[(x > 3.3) & (x < 4.0) & (np.abs(y - 3.0) < 1.0)] = CellState.OCCUPIED  # its end
    states[np.hypot(x - 3.0, y - 3.0) < 0.3] = CellState.OCCUPIED    # the seat
    if partition:
        states[(np.abs(x - 2.25) < 0.05) & (np.abs(y - 3.0) < 0.3)] = CellState.OCCUPIED
    return GridMap(states, 0.05, (0.0, 0.0))


def test_a_tucked_in_seat_is_approached_to_within_the_canes_reach() -> None:
    from navigation.plan import plan_to_seat

    config = CONFIG.model_copy(update={"body_radius_m": 0.35})
    start = (0.6, 3.0, 0.0)
    plan = plan_to_seat(_tucked_in(False), start, (3.0, 3.0), 0.4, "chair", config)
    # No spot for the body within the arm's 0.6 m of the seat's edge: one within the cane's.
    assert plan.plan.found and plan.cane_approach
    gap = math.dist(plan.goal, (3.0, 3.0)) - 0.4
    assert config.seat_reach_m < gap <= config.cane_reach_m + 1e-9
    guidance = Guidance(plan.plan.waypoints, np.array([3.0, 3.0]), 0.4, config,
                        cane_approach=plan.cane_approach)
    assert not guidance.update((1.0, 3.0, 0.0)).arrived     # on the way
    assert guidance.update((plan.goal[0], plan.goal[1], 0.0)).arrived   # at the path's end
    # Without the fallback there is none; nor through a partition the cane cannot pass.
    none = plan_to_seat(_tucked_in(False), start, (3.0, 3.0), 0.4, "chair",
                        config.model_copy(update={"cane_reach_m": None}))
    assert none.plan.reason is NoPathReason.GOAL_ENCLOSED
    walled = plan_to_seat(_tucked_in(True), start, (3.0, 3.0), 0.4, "chair", config)
    assert walled.plan.reason is NoPathReason.GOAL_ENCLOSED


def test_a_path_drawn_close_past_a_corner_is_not_a_narrow_passage() -> None:
    """From one room's top corner to the other's the shortest path hugs the door's top jamb
    (closer than the cane's comfortable clearance), but a wider way exists: the venue forces
    no narrow passage, so none is announced; the clearance is reported all the same."""
    from navigation.plan import plan_to_seat

    config = NavConfig(max_iterations=3000)
    plan = plan_to_seat(_two_rooms(1.6), (1.5, 3.4, 0.0), (4.9, 3.4), 0.3, "chair", config)
    assert plan.plan.found and plan.narrowest_m is not None
    assert plan.narrowest_m < config.comfortable_clearance_m
    assert not plan.narrow and "narrow" not in plan.overview


def test_a_seat_against_the_wall_of_the_next_room_still_gets_its_narrow_door_said() -> None:
    """The seat stands against the far side of the wall the user stands beside: as the crow
    flies its surroundings reach into the user's room, but walking, the only way is the
    0.9 m door."""
    from navigation.plan import plan_to_seat

    config = NavConfig(max_iterations=3000)
    plan = plan_to_seat(_two_rooms(0.9), (2.2, 3.3, 0.0), (3.6, 3.3), 0.3, "chair", config)
    assert plan.plan.found
    assert plan.narrow and "narrow passage" in plan.overview


def test_two_rooms_touching_at_a_corner_are_apart_for_the_search() -> None:
    """The search steps diagonally only where both cells beside the step are free, so the
    flood fill that says what is reachable must not join two regions that touch at a corner
    only: the answer is "goal enclosed", and an approach point there is not offered (it was
    taken for reachable, the search found no way, and the seat was dropped as "no path within
    the budget": room 3, choice trial r9)."""
    states = np.full((60, 60), CellState.OCCUPIED, dtype=np.int8)
    states[10:30, 10:30] = CellState.FREE
    states[30:50, 30:50] = CellState.FREE   # its corner cell touches the first's, diagonally
    cspace = ConfigurationSpace(GridMap(states, 0.05, (0.0, 0.0)), 0.01)
    assert cspace.free_mask[29, 29] and cspace.free_mask[30, 30]   # the premise: the pinch
    assert not cspace.free_mask[29, 30] and not cspace.free_mask[30, 29]
    start, goal = np.array([1.0, 1.0]), np.array([2.0, 2.0])
    result = plan_path(cspace, start, goal, NavConfig())
    assert not result.found and result.reason is NoPathReason.GOAL_ENCLOSED
    component = cspace.component_of(*start)
    assert component is not None and not component[40, 40] and component[20, 20]
