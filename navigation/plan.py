"""A plan to a seat or a point: what the session needs from navigation.

``plan_to_seat`` finds the approach point (``goal``), plans to it (``planner``), prunes the
path and words the verbal overview (``overview``). Evaluation extras — the Lazy Theta*
reference length, drawings — are the runners' business, not the live loop's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navigation.config import NavConfig
from navigation.cspace import ConfigurationSpace
from navigation.goal import approach_candidates
from navigation.overview import overview_sentence
from navigation.planner import NoPathReason, PlanResult, plan_path
from seatcane_common.grid import GridMap


@dataclass
class SeatPlan:
    plan: PlanResult
    goal: tuple[float, float]     # the approach point (or the point asked for)
    overview: str                 # the sentence to say; empty when no path was found
    cspace: ConfigurationSpace
    # No spot within the arm's reach of the seat was free: the walk ends at ``goal``, within
    # the cane's reach, and the cane finds the seat (guidance declares arrival there).
    cane_approach: bool = False


def plan_to_seat(grid: GridMap, start: tuple[float, float, float], seat: tuple[float, float],
                 seat_radius: float, seat_class: str, config: NavConfig, *,
                 seat_yaw: float | None = None) -> SeatPlan:
    """From ``start`` to the best reachable approach point of a seat of footprint radius
    ``seat_radius`` (in front of it when ``seat_yaw`` is known)."""
    cspace = ConfigurationSpace(grid, config.body_radius_m, config.unknown_is_obstacle)
    start_xy = np.array(start[:2])
    reach = config.seat_reach_m
    candidates = approach_candidates(cspace, np.array(seat), seat_radius, start_xy, reach,
                                     seat_yaw)
    if not candidates and config.cane_reach_m is not None \
            and config.cane_reach_m > config.seat_reach_m:
        reach = config.cane_reach_m
        # The cane must reach the seat from there: nothing occupied in between, past the
        # arm's reach (nearer, the occupied cells are the seat's own).
        candidates = approach_candidates(cspace, np.array(seat), seat_radius, start_xy, reach,
                                         seat_yaw,
                                         clear_beyond_m=seat_radius + config.seat_reach_m / 2)
    if not candidates:
        return SeatPlan(PlanResult(False, NoPathReason.GOAL_ENCLOSED), seat, "", cspace)
    target = candidates[0]
    plan = _plan(cspace, start, target, seat, seat_class, config)
    plan.cane_approach = reach > config.seat_reach_m
    return plan


def plan_to_point(grid: GridMap, start: tuple[float, float, float], goal: tuple[float, float],
                  config: NavConfig) -> SeatPlan:
    """From ``start`` to the point ``goal`` itself."""
    cspace = ConfigurationSpace(grid, config.body_radius_m, config.unknown_is_obstacle)
    return _plan(cspace, start, np.array(goal, dtype=np.float64), goal, "goal", config)


def _plan(cspace: ConfigurationSpace, start: tuple[float, float, float],
          target: np.ndarray, described: tuple[float, float], what: str, config: NavConfig
          ) -> SeatPlan:
    start_xy = np.array(start[:2])
    plan = plan_path(cspace, start_xy, target, config)
    overview = overview_sentence(what, start, (float(described[0]), float(described[1])),
                                 not cspace.segment_free(start_xy, target)) if plan.found else ""
    return SeatPlan(plan, (float(target[0]), float(target[1])), overview, cspace)
