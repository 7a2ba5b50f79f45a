"""A 2D log-odds occupancy grid fused from depth points in the world frame.

Each point is classified by its height above the floor: an obstacle (within the obstacle
band), floor, a drop-off (clearly below the floor: a step down is an obstacle too), or
above the band (the ceiling: ignored). Obstacle and drop-off points mark their cells hit.

Free space is what the camera saw through down to the floor. Around the camera the points are
binned by bearing; in each bin the cells from the nearest floor point out to the nearest
obstacle (or, with none, the farthest floor point) are carved free, and every floor point's
cell is free. Carving starts at the nearest floor point, not at the camera: nearer than that,
the camera looked over the floor, and a low box in its blind zone under the lens must not be
declared free. A cell hit in this frame is never freed by the same frame. Log-odds are clamped,
so the map can change (a person who leaves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from seatcane_common.grid import CellState, GridMap
from slam.grid.config import GridConfig

_NEIGHBOURS = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class ScanStats:
    """What one scan contributed."""

    obstacle_points: int
    drop_points: int
    floor_points: int
    ignored_points: int
    hit_cells: int
    free_cells: int


@dataclass(frozen=True)
class ClassifiedScan:
    """A scan's points split by height class (world x, y only), and where it was seen from."""

    camera_xy: NDArray[np.float64]
    hits: NDArray[np.float64]      # obstacle and drop-off points
    floor: NDArray[np.float64]
    counts: tuple[int, int, int, int]  # obstacle, drop, floor, ignored
    camera_height: float = 0.0     # above the floor
    # Per hit, the share of its range the ray stays above the floor: 1 for an obstacle; for a
    # drop-off point, where its ray dips under the floor's level (past the rim).
    hit_reach: NDArray[np.float64] | None = None
    # The highest ray seen: (x, y) and height above the floor of every point, any class.
    all_xy: NDArray[np.float64] | None = None
    all_height: NDArray[np.float64] | None = None

    def bounds(self) -> tuple[float, float, float, float]:
        xy = np.vstack([self.camera_xy[None, :], self.hits, self.floor])
        low, high = xy.min(axis=0), xy.max(axis=0)
        return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def classify(points: NDArray[np.floating], camera_xy: NDArray[np.floating], floor_z: float,
             config: GridConfig, camera_z: float | None = None) -> ClassifiedScan:
    """Split world points by height above the floor (``camera_z``: the camera's world z)."""
    height = points[:, 2] - floor_z
    # Far floor reads higher than near floor (the depth's error grows with range, and a
    # degree of tilt is 5 cm at 3 m): an obstacle must stand clear of that error there.
    lowest: float | NDArray[np.float64] = float(config.obstacle_min_height_m)
    if config.obstacle_height_per_m > 0:
        reach_xy = np.hypot(points[:, 0] - float(np.ravel(camera_xy)[0]),
                            points[:, 1] - float(np.ravel(camera_xy)[1]))
        lowest = np.maximum(lowest, config.obstacle_height_per_m * reach_xy)
    obstacle = (height >= lowest) & (height <= config.obstacle_max_height_m)
    drop = height <= -config.drop_min_depth_m
    # Between the floor band and a clear drop lies what is neither (a pit's rim, noise, far
    # points under the ranged threshold): it proves nothing, so it is ignored rather than
    # called floor.
    floor = (height > -config.floor_tolerance_m) & (height < config.obstacle_min_height_m)
    hits = obstacle | drop
    xy = np.asarray(points[:, :2], dtype=np.float64)
    ignored = len(points) - int(hits.sum()) - int(floor.sum())
    camera_height = (camera_z - floor_z) if camera_z is not None else 0.0
    reach = np.ones(int(hits.sum()))
    if camera_z is not None and camera_height > 0:
        hit_height = height[hits]
        below = hit_height < 0
        reach[below] = camera_height / (camera_height - hit_height[below])
    return ClassifiedScan(np.asarray(camera_xy, dtype=np.float64).reshape(2), xy[hits], xy[floor],
                          (int(obstacle.sum()), int(drop.sum()), int(floor.sum()), ignored),
                          camera_height=camera_height, hit_reach=reach,
                          all_xy=xy if camera_z is not None else None,
                          all_height=height.astype(np.float64) if camera_z is not None else None)


