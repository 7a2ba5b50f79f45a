"""How well an occupancy grid matches the venue's ground truth.

Both are :class:`GridMap`; the grid may live in another frame (the world frame of a run), so
it is compared through ``T_truth_grid`` (planar: x, y, yaw of the grid's frame in the truth's).

* seen region: the cells the grid knows (free or occupied) where the truth is known too
  (outside the venue's walls there is nothing to compare with);
* ``occupied_iou``: over the seen region, true positives / (true positives + phantoms +
  misses), where a grid-occupied cell is a true positive if a truth-occupied cell lies within
  ``tolerance_cells`` (default 1: the quantisation of both maps — a box face on a cell border
  puts its noisy points on either side), a phantom otherwise, and a truth-occupied cell is a
  miss if no grid-occupied cell lies within the tolerance. ``occupied_iou_strict`` is the
  plain cell-by-cell |∩| / |∪|. Cells the grid never saw (the far side of a wall, the inside
  of a box) count in neither;
* ``free_precision``: of the cells the grid calls free, the share the truth calls free — a free
  cell on an obstacle is the error that walks a user into it;
* ``seen_fraction``: of the truth's free floor, the share the grid knows.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from seatcane_common.grid import CellState, GridMap


def _transform(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([x + c * points[:, 0] - s * points[:, 1],
                            y + s * points[:, 0] + c * points[:, 1]])


def grid_metrics(grid: GridMap, truth: GridMap,
                 T_truth_grid: tuple[float, float, float] = (0.0, 0.0, 0.0),  # noqa: N803
                 tolerance_cells: int = 1) -> dict[str, float]:
    rows, cols = np.indices(grid.shape)
    centres = _transform(grid.centers(rows.ravel(), cols.ravel()), T_truth_grid)
    truth_state = truth.state_at(centres).reshape(grid.shape)
    seen = (grid.states != CellState.UNKNOWN) & (truth_state != CellState.UNKNOWN)
    grid_occupied = (grid.states == CellState.OCCUPIED) & seen
    truth_occupied = (truth_state == CellState.OCCUPIED) & seen
    union = int(np.count_nonzero(grid_occupied | truth_occupied))
    strict = float(np.count_nonzero(grid_occupied & truth_occupied) / union) if union else 1.0
    size = 2 * tolerance_cells + 1
    near_truth = ndimage.binary_dilation(truth_state == CellState.OCCUPIED,
                                         np.ones((size, size), bool))
    near_grid = ndimage.binary_dilation(grid.states == CellState.OCCUPIED,
                                        np.ones((size, size), bool))
    true_positive = int(np.count_nonzero(grid_occupied & near_truth))
    phantom = int(np.count_nonzero(grid_occupied & ~near_truth))
    missed = int(np.count_nonzero(truth_occupied & ~near_grid))
    total = true_positive + phantom + missed
    iou = true_positive / total if total else 1.0
    grid_free = (grid.states == CellState.FREE) & seen
    free = int(np.count_nonzero(grid_free))
    precision = float(np.count_nonzero(grid_free & (truth_state == CellState.FREE)) / free) \
        if free else 1.0
    truth_free = np.flatnonzero(truth.states.reshape(-1) == CellState.FREE)
    t_rows, t_cols = np.unravel_index(truth_free, truth.shape)
    x, y, yaw = T_truth_grid
    c, s = math.cos(yaw), math.sin(yaw)
    local = truth.centers(t_rows, t_cols) - (x, y)
    in_grid = np.column_stack([c * local[:, 0] + s * local[:, 1],
                               -s * local[:, 0] + c * local[:, 1]])
    seen_fraction = float(np.mean(grid.state_at(in_grid) != CellState.UNKNOWN)) \
        if len(truth_free) else 0.0
    return {"occupied_iou": iou, "occupied_iou_strict": strict, "free_precision": precision,
            "seen_fraction": seen_fraction}
