"""A 2D occupancy map of the floor plane, as the later stages consume it.

Whoever builds the map (the SLAM grid from depth, the simulator's ground truth, a ROS
``map_server`` file) hands the scorer and the planner a :class:`GridMap`: one state per cell
and the cells' geometry, nothing of how the states were found. Row ``i`` covers
y ∈ [origin_y + i·res, origin_y + (i+1)·res), column ``j`` likewise in x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from seatcane_common.errors import SeatcaneError


class CellState(IntEnum):
    UNKNOWN = -1
    FREE = 0
    OCCUPIED = 1


class GridError(SeatcaneError):
    """A map that cannot be used (wrong shape, bad resolution, values outside the states)."""


@dataclass(frozen=True)
class GridMap:
    """Cell states (int8: −1 unknown, 0 free, 1 occupied) and where the cells lie."""

    states: NDArray[np.int8]
    resolution: float            # cell size (m)
    origin: tuple[float, float]  # (x, y) of the outer corner of cell (0, 0)

    def __post_init__(self) -> None:
        if self.states.ndim != 2 or self.states.size == 0:
            raise GridError(f"a grid needs a non-empty 2D array, got shape {self.states.shape}")
        if not np.isfinite(self.resolution) or self.resolution <= 0:
            raise GridError(f"grid resolution must be positive, got {self.resolution}")
        if not np.isin(self.states, (-1, 0, 1)).all():
            raise GridError("grid states must be −1 (unknown), 0 (free) or 1 (occupied)")

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.states.shape[0]), int(self.states.shape[1]))

    @property
    def occupied(self) -> NDArray[np.bool_]:
        return self.states == CellState.OCCUPIED

    @property
    def free(self) -> NDArray[np.bool_]:
        return self.states == CellState.FREE

    @property
    def unknown(self) -> NDArray[np.bool_]:
        return self.states == CellState.UNKNOWN

    def cells(self, points: NDArray[np.floating]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(rows, cols) of the cells holding points (…×2, x and y); may lie outside the grid."""
        points = np.asarray(points, dtype=np.float64)
        cols = np.floor((points[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        rows = np.floor((points[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return rows, cols

    def centers(self, rows: NDArray[np.integer], cols: NDArray[np.integer]
                ) -> NDArray[np.float64]:
        """World (x, y) of cell centres."""
        return np.stack([self.origin[0] + (np.asarray(cols) + 0.5) * self.resolution,
                         self.origin[1] + (np.asarray(rows) + 0.5) * self.resolution], axis=-1)

    def state_at(self, points: NDArray[np.floating]) -> NDArray[np.int8]:
        """The state under each point; points off the grid are unknown."""
        rows, cols = self.cells(points)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        out = np.full(rows.shape, CellState.UNKNOWN, dtype=np.int8)
        out[inside] = self.states[rows[inside], cols[inside]]
        return out

    def segment_states(self, start: NDArray[np.floating], end: NDArray[np.floating],
                       step: float | None = None) -> NDArray[np.int8]:
        """States along a segment, sampled at ``step`` (default: a quarter cell)."""
        start = np.asarray(start, dtype=np.float64)
        end = np.asarray(end, dtype=np.float64)
        step = step or self.resolution / 4.0
        count = max(2, int(np.ceil(np.linalg.norm(end - start) / step)) + 1)
        t = np.linspace(0.0, 1.0, count)[:, None]
        return self.state_at(start + t * (end - start))

    def distance_to_obstacle(self, unknown_is_obstacle: bool = True) -> NDArray[np.float64]:
        """Per cell, the distance (m) from its centre to the nearest obstacle cell's centre
        (occupied, and unknown unless told otherwise); 0 on obstacles."""
        from scipy import ndimage

        obstacle = self.occupied | (self.unknown if unknown_is_obstacle else False)
        if not obstacle.any():
            return np.full(self.shape, np.inf)
        return np.asarray(ndimage.distance_transform_edt(~obstacle), dtype=np.float64) \
            * self.resolution

    def inflated(self, radius: float, unknown_is_obstacle: bool = True) -> GridMap:
        """A copy where every cell closer than ``radius`` to an obstacle is occupied: the
        configuration space of a body of that radius (the user plus the cane)."""
        states = self.states.copy()
        states[self.distance_to_obstacle(unknown_is_obstacle) < radius] = CellState.OCCUPIED
        if unknown_is_obstacle:
            states[self.unknown] = CellState.OCCUPIED
        return GridMap(states, self.resolution, self.origin)

    def pockets_filled(self, max_area_m2: float, min_free_border: float = 0.25) -> GridMap:
        """A copy where each pocket of unknown cells seen round — a connected patch of at
        most ``max_area_m2``, off the grid's edge, at least ``min_free_border`` of the cell
        sides round it facing seen free floor — is free: the floor in a low box's shadow,
        seen past on both sides; not the unseen space beyond a wall or a doorway (larger,
        or at the grid's edge), nor the unseen inside of something mapped all round
        (bordered by occupied cells only).

        Pockets are four-connected: unseen space is one patch only where it meets along a
        side, so a diagonal wall's corner gaps do not join the room's pockets to the
        outside (and a pocket meeting the outside at a corner only is its own)."""
        states = self.states.copy()
        if max_area_m2 <= 0 or not self.unknown.any():
            return GridMap(states, self.resolution, self.origin)
        from scipy import ndimage

        labels, count = ndimage.label(self.unknown)
        sizes = np.bincount(labels.ravel(), minlength=count + 1) * self.resolution**2
        edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        small = sizes <= max_area_m2
        small[0] = False
        small[edge] = False
        if not small.any():
            return GridMap(states, self.resolution, self.origin)
        # Every pocket's border at once: each side between a pocket's cell and a seen one
        # (an unseen four-neighbour is in the same pocket), counted per label.
        sides = np.zeros(count + 1)
        free_sides = np.zeros(count + 1)
        for inner, outer in (((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
                             ((slice(1, None), slice(None)), (slice(None, -1), slice(None)))):
            for here, there in ((inner, outer), (outer, inner)):
                label, beside = labels[here], self.states[there]
                seen = (label > 0) & (beside != CellState.UNKNOWN)
                sides += np.bincount(label[seen], minlength=count + 1)
                free_sides += np.bincount(label[seen & (beside == CellState.FREE)],
                                          minlength=count + 1)
        small &= free_sides >= min_free_border * np.maximum(sides, 1)
        states[small[labels]] = CellState.FREE
        return GridMap(states, self.resolution, self.origin)

    def stood_on(self, positions: NDArray[np.floating], radius: float) -> GridMap:
        """A copy where the unknown cells within ``radius`` of where someone stood are free.

        A camera on a cane cannot see the floor under the user (its blind zone reaches about
        0.6 m), yet nobody stands inside an obstacle: without this the planner finds its
        start in unknown space. Occupied cells stay occupied."""
        points = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        states = self.states.copy()
        rows, cols = self.cells(points)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        if not inside.any():
            return GridMap(states, self.resolution, self.origin)
        from scipy import ndimage

        # One distance transform for all the positions, in the window they span.
        pad = math.ceil(radius / self.resolution) + 1
        r0, c0 = max(int(rows[inside].min()) - pad, 0), max(int(cols[inside].min()) - pad, 0)
        r1 = min(int(rows[inside].max()) + pad + 1, self.shape[0])
        c1 = min(int(cols[inside].max()) + pad + 1, self.shape[1])
        seeds = np.ones((r1 - r0, c1 - c0), dtype=bool)
        seeds[rows[inside] - r0, cols[inside] - c0] = False
        window = np.asarray(ndimage.distance_transform_edt(seeds)) * self.resolution <= radius
        near = np.zeros(self.shape, dtype=bool)
        near[r0:r1, c0:c1] = window
        states[near & (states == CellState.UNKNOWN)] = CellState.FREE
        return GridMap(states, self.resolution, self.origin)

    def near(self, points: NDArray[np.floating], radius: float) -> NDArray[np.bool_]:
        """Cells whose centres lie within ``radius`` of any of the points (…×2, x and y),
        each point's window only."""
        out = np.zeros(self.shape, dtype=bool)
        reach = math.ceil(radius / self.resolution) + 1
        height, width = self.shape
        for x, y in np.asarray(points, dtype=np.float64).reshape(-1, 2):
            rows, cols = self.cells(np.array([[x, y]]))
            r0, r1 = max(int(rows[0]) - reach, 0), min(int(rows[0]) + reach + 1, height)
            c0, c1 = max(int(cols[0]) - reach, 0), min(int(cols[0]) + reach + 1, width)
            if r0 >= r1 or c0 >= c1:
                continue
            centres = self.centers(*np.mgrid[r0:r1, c0:c1])
            out[r0:r1, c0:c1] |= np.hypot(centres[..., 0] - x, centres[..., 1] - y) <= radius
        return out

    def bounds(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) covered by the grid."""
        height, width = self.shape
        return (self.origin[0], self.origin[1], self.origin[0] + width * self.resolution,
                self.origin[1] + height * self.resolution)

    def to_image(self) -> NDArray[np.uint8]:
        """A grey image, north up: free white, occupied black, unknown grey."""
        image = np.full(self.shape, 205, dtype=np.uint8)
        image[self.free] = 254
        image[self.occupied] = 0
        return image[::-1]


# A point whose free runs' resultant is under this share of their sum has no open side.
_MIN_OPENNESS = 0.1


def open_side(grid: GridMap, seat: NDArray[np.floating], seat_radius: float, depth_m: float = 1.5,
              bearings: int = 72) -> float | None:
    """The bearing (rad) from the seat's centre towards its free floor: the resultant of
    the free runs (to the first cell not seen free, out to ``depth_m``) on ``bearings``
    rays. That is the seat's open side — away from the table it stands at, the wall it
    stands against, its neighbours in a row — where it is sat on from, as a rule. None when
    the floor round it is about as free on every side (a chair in the open) or on none.
    (The map's landmarks carry no orientation; the grid shows where the room is.)"""
    seat = np.asarray(seat, dtype=np.float64)[:2]
    angles = 2 * np.pi * np.arange(bearings) / bearings
    radii = np.arange(seat_radius + 0.1, seat_radius + depth_m + 1e-9, grid.resolution / 2)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    points = seat[None, None, :] + radii[None, :, None] * directions[:, None, :]
    blocked = grid.state_at(points) != CellState.FREE
    # The free run on each bearing: up to the first cell not seen free.
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(radii))
    runs = first * (grid.resolution / 2)
    # The resultant of the free runs: open on three sides is open towards the middle one,
    # not to whichever of the three comes first. Open all round (or nowhere) has no side.
    x, y = float(runs @ np.cos(angles)), float(runs @ np.sin(angles))
    if math.hypot(x, y) < _MIN_OPENNESS * max(float(runs.sum()), 1e-9):
        return None
    return math.atan2(y, x)
