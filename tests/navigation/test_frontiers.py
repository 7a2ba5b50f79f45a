"""Frontiers: where seen floor meets unseen space, what each would reveal, what it costs to
walk there, and which comes first."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigation.config import ExploreConfig
from navigation.frontiers import (
    frontier_cells,
    frontiers,
    geodesic_distances,
    unseen_interior_m2,
    view_gain,
)
from seatcane_common.grid import CellState, GridMap

RES = 0.05
BODY = 0.35


def _grid(width_m: float, height_m: float, fill: CellState = CellState.UNKNOWN) -> np.ndarray:
    return np.full((round(height_m / RES), round(width_m / RES)), fill, dtype=np.int8)


def _box(states: np.ndarray, x0: float, y0: float, x1: float, y1: float,
         state: CellState) -> None:
    states[round(y0 / RES):round(y1 / RES), round(x0 / RES):round(x1 / RES)] = state


def _room_with_door(door: bool = True) -> GridMap:
    """A seen 4 × 4 m room (walls 0.1 m) in a 12 × 8 m grid; with ``door``, a 1.2 m gap in
    its east wall opens on unseen space."""
    states = _grid(12, 8)
    _box(states, 1.0, 2.0, 5.0, 6.0, CellState.OCCUPIED)
    _box(states, 1.1, 2.1, 4.9, 5.9, CellState.FREE)
    if door:
        _box(states, 4.9, 3.4, 5.0, 4.6, CellState.FREE)
    return GridMap(states, RES, (0.0, 0.0))


def test_a_closed_seen_room_has_no_frontier() -> None:
    grid = _room_with_door(door=False)
    assert not frontier_cells(grid).any()
    assert frontiers(grid, (2.0, 4.0), BODY) == []
    # Everything beyond the seen walls is unseen, but no ray reaches it.
    assert view_gain(grid, np.array([3.0, 4.0]), ExploreConfig()) == 0.0


def test_a_door_onto_unseen_space_is_a_frontier_worth_walking_to() -> None:
    grid = _room_with_door()
    found = frontiers(grid, (2.0, 4.0), BODY)
    assert len(found) == 1
    door = found[0]
    goal = np.array(door.goal)
    # Where the user stands: before the door, within look_from_m of it, and free for the
    # body (0.35 m and half a cell off the unseen space past the wall's outer face at 5 m).
    assert 3.9 <= goal[0] <= 5.0 - BODY - RES / 2 + 1e-9 and 3.4 <= goal[1] <= 4.6
    assert np.hypot(*(goal - (4.95, 4.0))) <= ExploreConfig().look_from_m + RES
    # The unseen space past a 1.2 m door within the view range: a wedge, less than half the
    # disc (the door is 0.4 m from the goal: its edges subtend about 110°), more than the
    # minimum.
    config = ExploreConfig()
    assert config.min_gain_m2 <= door.gain_m2 < 0.5 * math.pi * config.view_range_m ** 2
    # Walked across the room: as the crow flies, within a cell's diagonal per step.
    crow = float(np.hypot(*(goal - (2.0, 4.0))))
    assert crow - RES <= door.distance_m <= crow * 1.1 + RES
    assert door.utility == pytest.approx(
        door.gain_m2 / (door.distance_m + ExploreConfig().turn_allowance_m))


def test_rays_stop_at_what_is_seen_occupied() -> None:
    """Gain counts only unseen space that a ray reaches before an obstacle."""
    states = _grid(10, 10, CellState.UNKNOWN)
    grid_open = GridMap(states.copy(), RES, (0.0, 0.0))
    _box(states, 5.3, 0.0, 5.4, 10.0, CellState.OCCUPIED)   # a wall 0.3 m east of the point
    grid_walled = GridMap(states, RES, (0.0, 0.0))
    config = ExploreConfig(view_range_m=2.0)
    point = np.array([5.0, 5.0])
    disc = math.pi * 2.0**2
    assert view_gain(grid_open, point, config) == pytest.approx(disc, rel=0.05)
    # The wall cuts off nearly the whole east half (a 0.3 m slice stays seen).
    walled = view_gain(grid_walled, point, config)
    assert disc / 2 < walled < disc * 0.75


def test_the_walk_is_measured_round_obstacles_not_through_them() -> None:
    states = _grid(6, 6, CellState.FREE)
    _box(states, 2.9, 0.0, 3.1, 5.0, CellState.OCCUPIED)   # a wall with a way round at y > 5
    free = GridMap(states, RES, (0.0, 0.0)).free
    walk = geodesic_distances(free, (round(1.0 / RES), round(1.0 / RES)), RES)
    there = walk[round(1.0 / RES), round(5.0 / RES)]
    # Up to y = 5, across and back down: about 4 + 2.2 + 4 m (the corner cut by diagonals).
    assert 9.0 < there < 11.0
    # A cell walled in on every side is not reachable.
    states[0:10, 50:60] = CellState.OCCUPIED
    states[3:7, 53:57] = CellState.FREE
    walk = geodesic_distances(GridMap(states, RES, (0.0, 0.0)).free,
                              (round(1.0 / RES), round(1.0 / RES)), RES)
    assert math.isinf(walk[5, 55])
    assert np.isinf(geodesic_distances(free, (-1, 3), RES)).all()   # start off the grid


def test_the_frontier_revealing_most_per_metre_comes_first() -> None:
    """Two doors onto the same unseen space, one across the room, one beside the user: the
    near one first; a gap between chair legs (a few cells) is no frontier."""
    states = _grid(12, 8)
    _box(states, 1.0, 2.0, 9.0, 6.0, CellState.OCCUPIED)
    _box(states, 1.1, 2.1, 8.9, 5.9, CellState.FREE)
    _box(states, 8.9, 3.4, 9.0, 4.6, CellState.FREE)    # east door, 6.5 m from the user
    _box(states, 1.0, 3.4, 1.1, 4.6, CellState.FREE)    # west door, 1 m from the user
    _box(states, 4.0, 5.9, 4.15, 6.0, CellState.FREE)   # a 0.15 m gap in the north wall
    grid = GridMap(states, RES, (0.0, 0.0))
    found = frontiers(grid, (2.4, 4.0), BODY)
    assert len(found) == 2
    west, east = found
    assert west.goal[0] < 2.5 < 8.0 < east.goal[0]
    assert west.utility > east.utility and west.distance_m < east.distance_m


def test_unreachable_or_far_frontiers_are_left_out() -> None:
    grid = _room_with_door()
    states = grid.states.copy()
    # Another seen room, closed off from the user's, with its own door.
    _box(states, 7.0, 2.0, 11.0, 6.0, CellState.OCCUPIED)
    _box(states, 7.1, 2.1, 10.9, 5.9, CellState.FREE)
    _box(states, 10.9, 3.4, 11.0, 4.6, CellState.FREE)
    walled = GridMap(states, RES, (0.0, 0.0))
    assert len(frontiers(walled, (2.0, 4.0), BODY)) == 1
    assert frontiers(grid, (2.0, 4.0), BODY, ExploreConfig(max_distance_m=1.0)) == []
    # A frontier at the user's feet (the camera's blind zone): no walk reveals more of it.
    assert frontiers(grid, (3.7, 4.0), BODY) == []
    assert len(frontiers(grid, (3.7, 4.0), BODY, ExploreConfig(min_distance_m=0.0))) == 1
    assert frontiers(grid, (2.0, 4.0), BODY, ExploreConfig(min_gain_m2=60.0)) == []
    # A user nowhere near free space has nowhere to walk from.
    assert frontiers(grid, (0.2, 0.2), BODY) == []


def test_unseen_interior_counts_the_far_side_not_what_lies_behind_the_walls() -> None:
    # A 10 × 8 m café seen to 5 m from its front wall: the walls seen are the front and the
    # first 5 m of the sides, the tables in the middle; its far 3 m is unknown.
    states = _grid(12, 10)
    _box(states, 1.0, 1.0, 11.0, 1.1, CellState.OCCUPIED)        # front wall
    _box(states, 1.0, 1.0, 1.1, 6.0, CellState.OCCUPIED)         # side walls, seen to 5 m
    _box(states, 10.9, 1.0, 11.0, 6.0, CellState.OCCUPIED)
    _box(states, 1.1, 1.1, 10.9, 6.0, CellState.FREE)
    _box(states, 4.0, 3.0, 4.8, 3.8, CellState.OCCUPIED)         # tables
    _box(states, 7.0, 3.0, 7.8, 3.8, CellState.OCCUPIED)
    _box(states, 4.0, 3.8, 4.8, 4.6, CellState.UNKNOWN)          # a shadow behind each
    _box(states, 7.0, 3.8, 7.8, 4.6, CellState.UNKNOWN)
    _box(states, 6.0, 8.9, 8.0, 9.0, CellState.OCCUPIED)         # a stretch of the back wall
    grid = GridMap(states, RES, (0.0, 0.0))
    # The unknown inside the hull of what was seen: the far band between the sides' ends and
    # the back wall's stretch (a trapezoid, (9.8 + 2) / 2 × 2.9 m less the wall cells), and
    # both shadows (0.64 m² each); nothing outside the walls. Cell rounding: ±0.3 m².
    far_band = (9.8 + 2.0) / 2 * 2.9
    assert unseen_interior_m2(grid) == pytest.approx(far_band + 2 * 0.64, abs=0.6)
    # The whole room seen: only the shadows remain.
    _box(states, 1.0, 6.0, 1.1, 9.0, CellState.OCCUPIED)
    _box(states, 10.9, 6.0, 11.0, 9.0, CellState.OCCUPIED)
    _box(states, 1.0, 8.9, 11.0, 9.0, CellState.OCCUPIED)
    _box(states, 1.1, 6.0, 10.9, 8.9, CellState.FREE)
    assert unseen_interior_m2(GridMap(states, RES, (0.0, 0.0))) == pytest.approx(
        2 * 0.64, abs=0.1)
    # Nothing seen: nothing to count.
    assert unseen_interior_m2(GridMap(_grid(4, 4), RES, (0.0, 0.0))) == 0.0
