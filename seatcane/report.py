"""The run's top-down picture (``map.png``): what the system believed and what happened.

The grid (free / occupied / unknown) with the plan as in the paper's Fig. 3 (the planner's
tree white, unpruned path orange, pruned path cyan, the heading at the start magenta), the
seats with their scores (the chosen one ringed in green), the walked trajectory (yellow) and
the contacts (red crosses). Drawn in the session's world frame.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from navigation.draw import draw_plan
from navigation.planner import PlanResult

if TYPE_CHECKING:
    from seatcane.session import Session
    from seatcane.sources.sim import SimSource

SCALE = 6   # pixels per grid cell


def save_run_png(session: Session, source: SimSource | None, path: Path) -> Path:
    grid = session.grid()
    log = session.log
    plan = PlanResult(bool(log.waypoints), raw=log.unpruned, waypoints=log.waypoints,
                      tree=log.tree)
    start_pose = next((pose for t, pose in log.poses if log.scan_end_t is not None
                       and t >= log.scan_end_t), log.poses[-1][1] if log.poses else (0, 0, 0))
    image = draw_plan(grid, plan, start_pose, SCALE)
    height = grid.shape[0]

    def px(x: float, y: float) -> tuple[int, int]:
        col = (x - grid.origin[0]) / grid.resolution * SCALE
        row = (height - (y - grid.origin[1]) / grid.resolution) * SCALE
        return (round(col), round(row))

    if source is not None:
        to_world = source.T_world_venue
        walked = [(pose[0], pose[1]) for _, pose, _ in source.walk_poses]   # world frame
        for a, b in itertools.pairwise(walked):
            cv2.line(image, px(*a), px(*b), (0, 220, 255), 2, cv2.LINE_AA)
        if source.user is not None:
            for contact in source.user.contacts:
                x, y = _venue_to_world(to_world, *contact.position)
                cv2.drawMarker(image, px(x, y), (0, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
    scores = {s.id: s for s in log.selection.ranking} if log.selection is not None else {}
    for landmark in session.slam.live_landmarks():
        if landmark.role != "seat":
            continue
        centre = px(float(landmark.mean[0]), float(landmark.mean[1]))
        cv2.circle(image, centre, 9, (0, 200, 255), 2, cv2.LINE_AA)
        seat = scores.get(f"L{landmark.id}")
        if seat is not None and seat.score is not None and math.isfinite(seat.score):
            cv2.putText(image, f"{seat.score:.2f}", (centre[0] + 10, centre[1] - 6),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    if session.goal is not None:
        cv2.circle(image, px(*session.goal.position), 15, (0, 255, 0), 3, cv2.LINE_AA)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"cannot write {path}")
    return path


def _venue_to_world(to_world: NDArray[np.float64], x: float, y: float) -> tuple[float, float]:
    point = to_world @ np.array([x, y, 0.0, 1.0])
    return float(point[0]), float(point[1])
