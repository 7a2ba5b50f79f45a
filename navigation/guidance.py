"""Guidance along a planned path: the next waypoint, the bearing error the haptics turn into
a code, arrival, and when to replan."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from navigation.config import NavConfig
from navigation.cspace import ConfigurationSpace

Point = NDArray[np.float64]


class ReplanReason(StrEnum):
    BLOCKED = "new obstacle on the path"
    OFF_PATH = "the user is too far off the path"


@dataclass(frozen=True)
class GuidanceStep:
    target_index: int               # index of the waypoint being walked to
    target: Point
    bearing_error: float            # rad in (−π, π], counter-clockwise (left) positive
    distance_to_go_m: float         # along the rest of the path
    time_to_go_s: float
    waypoint_reached: bool          # a waypoint was passed in this update
    arrived: bool                   # the seat is within cane reach
    replan: ReplanReason | None = None


def bearing_error(pose: tuple[float, float, float], target: Point) -> float:
    """Angle from the user's heading to the target, wrapped to (−π, π]."""
    error = math.remainder(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2],
                           2 * math.pi)
    return math.pi if error == -math.pi else error


def _distance_to_segment(p: Point, a: Point, b: Point) -> float:
    ab = b - a
    denominator = float(ab @ ab)
    t = 0.0 if denominator == 0 else float(np.clip((p - a) @ ab / denominator, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


class Guidance:
    """Follows a pruned path to a seat; one :meth:`update` per guidance tick."""

    def __init__(self, waypoints: list[Point], seat: Point, seat_radius: float,
                 config: NavConfig | None = None, cane_approach: bool = False) -> None:
        if len(waypoints) < 2:
            raise ValueError("a path needs at least a start and a goal")
        self.waypoints = [np.asarray(w, dtype=np.float64) for w in waypoints]
        self.seat = np.asarray(seat, dtype=np.float64)[:2]
        self.seat_radius = seat_radius
        self.config = config or NavConfig()
        # Arrival within the arm's reach of the seat's edge; for a plan that had to stop
        # farther off (``SeatPlan.cane_approach``), also at the path's end, where the cane
        # reaches the seat.
        self.cane_approach = cane_approach
        self.index = 1

    def update(self, pose: tuple[float, float, float],
               cspace: ConfigurationSpace | None = None) -> GuidanceStep:
        cfg = self.config
        position = np.array(pose[:2], dtype=np.float64)
        reached = False
        last = len(self.waypoints) - 1
        while self.index < last and \
                np.linalg.norm(self.waypoints[self.index] - position) <= cfg.waypoint_radius_m:
            self.index += 1
            reached = True
        target = self.waypoints[self.index]
        arrived = float(np.linalg.norm(self.seat - position)) - self.seat_radius <= \
            cfg.seat_reach_m or (self.cane_approach and self.index == last and float(
                np.linalg.norm(self.waypoints[-1] - position)) <= cfg.waypoint_radius_m)
        remaining = float(np.linalg.norm(target - position)) + sum(
            float(np.linalg.norm(b - a))
            for a, b in zip(self.waypoints[self.index:-1], self.waypoints[self.index + 1:],
                            strict=True))
        replan = None
        if not arrived:
            previous = self.waypoints[self.index - 1]
            if _distance_to_segment(position, previous, target) > cfg.off_path_m:
                replan = ReplanReason.OFF_PATH
            # The rest of the path as planned (not from where the user is: a veer close to
            # an obstacle is OFF_PATH's business, and would otherwise ask for a new plan at
            # every tick): blocked only when the map has changed under it.
            elif cspace is not None and not all(
                    cspace.segment_free(a, b) for a, b in
                    zip(self.waypoints[self.index - 1:-1], self.waypoints[self.index:],
                        strict=True)):
                replan = ReplanReason.BLOCKED
        return GuidanceStep(self.index, target, bearing_error(pose, target), remaining,
                            remaining / cfg.assumed_walking_speed_m_s, reached, arrived, replan)
