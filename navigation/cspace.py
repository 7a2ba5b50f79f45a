"""The configuration space of a walking cane user: the grid's obstacles grown by the body's
radius, with O(1) validity from a distance transform."""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from seatcane_common.grid import CellState, GridMap


class ConfigurationSpace:
    """Where the centre of the user's body may be."""

    def __init__(self, grid: GridMap, body_radius: float, unknown_is_obstacle: bool = True,
                 walkable_pocket_m2: float = 0.0) -> None:
        """``walkable_pocket_m2``: unseen pockets up to this size, seen round on every side
        (``GridMap.pockets_filled``), count as free even when unseen space does not: the
        shadow of a box is walked through, not round the room (the camera sees it on the
        way, and guidance replans if something was there). :attr:`grid` is then that
        filled copy, not the grid given."""
        if unknown_is_obstacle and walkable_pocket_m2 > 0:
            grid = grid.pockets_filled(walkable_pocket_m2)
        self.grid = grid
        self.body_radius = body_radius
        self.optimistic = not unknown_is_obstacle   # unseen space counts as free
        self.clearance = grid.distance_to_obstacle(unknown_is_obstacle)
        # Distances are between cell centres; half a cell more keeps the body off the
        # obstacle cell's near edge.
        self.free_mask = self.clearance >= body_radius + 0.5 * grid.resolution
        if unknown_is_obstacle:
            self.free_mask &= grid.states != CellState.UNKNOWN
        self.segment_step = grid.resolution / 4.0  # finer than a cell

    @functools.cached_property
    def occupied_clearance(self) -> NDArray[np.float64]:
        """Per cell, the distance (m, between cell centres) to the nearest occupied cell,
        unseen space not counted: how much room there is beside what is there."""
        if self.optimistic:
            return self.clearance
        return self.grid.distance_to_obstacle(unknown_is_obstacle=False)

    @functools.cached_property
    def occupied_things(self) -> NDArray[np.int32]:
        """Per cell, which thing it is part of: the occupied cells' eight-connected
        components, numbered from 1 (0: not occupied). A room's walls are one thing."""
        labels, _ = ndimage.label(self.grid.states == CellState.OCCUPIED,
                                  structure=np.ones((3, 3), bool))
        return np.asarray(labels, dtype=np.int32)

    def is_free(self, x: float, y: float) -> bool:
        rows, cols = self.grid.shape
        col = math.floor((x - self.grid.origin[0]) / self.grid.resolution)
        row = math.floor((y - self.grid.origin[1]) / self.grid.resolution)
        return 0 <= row < rows and 0 <= col < cols and bool(self.free_mask[row, col])

    def free_at(self, points: NDArray[np.floating]) -> NDArray[np.bool_]:
        rows, cols = self.grid.cells(np.asarray(points, dtype=np.float64))
        height, width = self.grid.shape
        inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        out = np.zeros(rows.shape, dtype=bool)
        out[inside] = self.free_mask[rows[inside], cols[inside]]
        return out

    def segment_free(self, a: NDArray[np.floating], b: NDArray[np.floating]) -> bool:
        a = np.asarray(a, dtype=np.float64)
        b = np.asarray(b, dtype=np.float64)
        count = max(2, int(np.ceil(np.linalg.norm(b - a) / self.segment_step)) + 1)
        t = np.linspace(0.0, 1.0, count)[:, None]
        return bool(self.free_at(a + t * (b - a)).all())

    def nearest_free(self, point: tuple[float, float] | NDArray[np.floating], radius: float
                     ) -> NDArray[np.float64] | None:
        """The point itself when the body fits there, else the centre of the nearest free
        cell within ``radius`` (a user pressed against an obstacle steps there first), else
        None."""
        x, y = float(point[0]), float(point[1])
        if self.is_free(x, y):
            return np.array([x, y])
        rows, cols = np.nonzero(self.free_mask)
        if len(rows) == 0:
            return None
        centres = self.grid.centers(rows, cols)
        distances = np.hypot(centres[:, 0] - x, centres[:, 1] - y)
        best = int(np.argmin(distances))
        return centres[best] if distances[best] <= radius else None

    def component_of(self, x: float, y: float) -> NDArray[np.bool_] | None:
        """The free cells connected to (x, y), or None when (x, y) is not free."""
        if not self.is_free(x, y):
            return None
        # Side by side only, as the search moves: it steps diagonally only where both cells
        # beside the step are free too, so two regions touching at a corner are apart for
        # it. Labelled with the corners, a seat's approach point behind such a pinch was
        # taken for reachable, the search found no way, and the seat was dropped as "no
        # path within the budget" (room 3, choice trial r9, after f77a4cf).
        labels, _ = ndimage.label(self.free_mask)
        rows, cols = self.grid.cells(np.array([[x, y]]))
        return labels == labels[rows[0], cols[0]]
