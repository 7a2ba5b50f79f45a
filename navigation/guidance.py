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
    target: Point                   # the point steered at, on the way to that waypoint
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


def _carrot(position: Point, a: Point, b: Point, lookahead_m: float) -> Point:
    """The point to steer at: ``lookahead_m`` on from the user's foot on the segment a → b,
    never past b. Steering at it brings a user who veered back onto the line (steering at
    b itself would keep them on the veered line, nearer the obstacles beside it); it never
    leaves the segment, so corners are not cut."""
    ab = b - a
    length = float(np.linalg.norm(ab))
    if length == 0.0 or lookahead_m <= 0.0:
        return b
    along = float(np.clip((position - a) @ ab / length, 0.0, length))
    return a + min(along + lookahead_m, length) / length * ab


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
               cspace: ConfigurationSpace | None = None, lead_m: float = 0.0) -> GuidanceStep:
        """``lead_m``: how far the user will still walk before a code given now takes effect
        (their speed times their reaction delay): a waypoint counts as reached where they
        will be by then, so the turn there is made at the waypoint, not past it."""
        cfg = self.config
        position = np.array(pose[:2], dtype=np.float64)
        ahead = position + max(lead_m, 0.0) * np.array([math.cos(pose[2]), math.sin(pose[2])])
        reached = False
        last = len(self.waypoints) - 1
        while self.index < last and min(
                np.linalg.norm(self.waypoints[self.index] - position),
                np.linalg.norm(self.waypoints[self.index] - ahead)) <= cfg.waypoint_radius_m:
            self.index += 1
            reached = True
        waypoint = self.waypoints[self.index]
        target = _carrot(position, self.waypoints[self.index - 1], waypoint,
                         cfg.lookahead_m)
        arrived = float(np.linalg.norm(self.seat - position)) - self.seat_radius <= \
            cfg.seat_reach_m or (self.cane_approach and self.index == last and float(
                np.linalg.norm(self.waypoints[-1] - position)) <= cfg.waypoint_radius_m)
        remaining = float(np.linalg.norm(waypoint - position)) + sum(
            float(np.linalg.norm(b - a))
            for a, b in zip(self.waypoints[self.index:-1], self.waypoints[self.index + 1:],
                            strict=True))
        replan = None
        if not arrived:
            # Off the path: far from the segment ahead and from the one into the waypoint
            # reached last. That is reached where the user will be when a code given now
            # takes effect, up to ``lead_m`` + ``waypoint_radius_m`` before they stand on
            # it: short of a sharp turn they are still on the segment into it, and can be
            # that far from the next (the demo's room2 walk was replanned so, 0.67 m "off").
            if min(_distance_to_segment(position, self.waypoints[i], self.waypoints[i + 1])
                   for i in range(max(self.index - 2, 0), self.index)) > cfg.off_path_m:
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
