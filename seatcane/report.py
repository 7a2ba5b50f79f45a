"""The run's top-down picture (``map.png``): what the system believed and what happened.

The grid (free / occupied / unknown) with the plan as in the paper's Fig. 3 (the planner's
tree white, unpruned path orange, pruned path cyan, the heading at the start magenta), the
seats with their scores (the chosen one ringed in green), the people mapped (blue dots), the
walked trajectory (yellow), the contacts (red crosses), and any walk further to look (pink,
a diamond where the user looked round). Drawn in the session's world
frame, under a title (the final state and the goal) and over a legend of every colour and
mark (``LEGEND``).
"""

from __future__ import annotations

import itertools
import math
from enum import StrEnum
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


class Mark(StrEnum):
    """How each legend entry is drawn."""

    FILL = "fill"
    LINE = "line"
    RING = "ring"
    CROSS = "cross"
    DOT = "dot"
    DIAMOND = "diamond"


# Every colour and mark of the picture (BGR), in the legend's order: the grid's states and
# the plan as ``navigation.draw`` draws them, then the run's marks drawn here.
LEGEND: tuple[tuple[str, tuple[int, int, int], Mark], ...] = (
    ("free", (70, 20, 60), Mark.FILL),
    ("occupied", (230, 230, 230), Mark.FILL),
    ("unknown", (120, 120, 120), Mark.FILL),
    ("planner tree", (255, 255, 255), Mark.LINE),
    ("path before pruning", (0, 140, 255), Mark.LINE),
    ("pruned path", (255, 255, 0), Mark.LINE),
    ("heading at the start", (255, 0, 255), Mark.LINE),
    ("walked", (0, 220, 255), Mark.LINE),
    ("seat (its score)", (0, 200, 255), Mark.RING),
    ("chosen seat", (0, 255, 0), Mark.RING),
    ("contact", (0, 0, 255), Mark.CROSS),
    ("person", (255, 140, 40), Mark.DOT),
    ("path to look further", (203, 105, 255), Mark.LINE),
    ("looked round here", (203, 105, 255), Mark.DIAMOND),
)
LEGEND_ROW_PX = 22
LEGEND_ROWS = 6
LEGEND_COLUMN_PX = 200
TITLE_PX = 30
PANEL = (32, 32, 32)


def legend_swatch_centre(index: int) -> tuple[int, int]:
    """Where legend entry ``index``'s swatch is centred in the legend panel (x, y)."""
    column, row = divmod(index, LEGEND_ROWS)
    return (14 + LEGEND_COLUMN_PX * column, 12 + LEGEND_ROW_PX * row)


def legend_panel(width: int) -> NDArray[np.uint8]:
    columns = -(-len(LEGEND) // LEGEND_ROWS)
    panel = np.full((LEGEND_ROWS * LEGEND_ROW_PX + 4, max(width, LEGEND_COLUMN_PX * columns), 3),
                    PANEL, dtype=np.uint8)
    for index, (label, colour, mark) in enumerate(LEGEND):
        x, y = legend_swatch_centre(index)
        if mark is Mark.FILL:
            cv2.rectangle(panel, (x - 8, y - 7), (x + 8, y + 7), colour, -1)
        elif mark is Mark.LINE:
            cv2.line(panel, (x - 9, y), (x + 9, y), colour, 3)
        elif mark is Mark.RING:
            cv2.circle(panel, (x, y), 7, colour, 2, cv2.LINE_AA)
        elif mark is Mark.DOT:
            cv2.circle(panel, (x, y), 6, colour, -1, cv2.LINE_AA)
        elif mark is Mark.DIAMOND:
            cv2.drawMarker(panel, (x, y), colour, cv2.MARKER_DIAMOND, 14, 2)
        else:
            cv2.drawMarker(panel, (x, y), colour, cv2.MARKER_TILTED_CROSS, 14, 2)
        cv2.putText(panel, label, (x + 16, y + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (235, 235, 235), 1, cv2.LINE_AA)
    return panel


def titled(image: NDArray[np.uint8], title: str) -> NDArray[np.uint8]:
    """The picture with a title bar above and the legend below."""
    width = image.shape[1]
    legend = legend_panel(width)
    width = max(width, legend.shape[1])
    canvas = np.full((TITLE_PX + image.shape[0] + legend.shape[0], width, 3), PANEL,
                     dtype=np.uint8)
    canvas[TITLE_PX:TITLE_PX + image.shape[0], :image.shape[1]] = image
    canvas[TITLE_PX + image.shape[0]:, :legend.shape[1]] = legend
    cv2.putText(canvas, title[:110], (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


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
    explore = next(colour for label, colour, _ in LEGEND if label == "path to look further")
    for trip in log.explorations:
        for before, after in itertools.pairwise(trip.waypoints):
            cv2.line(image, px(float(before[0]), float(before[1])),
                     px(float(after[0]), float(after[1])), explore, 2, cv2.LINE_AA)
        if trip.looked_from is not None:
            cv2.drawMarker(image, px(*trip.looked_from), explore, cv2.MARKER_DIAMOND, 18, 2)
    scores = {s.id: s for s in log.selection.ranking} if log.selection is not None else {}
    person = next(colour for label, colour, _ in LEGEND if label == "person")
    for landmark in session.slam.live_landmarks():
        if landmark.role == "human":
            cv2.circle(image, px(float(landmark.mean[0]), float(landmark.mean[1])), 7, person,
                       -1, cv2.LINE_AA)
            continue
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
    goal = session.goal
    title = f"seatcane: {session.state.value}" + (
        f", goal L{goal.landmark_id} ({goal.cls})" if goal is not None else ", no goal") + \
        f"; {grid.shape[1] * grid.resolution:.1f} x {grid.shape[0] * grid.resolution:.1f} m, " \
        f"north up"
    image = titled(image, title)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"cannot write {path}")
    return path


def _venue_to_world(to_world: NDArray[np.float64], x: float, y: float) -> tuple[float, float]:
    point = to_world @ np.array([x, y, 0.0, 1.0])
    return float(point[0]), float(point[1])
