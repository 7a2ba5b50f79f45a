"""Unseen pockets seen round on every side (a low box's shadow) are walked through; larger
unseen space, and unseen space open to the grid's edge (beyond a wall), is not."""

from __future__ import annotations

import numpy as np

from navigation.config import NavConfig
from navigation.cspace import ConfigurationSpace
from navigation.plan import plan_to_point
from navigation.planner import plan_path
from seatcane_common.grid import CellState, GridMap

RESOLUTION = 0.05
BODY_M = NavConfig().body_radius_m


def _room() -> GridMap:
    """A 5 m × 6 m room seen whole (walls a cell thick, unknown beyond them to the grid's
    edge), crossed at y = 2.5 by a low bench with a 1.2 m gap at x 1.9–3.1; just past the
    gap, a 1.2 m × 0.8 m pocket unseen (0.96 m², the bench's shadow from the start); and a
    wide 2.4 m × 1.0 m unseen patch (2.4 m²) across the room's top."""
    states = np.full((140, 120), CellState.UNKNOWN, dtype=np.int8)   # 6 m × 7 m with margin

    def cells(x0: float, y0: float, x1: float, y1: float) -> tuple[slice, slice]:
        return (slice(round((y0 + 0.5) / RESOLUTION), round((y1 + 0.5) / RESOLUTION)),
                slice(round((x0 + 0.5) / RESOLUTION), round((x1 + 0.5) / RESOLUTION)))

    states[cells(-0.05, -0.05, 5.05, 6.05)] = CellState.OCCUPIED
    states[cells(0.0, 0.0, 5.0, 6.0)] = CellState.FREE
    states[cells(0.0, 2.4, 1.9, 2.6)] = CellState.OCCUPIED
    states[cells(3.1, 2.4, 5.0, 2.6)] = CellState.OCCUPIED
    states[cells(1.9, 2.6, 3.1, 3.4)] = CellState.UNKNOWN
    states[cells(1.3, 4.6, 3.7, 5.6)] = CellState.UNKNOWN
    return GridMap(states, RESOLUTION, (-0.5, -0.5))


def test_only_a_small_pocket_seen_round_is_filled() -> None:
    grid = _room()
    filled = grid.pockets_filled(1.5)
    at = filled.state_at(np.array([[2.5, 3.0], [2.5, 5.1], [-0.3, 3.0], [1.0, 2.5]]))
    assert at.tolist() == [CellState.FREE, CellState.UNKNOWN, CellState.UNKNOWN,
                           CellState.OCCUPIED]
    assert (grid.pockets_filled(0.0).states == grid.states).all()
    assert (grid.pockets_filled(0.5).states == grid.states).all()   # 0.96 m² is more than 0.5


def test_the_way_through_the_benchs_gap_crosses_its_shadow() -> None:
    """The only way past the bench is through its gap, into the pocket behind it: walkable
    pockets find it (a free path all the way, checked as guidance checks it), without them
    there is none; the wide patch at the top is walked into by neither."""
    grid = _room()
    start, goal = np.array([2.5, 1.0]), np.array([2.5, 4.2])
    walkable = ConfigurationSpace(grid, BODY_M, True, 1.5)
    through = plan_path(walkable, start, goal)
    assert through.found
    assert all(walkable.segment_free(a, b)
               for a, b in zip(through.waypoints, through.waypoints[1:], strict=False))
    assert not plan_path(ConfigurationSpace(grid, BODY_M, True, 0.0), start, goal).found
    assert not plan_path(walkable, start, np.array([2.5, 5.1])).found


def test_the_unseen_inside_of_something_mapped_all_round_is_not_a_pocket() -> None:
    """A 1 m square outline seen all round, its inside unseen (1 m²): no free floor borders
    it, so it stays unseen, though small and off the edge."""
    grid = _room()
    states = grid.states.copy()
    states[round(0.7 / RESOLUTION):round(1.8 / RESOLUTION),
           round(3.7 / RESOLUTION):round(4.8 / RESOLUTION)] = CellState.OCCUPIED
    states[round(0.75 / RESOLUTION):round(1.75 / RESOLUTION),
           round(3.75 / RESOLUTION):round(4.75 / RESOLUTION)] = CellState.UNKNOWN
    shell = GridMap(states, RESOLUTION, grid.origin)
    filled = shell.pockets_filled(1.5)
    assert filled.state_at(np.array([[3.75, 0.75]]))[0] == CellState.UNKNOWN
    assert filled.state_at(np.array([[2.5, 3.0]]))[0] == CellState.FREE   # the shadow still is


def test_a_plan_through_a_pocket_is_free_in_the_space_guidance_checks_it_in() -> None:
    """Planned as the session plans (from the navigation configuration), the path through
    the shadow is free in the space the session checks the walk in, built from the same
    configuration: guidance does not find its own path blocked."""
    config = NavConfig()
    grid = _room()
    plan = plan_to_point(grid, (2.5, 1.0, 1.57), (2.5, 4.2), config)
    assert plan.plan.found
    checked = ConfigurationSpace(grid, config.body_radius_m, config.unknown_is_obstacle,
                                 config.walkable_pocket_m2)
    assert all(checked.segment_free(a, b) for a, b in
               zip(plan.plan.waypoints, plan.plan.waypoints[1:], strict=False))
