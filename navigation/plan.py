"""A plan to a seat or a point: what the session needs from navigation.

``plan_to_seat`` finds the approach point (``goal``), plans to it (``planner``), prunes the
path and words the verbal overview (``overview``). Evaluation extras — the Lazy Theta*
reference length, drawings — are the runners' business, not the live loop's.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from navigation.clearance import turn_touches, walk_end_hits
from navigation.config import NavConfig
from navigation.cspace import ConfigurationSpace
from navigation.goal import approach_candidates
from navigation.overview import overview_sentence
from navigation.planner import NoPathReason, PlanResult, plan_path
from seatcane_common.grid import CellState, GridMap, open_side

# The map's blob of the seat walked to reaches this far past its footprint's radius (the
# grid's 5 cm cells and the landmark's ~7 cm error): the cane meeting it is arriving.
_SEAT_OWN_MARGIN_M = 0.1


@dataclass
class SeatPlan:
    plan: PlanResult
    goal: tuple[float, float]     # the approach point (or the point asked for)
    overview: str                 # the sentence to say; empty when no path was found
    cspace: ConfigurationSpace
    # No spot within the arm's reach of the seat was free: the walk ends at ``goal``, within
    # the cane's reach, and the cane finds the seat (guidance declares arrival there).
    cane_approach: bool = False
    # The least clearance along the walk (m; the seat's own surroundings left out), and
    # whether it is under the comfortable one (the overview says "a narrow passage").
    narrowest_m: float | None = None
    narrow: bool = False


def plan_to_seat(grid: GridMap, start: tuple[float, float, float], seat: tuple[float, float],
                 seat_radius: float, seat_class: str, config: NavConfig, *,
                 seat_yaw: float | None = None) -> SeatPlan:
    """From ``start`` to the best reachable approach point of a seat of footprint radius
    ``seat_radius`` (in front of it when ``seat_yaw`` is known)."""
    cspace = ConfigurationSpace(grid, config.body_radius_m, config.unknown_is_obstacle,
                                config.walkable_pocket_m2)
    start_xy = np.array(start[:2])
    reach = config.seat_reach_m
    if seat_yaw is None:
        # The map's seats have no orientation: their open side, from the grid, is the front.
        seat_yaw = open_side(grid, np.asarray(seat, dtype=np.float64), seat_radius)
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
    # Near the seat the clearance is the seat's own (the user walks up to it): left out.
    ignore_within = (np.asarray(seat, dtype=np.float64), seat_radius + reach + config.body_radius_m)
    plan = _plan(cspace, start, target, seat, seat_class, config, ignore_within=ignore_within)
    lead = _lead_in(cspace, plan, np.asarray(seat, dtype=np.float64), target, config)
    if lead is not None:
        # The last stretch straight at the seat, from a point out on its approach line: the
        # cane, swept ahead, finds the seat, not the table or the neighbour beside it.
        led = _plan(cspace, start, lead, seat, seat_class, config, ignore_within=ignore_within)
        if led.plan.found and _lead_in_touches_less(cspace, plan, led, lead, target,
                                                     np.asarray(seat, dtype=np.float64),
                                                     seat_radius, config):
            led.plan.waypoints.append(target)
            led.plan.raw.append(target)
            led.goal = (float(target[0]), float(target[1]))
            plan = led
    plan.cane_approach = reach > config.seat_reach_m
    return plan


def _lead_in(cspace: ConfigurationSpace, plan: SeatPlan, seat: NDArray[np.float64],
             target: NDArray[np.float64], config: NavConfig) -> NDArray[np.float64] | None:
    """Where the walk should turn onto the seat's approach line (``approach_lead_in_m`` out
    from the approach point, away from the seat), when the planned last segment comes in
    more than ``approach_straight_deg`` off that line and the lead-in point is free and
    in sight of the approach point; else None."""
    waypoints = plan.plan.waypoints
    if not plan.plan.found or len(waypoints) < 2 or config.approach_lead_in_m <= 0:
        return None
    axis = target - seat
    if float(np.linalg.norm(axis)) == 0.0:
        return None
    axis = axis / np.linalg.norm(axis)
    last = np.asarray(waypoints[-1]) - np.asarray(waypoints[-2])
    if float(np.linalg.norm(last)) == 0.0:
        return None
    off = math.degrees(math.acos(float(np.clip(-(last / np.linalg.norm(last)) @ axis, -1, 1))))
    if off <= config.approach_straight_deg:
        return None
    lead = target + config.approach_lead_in_m * axis
    if not cspace.is_free(*lead) or not cspace.segment_free(lead, target):
        return None
    return lead


def _lead_in_touches_less(cspace: ConfigurationSpace, plain: SeatPlan, led: SeatPlan,
                          lead: NDArray[np.float64], target: NDArray[np.float64],
                          seat: NDArray[np.float64], seat_radius: float,
                          config: NavConfig) -> bool:
    """Whether the walk by the lead-in point comes onto no more than the plain walk: the
    cane walked in past the lead-in point and swept round there onto the approach line,
    against the cane walked in past the approach point (each on what is mapped, the seat
    itself left out: touching it is arriving). Walked in from the side, a lead-in point
    out in front of a chair faces whatever stands beyond it: room 3's approach to c3 from
    the west had the user walk north to it, the cane's tip 1.4 m on, into the seated
    stranger (pilot trials u01/room3/silent/r2, u02/room3/silent/r1 at seed 0)."""
    if config.walk_sweep_half_angle_deg <= 0:
        return True
    ignore = (seat, seat_radius + _SEAT_OWN_MARGIN_M)
    before = np.asarray(led.plan.waypoints[-2], dtype=np.float64)
    by_lead = turn_touches(cspace, before, lead, target, config.turn_sweep_reach_m,
                           config.walk_sweep_half_angle_deg, ignore_within=ignore)
    last = np.asarray(plain.plan.waypoints[-1]) - np.asarray(plain.plan.waypoints[-2])
    plain_in = walk_end_hits(cspace, target, math.atan2(float(last[1]), float(last[0])),
                             config.turn_sweep_reach_m, config.walk_sweep_half_angle_deg,
                             ignore_within=ignore)
    return by_lead <= plain_in


def plan_to_point(grid: GridMap, start: tuple[float, float, float], goal: tuple[float, float],
                  config: NavConfig) -> SeatPlan:
    """From ``start`` to the point ``goal`` itself."""
    cspace = ConfigurationSpace(grid, config.body_radius_m, config.unknown_is_obstacle,
                                config.walkable_pocket_m2)
    return _plan(cspace, start, np.array(goal, dtype=np.float64), goal, "goal", config)


def path_clearance(cspace: ConfigurationSpace, waypoints: list[np.ndarray],
                   ignore_within: tuple[np.ndarray, float] | None = None) -> float | None:
    """The least distance to an obstacle's edge (m) along the polyline, sampled finer than a
    cell; points within ``ignore_within`` (a centre, a radius) are left out. None: nothing
    left."""
    samples = []
    for a, b in itertools.pairwise(waypoints):
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        count = max(2, int(np.ceil(np.linalg.norm(b - a) / cspace.segment_step)) + 1)
        samples.append(a + np.linspace(0.0, 1.0, count)[:, None] * (b - a))
    if not samples:
        return None
    points = np.vstack(samples)
    if ignore_within is not None:
        centre, radius = ignore_within
        points = points[np.hypot(*(points - centre).T) > radius]
    if len(points) == 0:
        return None
    rows, cols = cspace.grid.cells(points)
    height, width = cspace.grid.shape
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    if not inside.any():
        return None
    # To what is there (occupied cells), not to the edge of what is unseen; between cell
    # centres, so half a cell less is to the obstacle cell's near edge.
    clearance = cspace.occupied_clearance[rows[inside], cols[inside]]
    return float(clearance.min()) - 0.5 * cspace.grid.resolution


def narrow_is_forced(cspace: ConfigurationSpace, start: NDArray[np.float64],
                     goal_zone: tuple[NDArray[np.float64], float], clearance_m: float) -> bool:
    """Whether every way from ``start`` to the goal's zone (a centre, a radius) passes closer
    to obstacles than ``clearance_m``: no region where a body of that radius fits joins the
    ground round the start to the zone. (The start's own ground — ``clearance_m`` round
    it — counts: a user set down beside a wall steps away from it.)"""
    grid = cspace.grid
    # Room for that body beside what is there (occupied cells), in the space the path was
    # planned in (seen space only, unless it went through unseen space).
    roomy = cspace.occupied_clearance >= clearance_m + 0.5 * grid.resolution
    if not cspace.optimistic:
        roomy &= grid.states != CellState.UNKNOWN
    labels, _ = ndimage.label(roomy, structure=np.ones((3, 3), bool))
    rows, cols = np.nonzero(labels)
    if len(rows) == 0:
        return True
    centres = grid.centers(rows, cols)
    near_start = np.hypot(*(centres - start[:2]).T) <= clearance_m + grid.resolution
    centre, radius = goal_zone
    # The zone as walked from the seat, not as the crow flies: a disc would reach through
    # the wall behind a seat into the room beyond.
    seed = np.zeros(grid.shape, dtype=bool)
    seat_rows, seat_cols = grid.cells(np.asarray(centre, dtype=np.float64)[None, :2])
    if 0 <= seat_rows[0] < grid.shape[0] and 0 <= seat_cols[0] < grid.shape[1]:
        seed[seat_rows[0], seat_cols[0]] = True
    walkable = grid.states != CellState.OCCUPIED
    reach = ndimage.binary_dilation(seed, structure=np.ones((3, 3), bool),
                                    iterations=max(1, round(radius / grid.resolution)),
                                    mask=walkable | seed)
    near_goal = reach[rows, cols] & (np.hypot(*(centres - centre).T) <= radius)
    return not (set(labels[rows[near_start], cols[near_start]].tolist())
                & set(labels[rows[near_goal], cols[near_goal]].tolist()))


def _plan(cspace: ConfigurationSpace, start: tuple[float, float, float],
          target: np.ndarray, described: tuple[float, float], what: str, config: NavConfig,
          ignore_within: tuple[np.ndarray, float] | None = None) -> SeatPlan:
    start_xy = np.array(start[:2])
    plan = plan_path(cspace, start_xy, target, config)
    narrowest = path_clearance(cspace, plan.waypoints, ignore_within) if plan.found else None
    # Said only where the narrow place cannot be avoided: a path drawn close past a corner
    # that a wider way avoids is the planner's doing, not the venue's.
    narrow = narrowest is not None and narrowest < config.comfortable_clearance_m and \
        narrow_is_forced(cspace, start_xy, ignore_within or (target, config.body_radius_m),
                         config.comfortable_clearance_m)
    overview = overview_sentence(what, start, (float(described[0]), float(described[1])),
                                 not cspace.segment_free(start_xy, target),
                                 narrow) if plan.found else ""
    return SeatPlan(plan, (float(target[0]), float(target[1])), overview, cspace,
                    narrowest_m=narrowest, narrow=narrow)
