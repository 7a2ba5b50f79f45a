"""Draw a plan over its grid, as in the paper's Fig. 3: the planner's tree in white, the raw path in
orange, the pruned path in cyan, the user's heading in magenta."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from navigation.planner import PlanResult
from seatcane_common.grid import CellState, GridMap

Point = NDArray[np.float64]


def draw_plan(grid: GridMap, plan: PlanResult, start: tuple[float, float, float],
              scale: int = 6) -> NDArray[np.uint8]:
    """BGR image, north up."""
    height, width = grid.shape
    base = np.full((height, width, 3), (120, 120, 120), dtype=np.uint8)
    base[grid.states == CellState.FREE] = (70, 20, 60)        # free: dark purple (Fig. 3)
    base[grid.states == CellState.OCCUPIED] = (230, 230, 230)
    image = cv2.resize(base[::-1], None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(point: Point) -> tuple[int, int]:
        col = (point[0] - grid.origin[0]) / grid.resolution * scale
        row = (height - (point[1] - grid.origin[1]) / grid.resolution) * scale
        return (round(col), round(row))

    for a, b in plan.tree:
        cv2.line(image, px(a), px(b), (255, 255, 255), 1, cv2.LINE_AA)
    for path, color, width_px in ((plan.raw, (0, 140, 255), 2), (plan.waypoints,
                                                                 (255, 255, 0), 3)):
        for a, b in itertools.pairwise(path):
            cv2.line(image, px(a), px(b), color, width_px, cv2.LINE_AA)
    origin = np.array(start[:2])
    heading = origin + 0.5 * np.array([math.cos(start[2]), math.sin(start[2])])
    cv2.arrowedLine(image, px(origin), px(heading), (255, 0, 255), 3, cv2.LINE_AA,
                    tipLength=0.3)
    return np.asarray(image, dtype=np.uint8)


def save_plan_png(grid: GridMap, plan: PlanResult, start: tuple[float, float, float],
                  path: Path) -> Path:
    if not cv2.imwrite(str(path), draw_plan(grid, plan, start)):
        raise OSError(f"cannot write {path}")
    return path