class OccupancyGrid:
    """Log-odds per cell on a lattice anchored at the world origin, growing as needed."""

    def __init__(self, config: GridConfig | None = None) -> None:
        self.config = config or GridConfig()
        self.resolution = self.config.resolution_m
        self.log_odds = np.zeros((0, 0), dtype=np.float32)
        self.offset = (0, 0)  # (row, col) of cell (0, 0) on the lattice
        self._bins = max(1, round(360.0 / self.config.angular_bin_deg))

    # --- geometry -------------------------------------------------------------------------

    @property
    def origin(self) -> tuple[float, float]:
        return (self.offset[1] * self.resolution, self.offset[0] * self.resolution)

    def _lattice(self, xy: NDArray[np.floating]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        cells = np.floor(np.asarray(xy) / self.resolution).astype(np.int64)
        return cells[..., 1], cells[..., 0]

    def ensure(self, min_x: float, min_y: float, max_x: float, max_y: float) -> None:
        """Grow the grid (by whole chunks) so it covers the box."""
        chunk = max(1, round(self.config.growth_chunk_m / self.resolution))
        low_r = math.floor(min_y / self.resolution)
        low_c = math.floor(min_x / self.resolution)
        high_r = math.floor(max_y / self.resolution) + 1
        high_c = math.floor(max_x / self.resolution) + 1
        rows, cols = self.log_odds.shape
        r0, c0 = self.offset
        if rows and low_r >= r0 and low_c >= c0 and high_r <= r0 + rows and high_c <= c0 + cols:
            return
        if rows == 0:
            r0, c0, r1, c1 = low_r, low_c, high_r, high_c
        else:
            r1, c1 = r0 + rows, c0 + cols
        new_r0 = min(r0, (low_r // chunk) * chunk)
        new_c0 = min(c0, (low_c // chunk) * chunk)
        new_r1 = max(r1, -((-high_r) // chunk) * chunk)
        new_c1 = max(c1, -((-high_c) // chunk) * chunk)
        grown = np.zeros((new_r1 - new_r0, new_c1 - new_c0), dtype=np.float32)
        if rows:
            grown[r0 - new_r0:r0 - new_r0 + rows, c0 - new_c0:c0 - new_c0 + cols] = self.log_odds
        self.log_odds = grown
        self.offset = (new_r0, new_c0)

    # --- fusion ---------------------------------------------------------------------------

    def integrate(self, scan: ClassifiedScan) -> ScanStats:
        """Fuse one classified scan."""
        cfg = self.config
        verified = self._verified_range(scan)
        floor_bin, floor_range = self._polar(scan, scan.floor)
        carved, floor_cap = self._carve(scan, verified, floor_bin, floor_range)
        x0, y0, x1, y1 = scan.bounds()
        if len(carved):
            low, high = carved.min(axis=0), carved.max(axis=0)
            x0, y0 = min(x0, float(low[0])), min(y0, float(low[1]))
            x1, y1 = max(x1, float(high[0])), max(y1, float(high[1]))
        self.ensure(x0, y0, x1, y1)
        # Work in the window the scan covers: per-cell masks there, no sorting of indices.
        (r0, c0), (r1, c1) = self._cell(x0, y0), self._cell(x1, y1)
        rows, cols = r1 - r0 + 1, c1 - c0 + 1
        window = self.log_odds[r0:r1 + 1, c0:c1 + 1]
        hit = np.zeros(rows * cols, dtype=bool)
        hit[self._local(scan.hits, r0, c0, cols)] = True
        free = np.zeros(rows * cols, dtype=bool)
        # Floor points are free cells, within their bin's verified range.
        trusted = floor_range <= np.minimum(verified, floor_cap)[floor_bin]
        free[self._local(scan.floor[trusted], r0, c0, cols)] = True
        free[self._local(carved, r0, c0, cols)] = True
        # This frame never frees what it sees occupied, nor the cells next to it: a floor point
        # beside a box face (or under a chair seat, between its legs) lands within a cell of
        # the obstacle, and a cell's worth of free space is not worth walking into it.
        guard = ndimage.binary_dilation(hit.reshape(rows, cols), _NEIGHBOURS).reshape(-1) \
            if cfg.free_guard_cells else hit
        free &= ~guard
        hit_rows, hit_cols = np.nonzero(hit.reshape(rows, cols))
        free_rows, free_cols = np.nonzero(free.reshape(rows, cols))
        # Depth noise grows with z² (σ = 10 cm at 4.5 m): a far hit is weaker evidence, so
        # the scatter in front of a far wall is outvoted by the floor seen there.
        distance = np.hypot(
            (self.offset[1] + c0 + hit_cols + 0.5) * self.resolution - scan.camera_xy[0],
            (self.offset[0] + r0 + hit_rows + 0.5) * self.resolution - scan.camera_xy[1])
        weight = np.minimum(1.0, (cfg.hit_full_weight_range_m / np.maximum(distance, 1e-3)) ** 2)
        window[hit_rows, hit_cols] = np.clip(
            window[hit_rows, hit_cols] + cfg.log_odds_hit * weight, cfg.log_odds_min,
            cfg.log_odds_max)
        window[free_rows, free_cols] = np.clip(
            window[free_rows, free_cols] + cfg.log_odds_miss, cfg.log_odds_min,
            cfg.log_odds_max)
        obstacle, drop, floor, ignored = scan.counts
        return ScanStats(obstacle, drop, floor, ignored, int(hit_rows.size), int(free_rows.size))

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        """Array (row, col) of a point inside the grid."""
        return (math.floor(y / self.resolution) - self.offset[0],
                math.floor(x / self.resolution) - self.offset[1])

    def _local(self, xy: NDArray[np.float64], r0: int, c0: int, cols: int
               ) -> NDArray[np.int64]:
        """Flat indices of points in the window starting at array cell (r0, c0)."""
        if len(xy) == 0:
            return np.zeros(0, dtype=np.int64)
        r, c = self._lattice(xy)
        return (r - self.offset[0] - r0) * cols + (c - self.offset[1] - c0)

    def _carve(self, scan: ClassifiedScan, verified: NDArray[np.float64],
               floor_bin: NDArray[np.int64], floor_range: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points (x, y) on the stretches seen through, bin by bin (see the module docstring),
        half a cell apart so every cell crossed holds one; and per bin, the range beyond which
        floor points are not to be marked free (a cell short of a drop-off's rim)."""
        none = np.zeros((0, 2))
        if len(scan.floor) == 0:
            return none, np.full(self._bins, np.inf)
        bins = self._bins
        width = 2.0 * math.pi / bins
        nearest_floor = np.full(bins, np.inf)
        np.minimum.at(nearest_floor, floor_bin, floor_range)
        limit = np.full(bins, -np.inf)
        np.maximum.at(limit, floor_bin, floor_range)
        floor_cap = np.full(bins, np.inf)  # floor points beyond this are not marked free
        if len(scan.hits):
            hit_bin, hit_range = self._polar(scan, scan.hits)
            nearest_hit = np.full(bins, np.inf)
            np.minimum.at(nearest_hit, hit_bin, hit_range)
            blocked = np.isfinite(nearest_hit)
            # Stop half a cell short of the obstacle, so its own cell is never carved.
            limit[blocked] = nearest_hit[blocked] - 0.5 * self.resolution
            if scan.hit_reach is not None and (scan.hit_reach < 1.0).any():
                # Past a drop-off's rim the rays still see no obstacle, but there is no floor
                # under them: carving must stop at the last floor point before the drop.
                drop = scan.hit_reach < 1.0
                nearest_drop = np.full(bins, np.inf)
                np.minimum.at(nearest_drop, hit_bin[drop], hit_range[drop])
                before = floor_range < nearest_drop[floor_bin]
                rim = np.full(bins, -np.inf)
                np.maximum.at(rim, floor_bin[before], floor_range[before])
                has_drop = np.isfinite(nearest_drop)
                # The rim's own cell is half hole: keep a cell back from it.
                cap = rim - self.resolution
                limit[has_drop] = np.minimum(limit[has_drop], cap[has_drop])
                floor_cap[has_drop] = cap[has_drop]
        limit = np.minimum(limit, verified)
        start = nearest_floor
        usable = np.isfinite(start) & (limit > start)
        if not usable.any():
            return none, floor_cap
        step = 0.5 * self.resolution
        chosen = np.flatnonzero(usable)
        counts = np.ceil((limit[chosen] - start[chosen]) / step).astype(np.int64) + 1
        owner = np.repeat(chosen, counts)
        first = np.repeat(np.cumsum(counts) - counts, counts)
        distance = start[owner] + (np.arange(owner.size) - first) * step
        distance = np.minimum(distance, limit[owner])
        angle = -math.pi + (owner + 0.5) * width
        return scan.camera_xy + np.column_stack([distance * np.cos(angle),
                                                 distance * np.sin(angle)]), floor_cap

    def _polar(self, scan: ClassifiedScan, xy: NDArray[np.float64]
               ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        width = 2.0 * math.pi / self._bins
        d = xy - scan.camera_xy
        angle = np.arctan2(d[:, 1], d[:, 0])
        index = np.floor((angle + math.pi) / width).astype(np.int64) % self._bins
        return index, np.hypot(d[:, 0], d[:, 1])

    def _verified_range(self, scan: ClassifiedScan) -> NDArray[np.float64]:
        """Per bin, how far the camera checked the space up to ``verify_height_m``.

        A floor point proves the floor is there, not that the space above it is empty: under a
        chair seat or a table top the floor is visible too. A cell counts as free only where
        the bin's highest ray still passes at least ``verify_height_m`` above the floor, so a
        seat (0.45 m) beyond the top of a steeply pitched camera's view is never carved away.
        """
        bins = self._bins
        verified = np.full(bins, np.inf)
        if scan.all_xy is None or scan.all_height is None or len(scan.all_xy) == 0:
            return verified
        # The highest rays come from the image's top rows; a quarter of the points finds them.
        index, distance = self._polar(scan, scan.all_xy[::4])
        slope = (scan.all_height[::4] - scan.camera_height) / np.maximum(distance, 1e-6)
        steepest_up = np.full(bins, -np.inf)
        np.maximum.at(steepest_up, index, slope)
        need = self.config.verify_height_m - scan.camera_height  # < 0: the camera is higher
        downward = steepest_up < 0
        reach = np.full(bins, np.inf)
        with np.errstate(divide="ignore"):
            reach[downward] = np.where(need < 0, need / steepest_up[downward], 0.0)
        reach[~np.isfinite(steepest_up)] = 0.0  # nothing seen in that bin
        return reach

    # --- output ---------------------------------------------------------------------------

    def states(self) -> NDArray[np.int8]:
        states = np.full(self.log_odds.shape, CellState.UNKNOWN, dtype=np.int8)
        states[self.log_odds > self.config.occupied_above] = CellState.OCCUPIED
        states[self.log_odds < self.config.free_below] = CellState.FREE
        return states

    def to_gridmap(self) -> GridMap:
        if self.log_odds.size == 0:
            return GridMap(np.full((1, 1), CellState.UNKNOWN, dtype=np.int8), self.resolution,
                           self.origin)
        return GridMap(self.states(), self.resolution, self.origin)

    def copy(self) -> OccupancyGrid:
        twin = OccupancyGrid(self.config)
        twin.log_odds = self.log_odds.copy()
        twin.offset = self.offset
        return twin

    def copy_window(self, other: OccupancyGrid, rows: slice, cols: slice) -> None:
        """Take ``other``'s log-odds for a window given in this grid's lattice rows/cols."""
        self.ensure(cols.start * self.resolution, rows.start * self.resolution,
                    (cols.stop - 0.5) * self.resolution, (rows.stop - 0.5) * self.resolution)
        other.ensure(cols.start * self.resolution, rows.start * self.resolution,
                     (cols.stop - 0.5) * self.resolution, (rows.stop - 0.5) * self.resolution)
        mine = (slice(rows.start - self.offset[0], rows.stop - self.offset[0]),
                slice(cols.start - self.offset[1], cols.stop - self.offset[1]))
        theirs = (slice(rows.start - other.offset[0], rows.stop - other.offset[0]),
                  slice(cols.start - other.offset[1], cols.stop - other.offset[1]))
        self.log_odds[mine] = other.log_odds[theirs]
