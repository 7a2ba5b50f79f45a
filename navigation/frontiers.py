"""Frontiers of the occupancy grid — where seen free floor meets unseen space — and the one
to walk to when the seats in view are poor (frontier-based exploration, after Yamauchi 1997).

The frontier chosen is the one that reveals most per metre walked. A frontier's gain is the
unseen floor the camera would see from its goal: rays cast all round the goal, out to the
camera's useful range, each stopped at the first occupied cell (a seen wall, a table). So
space behind the venue's seen walls adds nothing, and a doorway into unseen space adds a
lot. Its cost is the walk to the goal, measured through the space the body fits in (not as
the crow flies), plus a fixed allowance for the turn in place made there.

Pure functions of a grid, the user's position and the configuration; the session decides
when to explore and guides the user to the goal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from navigation.cellgraph import free_cell_graph
from navigation.config import ExploreConfig
from navigation.cspace import ConfigurationSpace
from seatcane_common.grid import CellState, GridMap

_FOUR = ndimage.generate_binary_structure(2, 1)
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Frontier:
    """One stretch of frontier and where to stand to look past it."""

    goal: tuple[float, float]   # where the user stands: free for the body, reachable
    cells: int                  # frontier cells in the stretch
    gain_m2: float              # unseen floor within view of the goal
    distance_m: float           # the walk to the goal through the free space
    utility: float              # gain per metre (the walk plus the turn's allowance)


def frontier_cells(grid: GridMap) -> NDArray[np.bool_]:
    """Free cells beside an unknown one (four-neighbour), or on the grid's edge (beyond it
    nothing is known)."""
    unknown = np.pad(grid.unknown, 1, constant_values=True)
    beside = ndimage.binary_dilation(unknown, structure=_FOUR)[1:-1, 1:-1]
    return grid.free & beside


def unseen_interior_m2(grid: GridMap) -> float:
    """The unseen floor inside what the map has seen of the venue: the unknown area within
    the convex hull of the occupied cells (the walls and furniture seen so far).

    After a scan in place, a room the camera's 5 m cover holds only the shadows behind its
    furniture (the paper's rooms: 2–3 m²); a café or a classroom whose far side lay beyond
    the camera's range holds that side too (10–30 m²). A frontier's own gain cannot tell
    these apart: from a place a few metres on, the tables and chairs in between stop most of
    its rays."""
    rows, cols = np.nonzero(grid.occupied)
    if rows.size < 3:
        return 0.0
    hull = cv2.convexHull(np.stack([cols, rows], axis=1).astype(np.int32))
    inside = np.zeros(grid.shape, dtype=np.uint8)
    cv2.fillPoly(inside, [hull], 1)
    return float(np.count_nonzero(grid.unknown & inside.astype(bool))) * grid.resolution ** 2


def geodesic_distances(free: NDArray[np.bool_], start: tuple[int, int], resolution: float
                       ) -> NDArray[np.float64]:
    """Per cell, the shortest eight-neighbour walk (m) from the start cell through free cells
    (inf where none leads, or the start is not free)."""
    height, width = free.shape
    out = np.full(free.shape, np.inf)
    r0, c0 = start
    if not (0 <= r0 < height and 0 <= c0 < width and free[r0, c0]):
        return out
    cells = free_cell_graph(free, resolution)
    distances = dijkstra(cells.graph, directed=False, indices=int(cells.index[r0, c0]))
    out[cells.rows, cells.cols] = distances
    return out


def ray_stops(grid: GridMap, config: ExploreConfig,
              see_through: Sequence[tuple[float, float]] = ()) -> NDArray[np.bool_]:
    """The cells that stop a ray: the occupied ones, less those within
    ``config.see_through_radius_m`` of the tables mapped (``see_through``), with gaps of up
    to ``wall_gap_cells`` closed.

    A table does not stop it: walking round one shows what is behind it, so the floor
    beyond the tables of a café is worth the walk; a wall's far side is not. A wall seen at
    a grazing angle is mapped with gaps a cell or two wide: closed, or the rays leak through
    into the unseen space outside the venue and a fully seen room looks worth exploring."""
    occupied = grid.occupied
    if see_through:
        occupied = occupied & ~grid.near(np.array(see_through), config.see_through_radius_m)
    return _closed(occupied, config.wall_gap_cells)


def view_gain(grid: GridMap, point: NDArray[np.floating], config: ExploreConfig,
              stops: NDArray[np.bool_] | None = None) -> float:
    """The unseen area (m²) within ``config.view_range_m`` of the point that rays from it
    reach before a cell that stops them (``stops``, default ``ray_stops(grid, config)``;
    off the grid counts as unseen)."""
    angles = 2 * math.pi * np.arange(config.rays) / config.rays
    step = grid.resolution
    ranges = np.arange(step, config.view_range_m + 1e-9, step)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    samples = np.asarray(point, dtype=np.float64)[None, None, :2] + \
        ranges[None, :, None] * directions[:, None, :]
    states = grid.state_at(samples)
    stops = ray_stops(grid, config) if stops is None else stops
    rows, cols = grid.cells(samples)
    inside = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])
    stopped = np.zeros(states.shape, dtype=bool)
    stopped[inside] = stops[rows[inside], cols[inside]]
    # Along each ray, the samples before the first that stops it.
    before_wall = np.cumsum(stopped, axis=1) == 0
    unseen = before_wall & (states == CellState.UNKNOWN)
    # Each sample stands for the ring sector it lies in: r·dθ·dr.
    area = ranges[None, :] * (2 * math.pi / config.rays) * step
    return float((unseen * area).sum())


def _closed(occupied: NDArray[np.bool_], gap_cells: int) -> NDArray[np.bool_]:
    """Occupied cells with gaps up to ``gap_cells`` wide between them filled."""
    if gap_cells <= 0:
        return occupied
    structure = np.ones((2 * gap_cells + 1,) * 2, dtype=bool)
    return np.asarray(ndimage.binary_closing(occupied, structure=structure, border_value=0))


def frontiers(grid: GridMap, user: tuple[float, float] | NDArray[np.floating],
              body_radius_m: float, config: ExploreConfig | None = None,
              see_through: Sequence[tuple[float, float]] = ()) -> list[Frontier]:
    """Every stretch of frontier with a reachable place to look from and at least
    ``config.min_gain_m2`` to reveal (rays pass the tables at ``see_through``), most
    revealing per metre first."""
    config = config or ExploreConfig()
    stops = ray_stops(grid, config, see_through)
    # Seen free floor only, not the box's-shadow pockets the walk itself may cross
    # (``NavConfig.walkable_pocket_m2``): a place to look from is chosen where the floor
    # was seen, and its distance is the longer way round at worst.
    cspace = ConfigurationSpace(grid, body_radius_m, unknown_is_obstacle=True)
    start = cspace.nearest_free(np.asarray(user, dtype=np.float64)[:2], config.start_snap_m)
    if start is None:
        return []
    rows, cols = grid.cells(start[None, :])
    walk = geodesic_distances(cspace.free_mask, (int(rows[0]), int(cols[0])), grid.resolution)
    reachable = np.isfinite(walk)
    labels, count = ndimage.label(frontier_cells(grid), structure=_EIGHT)
    found = []
    for label in range(1, count + 1):
        stretch = labels == label
        size = int(stretch.sum())
        if size < config.min_frontier_cells:
            continue
        # Where to stand: a reachable place within look_from_m of the stretch, the nearest
        # to its middle (the frontier cell nearest its centroid), walk length breaking ties.
        # (In the stretch's window: a distance transform of the whole grid per stretch
        # costs milliseconds each.)
        s_rows, s_cols = np.nonzero(stretch)
        pad = math.ceil(config.look_from_m / grid.resolution) + 1
        r0, c0 = max(int(s_rows.min()) - pad, 0), max(int(s_cols.min()) - pad, 0)
        r1 = min(int(s_rows.max()) + pad + 1, grid.shape[0])
        c1 = min(int(s_cols.max()) + pad + 1, grid.shape[1])
        window = ndimage.distance_transform_edt(~stretch[r0:r1, c0:c1]) * grid.resolution
        spots = np.zeros(grid.shape, dtype=bool)
        spots[r0:r1, c0:c1] = (window <= config.look_from_m) & reachable[r0:r1, c0:c1]
        if not spots.any():
            continue
        centroid = np.array([s_rows.mean(), s_cols.mean()])
        middle = int(np.argmin(np.hypot(s_rows - centroid[0], s_cols - centroid[1])))
        middle_xy = grid.centers(s_rows[middle], s_cols[middle])
        p_rows, p_cols = np.nonzero(spots)
        centres = grid.centers(p_rows, p_cols)
        to_middle = np.hypot(*(centres - middle_xy).T)
        best = int(np.argmin(to_middle + 0.1 * walk[p_rows, p_cols]))
        goal = centres[best]
        distance = float(walk[p_rows[best], p_cols[best]])
        gain = view_gain(grid, goal, config, stops)
        if gain < config.min_gain_m2 or not \
                config.min_distance_m <= distance <= config.max_distance_m:
            continue
        found.append(Frontier((float(goal[0]), float(goal[1])), size, gain, distance,
                              gain / (distance + config.turn_allowance_m)))
    return sorted(found, key=lambda f: -f.utility)
