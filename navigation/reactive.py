"""A reactive stop: something in the latest depth frame right ahead of the walking user that
the map did not have (someone stepping in, a chair pushed out) — the map is fused only at
keyframes while walking, and a path planned on it does not know it is there.

:func:`blocking_points` is a pure function of the frame's world points, the body's pose and
the grid; the session decides what to do about it (stop with the start/stop pattern, go on
when it clears, replan round it when it stays)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from navigation.config import ReactiveConfig
from seatcane_common.grid import GridMap


def blocking_points(points: NDArray[np.floating], floor_z: float,
                    body: tuple[float, float, float], body_radius_m: float, grid: GridMap,
                    config: ReactiveConfig,
                    ignore: tuple[tuple[float, float], float] | None = None) -> int:
    """How many of the frame's world points (N×3) stand, at an obstacle's height, in the
    corridor the body walks into next — ``config.ahead_m`` beyond its front, as wide as
    the body — on cells the map does not hold occupied (nor next to one: the map's own
    edges are a cell or two off). ``ignore`` (a centre, a radius): the goal seat, whose
    sides the map may not have seen, is what the walk is for."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0:
        return 0
    x, y, yaw = body
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    offset = points[:, :2] - np.array([x, y])
    forward = offset @ heading
    lateral = offset @ np.array([-heading[1], heading[0]])
    height = points[:, 2] - floor_z
    ahead = (forward > 0.0) & (forward <= body_radius_m + config.ahead_m) & \
        (np.abs(lateral) <= body_radius_m) & (height >= config.min_height_m) & \
        (height <= config.max_height_m)
    if ignore is not None:
        (cx, cy), radius = ignore
        ahead &= np.hypot(points[:, 0] - cx, points[:, 1] - cy) > radius
    if not ahead.any():
        return 0
    known = ndimage.binary_dilation(grid.occupied, structure=np.ones((3, 3), bool),
                                    iterations=config.map_margin_cells)
    rows, cols = grid.cells(points[ahead, :2])
    height_cells, width_cells = grid.shape
    inside = (rows >= 0) & (rows < height_cells) & (cols >= 0) & (cols < width_cells)
    new = np.ones(len(rows), dtype=bool)
    new[inside] = ~known[rows[inside], cols[inside]]
    return int(np.count_nonzero(new))
