"""``seatcane nav plan``: plan on a venue's ground-truth grid or on a ROS map, with the Lazy
Theta* reference length beside the plan (evaluation, so here and not in the live loop)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navigation.config import NavConfig
from navigation.draw import save_plan_png
from navigation.plan import SeatPlan, plan_to_point, plan_to_seat
from navigation.planner import PlanResult
from navigation.shortest import shortest_path
from seatcane_common.errors import SeatcaneError
from seatcane_common.grid import GridMap
from sim.groundtruth import rasterize_venue
from sim.venues import Venue


@dataclass
class NavRun:
    seat_plan: SeatPlan
    shortest_m: float
    grid: GridMap

    @property
    def plan(self) -> PlanResult:
        return self.seat_plan.plan

    @property
    def goal(self) -> tuple[float, float]:
        return self.seat_plan.goal

    @property
    def overview(self) -> str:
        return self.seat_plan.overview

    def to_json(self) -> dict[str, object]:
        plan = self.plan
        return {
            "found": plan.found,
            "reason": plan.reason.value if plan.reason else None,
            "waypoints": [[float(p[0]), float(p[1])] for p in plan.waypoints],
            "length_m": plan.length_m if plan.found else None,
            "shortest_m": self.shortest_m if math.isfinite(self.shortest_m) else None,
            "plan_ms": plan.plan_ms,
            "goal": list(self.goal),
            "overview": self.overview,
        }


def plan_on(grid: GridMap, start: tuple[float, float, float], config: NavConfig, *,
            goal: tuple[float, float] | None = None, seat: tuple[float, float] | None = None,
            seat_yaw: float | None = None, seat_radius: float | None = None,
            seat_class: str = "chair", png: Path | None = None) -> NavRun:
    """Plan from ``start`` to ``goal``, or to the best reachable approach point of ``seat``
    (of footprint radius ``seat_radius``), and measure the shortest path there."""
    if seat is not None:
        if seat_radius is None:
            raise SeatcaneError("a seat needs its footprint radius")
        seat_plan = plan_to_seat(grid, start, seat, seat_radius, seat_class, config,
                                 seat_yaw=seat_yaw)
    elif goal is not None:
        seat_plan = plan_to_point(grid, start, goal, config)
    else:
        raise SeatcaneError("give a goal or a seat")
    shortest, _ = shortest_path(seat_plan.cspace, np.array(start[:2]), np.array(seat_plan.goal))
    if png is not None:
        save_plan_png(grid, seat_plan.plan, start, png)
    return NavRun(seat_plan, shortest, grid)


def plan_in_venue(venue: Venue, config: NavConfig, *,
                  start: tuple[float, float, float] | None = None,
                  goal: tuple[float, float] | None = None, seat_id: str | None = None,
                  png: Path | None = None) -> NavRun:
    """Plan on the venue's ground-truth grid (venue coordinates)."""
    grid = rasterize_venue(venue)
    start = start or venue.start.pose
    if seat_id is not None:
        try:
            seat = venue.object(seat_id)
        except KeyError:
            raise SeatcaneError(f"venue {venue.name} has no object {seat_id!r}") from None
        return plan_on(grid, start, config, seat=seat.position, seat_yaw=seat.yaw,
                       seat_radius=seat.footprint_radius(), seat_class=seat.cls, png=png)
    return plan_on(grid, start, config, goal=goal, png=png)
