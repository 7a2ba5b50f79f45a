"""Planning from the user to a seat as the session does it: from the nearest free spot when
the user stands pressed against an obstacle, through seen free space first and through
unseen space when nothing seen leads there, with a larger budget when the first found none.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from navigation.config import NavConfig
from navigation.cspace import ConfigurationSpace
from navigation.plan import SeatPlan, plan_to_point, plan_to_seat
from navigation.planner import NoPathReason
from seatcane.config import SeatcaneConfig
from seatcane_common.grid import GridMap
from slam.landmarks.landmark_map import Landmark
from slam.landmarks.planar import Pose2

log = logging.getLogger(__name__)


@dataclass
class SeatPath:
    plan: SeatPlan
    optimistic: bool      # the path goes through unseen space (guidance checks it there)


class SeatPlanner:
    def __init__(self, config: SeatcaneConfig) -> None:
        self.config = config
        self.plan_ms: list[float] = []
        # Why the last try to each seat (landmark id) found no path, for the report; a seat
        # leaves it when a path to it is found.
        self.failures: dict[int, str] = {}

    def path_to(self, grid: GridMap, user: Pose2, landmark: Landmark) -> SeatPath | None:
        """A path from the user to the seat's approach point, or None.

        Through seen free space first; failing that, through unseen space too (a shadow
        behind a table is usually floor): guidance then checks the path against the grid as
        the walk reveals it and replans when it turns out blocked."""
        for optimistic in (False, True):
            plan = self._plan_from(grid, user, landmark, optimistic)
            if plan is not None:
                if optimistic:
                    log.info("path to seat L%d through unseen space", landmark.id)
                self.failures.pop(landmark.id, None)
                return SeatPath(plan, optimistic)
        return None

    def path_to_point(self, grid: GridMap, user: Pose2, goal: tuple[float, float]
                      ) -> SeatPath | None:
        """A path from the user to a point (a frontier to look past): through seen free
        space only — the point was chosen in it — or None."""
        nav = self.config.navigation
        begin = time.perf_counter()
        cspace = ConfigurationSpace(grid, nav.body_radius_m, nav.unknown_is_obstacle,
                                    nav.walkable_pocket_m2)
        start = cspace.nearest_free(user[:2], self.config.session.start_snap_m)
        if start is None:
            return None
        planned_from = (float(start[0]), float(start[1]), user[2])
        plan = plan_to_point(grid, planned_from, goal, nav)
        if plan.plan.reason is NoPathReason.NOT_FOUND:
            plan = plan_to_point(grid, planned_from, goal,
                                 nav.model_copy(update=self._retry_budget(nav)))
        self.plan_ms.append((time.perf_counter() - begin) * 1e3)
        if not plan.plan.found:
            log.info("no path to the frontier at (%.1f, %.1f): %s", *goal, plan.plan.reason)
            return None
        if planned_from[:2] != user[:2]:
            plan.plan.waypoints.insert(0, np.array(user[:2]))
            plan.plan.raw.insert(0, np.array(user[:2]))
        return SeatPath(plan, optimistic=False)

    def _plan_from(self, grid: GridMap, user: Pose2, landmark: Landmark, optimistic: bool
                   ) -> SeatPlan | None:
        session = self.config.session
        nav = self.config.navigation
        if optimistic:
            nav = nav.model_copy(update={"unknown_is_obstacle": False})
        seat = (float(landmark.mean[0]), float(landmark.mean[1]))
        begin = time.perf_counter()
        cspace = ConfigurationSpace(grid, nav.body_radius_m, nav.unknown_is_obstacle,
                                    nav.walkable_pocket_m2)
        start = cspace.nearest_free(user[:2], session.start_snap_m)
        if start is None:
            log.info("the user stands in no free space within %.1f m", session.start_snap_m)
            self.failures[landmark.id] = (f"the user stands in no free space within "
                                          f"{session.start_snap_m:.1f} m")
            return None
        # A user pressed against an obstacle first steps away to the nearest free spot.
        planned_from = (float(start[0]), float(start[1]), user[2])
        seat_radius = session.seat_radius(landmark.cls)
        plan = plan_to_seat(grid, planned_from, seat, seat_radius, landmark.cls, nav)
        if plan.plan.reason is NoPathReason.NOT_FOUND:
            # The sampler ran out of time (a long way round, a narrow door): the user waits
            # a moment longer rather than being sent to a worse seat.
            plan = plan_to_seat(grid, planned_from, seat, seat_radius, landmark.cls,
                                nav.model_copy(update=self._retry_budget(nav)))
        self.plan_ms.append((time.perf_counter() - begin) * 1e3)
        if not plan.plan.found:
            log.info("no path to seat L%d: %s", landmark.id, plan.plan.reason)
            reason = str(plan.plan.reason)
            if plan.plan.reason is NoPathReason.GOAL_ENCLOSED and plan.goal == seat:
                reason = ("no free spot near it where the body fits and the arm or the cane "
                          "reaches the seat")
            self.failures[landmark.id] = reason + (" (seen or unseen space)" if optimistic
                                                   else "")
            return None
        if planned_from[:2] != user[:2]:
            plan.plan.waypoints.insert(0, np.array(user[:2]))
            plan.plan.raw.insert(0, np.array(user[:2]))
        return plan

    def _retry_budget(self, nav: NavConfig) -> dict[str, float | int]:
        """The planner's second budget: more time, or as many more iterations."""
        retry_s = self.config.session.plan_retry_budget_s
        budget: dict[str, float | int] = {"time_budget_s": retry_s}
        if nav.max_iterations is not None:
            budget["max_iterations"] = math.ceil(nav.max_iterations * retry_s / nav.time_budget_s)
        return budget
