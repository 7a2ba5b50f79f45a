"""Paths that keep a comfortable clearance where the space allows: a clearance-weighted
shortest path over the configuration space's cells, and a pruning that keeps it.

Why not OMPL here: OMPL 2.0.1's Python bindings expose neither its clearance objectives
(``MaximizeMinClearanceObjective``, ``MultiOptimizationObjective``) nor a working
``stateCost`` override (a Python subclass's cost is never called; shared/STACK_NOTES.md), so
an OMPL planner can only minimise length. The objective is cheap to state on the grid the
configuration space already is: each cell costs its step length times a factor that is 1 at
the comfortable clearance or more and rises, quadratically, to ``1 + weight`` at the body's
hard limit. Dijkstra over the eight-connected free cells (scipy's csgraph) finds the exact
optimum of that cost on the grid, deterministically (a plan replays without a seed), in a
few milliseconds in a room.

The grid path is then pulled tight (:func:`prune_keeping_clearance`): a shortcut is kept only
where it stays free and keeps the comfortable clearance wherever the path it replaces had
it — the paper's pruning alone pulls every segment against the corners it passes.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from navigation.cellgraph import free_cell_graph
from navigation.cspace import ConfigurationSpace
from seatcane_common.grid import CellState

Point = NDArray[np.float64]
# Clearances from the distance transform are between cell centres; a shortcut sampled
# between them may read up to half a cell less than the cells it replaces.
_SAMPLING_SLACK_CELLS = 0.5
# The sweep of a turn in place: every 5° of it, from the hand (0.3 m ahead of the body's
# centre, ``CaneGeometry.mount_forward_m``) out to the cane's tip, its reach on from there.
_SWEEP_STEP_DEG = 5.0
_SWEEP_FROM_M = 0.3
_TREE_STRIDE = 3   # the search tree drawn: every third cell each way


def clearance_factor(clearance_m: NDArray[np.floating], body_m: float, comfortable_m: float,
                     weight: float) -> NDArray[np.float64]:
    """Per cell, the cost of a metre walked there: 1 at ``comfortable_m`` of clearance or
    more, ``1 + weight`` at ``body_m`` (the body's hard limit) or less, quadratic between
    (a little closer is cheap, brushing past is dear)."""
    clearance = np.asarray(clearance_m, dtype=np.float64)
    span = max(comfortable_m - body_m, 1e-9)
    shortfall = np.clip((comfortable_m - clearance) / span, 0.0, 1.0)
    return 1.0 + weight * shortfall**2


def comfort_clearance(cspace: ConfigurationSpace,
                      cells: tuple[NDArray[np.intp], NDArray[np.intp]] | None = None
                      ) -> NDArray[np.float64]:
    """Per cell (every cell, or the ``cells`` given as rows and columns), the room beside
    what is there (m, to the nearest occupied cell's edge): the cane touches objects, not
    unseen space (unseen space is already out of bounds for the body when the space is not
    optimistic)."""
    centres = cspace.occupied_clearance if cells is None else cspace.occupied_clearance[cells]
    return np.asarray(centres - 0.5 * cspace.grid.resolution, dtype=np.float64)


def grid_path(cspace: ConfigurationSpace, start: Point, goal: Point, comfortable_m: float,
              weight: float, tree: list[tuple[Point, Point]] | None = None
              ) -> list[Point] | None:
    """The cheapest eight-neighbour walk of cell centres from the start's cell to the goal's
    (``start`` and ``goal`` themselves at its ends), or None when none leads there. With
    ``tree``, the search's shortest-path tree over the cells no dearer than the goal (every
    third cell each way, for drawing) is appended to it as (parent, child) segments."""
    grid = cspace.grid
    free = cspace.free_mask
    height, width = free.shape
    rows, cols = grid.cells(np.array([start[:2], goal[:2]], dtype=np.float64))
    path_cells = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]
    for r, c in path_cells:
        if not (0 <= r < height and 0 <= c < width and free[r, c]):
            return None
    factor = clearance_factor(comfort_clearance(cspace), cspace.body_radius, comfortable_m,
                              weight)
    cells = free_cell_graph(free, grid.resolution, factor)
    free_rows, free_cols = cells.rows, cells.cols
    source, target = int(cells.index[path_cells[0]]), int(cells.index[path_cells[1]])
    costs, predecessors = dijkstra(cells.graph, directed=False, indices=source,
                                   return_predecessors=True, min_only=False)
    if source != target and predecessors[target] < 0:
        return None
    if tree is not None:
        shown = (free_rows % _TREE_STRIDE == 0) & (free_cols % _TREE_STRIDE == 0) & \
            (predecessors >= 0) & (costs <= costs[target])
        children = np.flatnonzero(shown)
        parents = predecessors[children]
        child_xy = grid.centers(free_rows[children], free_cols[children])
        parent_xy = grid.centers(free_rows[parents], free_cols[parents])
        tree.extend(zip(parent_xy, child_xy, strict=True))
    chain = [target]
    while chain[-1] != source:
        chain.append(int(predecessors[chain[-1]]))
    chain.reverse()
    centres = grid.centers(free_rows[chain], free_cols[chain])
    points = [np.asarray(p, dtype=np.float64) for p in centres]
    points[0] = np.asarray(start[:2], dtype=np.float64)
    if len(points) == 1:
        points.append(np.asarray(goal[:2], dtype=np.float64))
    else:
        points[-1] = np.asarray(goal[:2], dtype=np.float64)
    return points


def segment_samples(a: Point, b: Point, step: float) -> NDArray[np.float64]:
    count = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
    return a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)


def clearance_at(cspace: ConfigurationSpace, points: NDArray[np.floating]) -> NDArray[np.float64]:
    """The comfort clearance (m) at each point (0 outside the grid)."""
    rows, cols = cspace.grid.cells(np.asarray(points, dtype=np.float64))
    height, width = cspace.grid.shape
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    out = np.zeros(len(rows))
    # Only the cells asked for (this runs per segment and per candidate turn: building the
    # whole grid's array each call was most of the pruning's time).
    out[inside] = comfort_clearance(cspace, (rows[inside], cols[inside]))
    return out


def keeps_clearance(cspace: ConfigurationSpace, comfortable_m: float
                    ) -> Callable[[Point, Point, float], bool]:
    """A test of a shortcut a → b against the least clearance the path it replaces had
    (capped at ``comfortable_m``): free for the body all along, and never closer to what is
    there than that."""
    slack = _SAMPLING_SLACK_CELLS * cspace.grid.resolution
    room = comfort_clearance(cspace)
    height, width = cspace.grid.shape

    def test(a: Point, b: Point, replaced_min_m: float) -> bool:
        samples = segment_samples(a, b, cspace.segment_step)
        rows, cols = cspace.grid.cells(samples)
        inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        if not inside.all() or not cspace.free_mask[rows, cols].all():
            return False
        wanted = min(comfortable_m, replaced_min_m) - slack
        return bool(room[rows, cols].min() >= wanted)

    return test


def prune_keeping_clearance(path: list[Point], cspace: ConfigurationSpace,
                            comfortable_m: float) -> list[Point]:
    """Pull a dense path tight without giving up its clearance: from each kept point, the
    farthest later point reachable by a shortcut that ``keeps_clearance`` (string pulling),
    then the paper's rule (drop a waypoint whose neighbours see each other) under the same
    test. The first and the last points are kept."""
    points = [np.asarray(p, dtype=np.float64) for p in path]
    if len(points) <= 2:
        return points
    test = keeps_clearance(cspace, comfortable_m)
    # The path's own least clearance per segment, for the shortcut's test: between two of
    # its points, the least over the segments between them.
    segment_min = np.array([
        clearance_at(cspace, segment_samples(a, b, cspace.segment_step)).min()
        for a, b in itertools.pairwise(points)])

    def replaced(i: int, j: int) -> float:
        return float(segment_min[i:j].min())

    kept = [0]
    i = 0
    last = len(points) - 1
    while i < last:
        j = i + 1
        # Extend while the shortcut holds (visibility along a grid path is near-monotone:
        # the first failure ends the pull, which keeps this linear in the path's length).
        while j < last and test(points[i], points[j + 1], replaced(i, j + 1)):
            j += 1
        kept.append(j)
        i = j
    # The paper's rule on what is left, under the same test.
    changed = True
    while changed and len(kept) > 2:
        changed = False
        k = 1
        while k < len(kept) - 1:
            a, b = kept[k - 1], kept[k + 1]
            if test(points[a], points[b], replaced(a, b)):
                del kept[k]
                changed = True
            else:
                k += 1
    return [points[k] for k in kept]


def turn_sweep_hits(cspace: ConfigurationSpace, at: Point, heading_in: float,
                    heading_out: float, reach_m: float, *,
                    ignore_within: tuple[Point, float] | None = None) -> int:
    """How many samples of the area the cane sweeps in a turn in place at ``at`` — held
    ahead, from ``heading_in`` to ``heading_out`` the short way round, from the hand out to
    its tip (``reach_m`` on from the hand) — lie on occupied cells: what the cane will touch
    turning there."""
    return sweep_hits(cspace, at, heading_in,
                      math.remainder(heading_out - heading_in, 2 * math.pi), reach_m,
                      ignore_within=ignore_within)


def sweep_hits(cspace: ConfigurationSpace, at: Point, heading: float, turn: float,
               reach_m: float, *, ignore_within: tuple[Point, float] | None = None) -> int:
    """How many samples of the area the held cane sweeps turning in place at ``at`` from
    ``heading`` through ``turn`` (rad, left positive; past half a turn it is the long way
    round) lie on occupied cells (those within ``ignore_within``, a centre and a radius,
    left out: the seat walked to)."""
    return int(np.count_nonzero(_sweep_rays(cspace, at, heading, turn, reach_m,
                                            ignore_within)))


def sweep_touches(cspace: ConfigurationSpace, at: Point, heading: float, turn: float,
                  reach_m: float, same_contact_deg: float = 0.0) -> int:
    """How many times the held cane, turning in place at ``at`` from ``heading`` through
    ``turn`` (rad, left positive), comes onto something mapped: each thing (an occupied
    component, ``ConfigurationSpace.occupied_things``) the sweep's rays come onto is one
    touch, and again each time it comes back onto it more than ``same_contact_deg`` of the
    turn after leaving it (within that, the contact still going on: a wall's corner slid
    along). What the cane already rests on at the start is no new touch until it has come
    free of it so."""
    things = things_swept(cspace, at, heading, turn, reach_m)
    if not things:
        return 0
    step_deg = abs(math.degrees(turn)) / max(len(things) - 1, 1)
    last_on: dict[int, int] = dict.fromkeys(things[0], 0)   # thing → the last ray on it
    touches = 0
    for ray, on in enumerate(things[1:], start=1):
        for thing in on:
            previous = last_on.get(thing)
            if previous is None or (ray - previous - 1) * step_deg > same_contact_deg:
                touches += 1
            last_on[thing] = ray
    return touches


def things_swept(cspace: ConfigurationSpace, at: Point, heading: float, turn: float,
                 reach_m: float) -> list[set[int]]:
    """Per ray of a turn's sweep (as for ``sweep_hits``), the things it lies on
    (``ConfigurationSpace.occupied_things``)."""
    angles = _sweep_angles(heading, turn)
    points = _ray_points(cspace, np.asarray(at, dtype=np.float64), angles, reach_m)
    rows, cols = cspace.grid.cells(points.reshape(-1, 2))
    height, width = cspace.grid.shape
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    labels = np.zeros(len(rows), dtype=np.int32)
    labels[inside] = cspace.occupied_things[rows[inside], cols[inside]]
    return [set(row[row > 0].tolist()) for row in labels.reshape(points.shape[:2])]


def _sweep_angles(heading: float, turn: float) -> NDArray[np.float64]:
    """The headings of a turn's sweep: every 5° from ``heading`` through ``turn``."""
    steps = max(2, int(abs(math.degrees(turn)) / _SWEEP_STEP_DEG) + 1)
    return heading + np.linspace(0.0, turn, steps)


def roomier_turn_side(cspace: ConfigurationSpace, at: Point, heading: float, error: float,
                      reach_m: float, max_extra_deg: float, same_contact_deg: float = 0.0
                      ) -> int | None:
    """The side (+1 left, −1 right) to turn in place at ``at`` through a bearing ``error``
    (rad, left positive) the long way round, when the held cane would come onto fewer
    things that way than the short way (``sweep_touches``: a user set down facing a wall,
    a box beside the short way) and the long way turns at most ``max_extra_deg`` more;
    None when the short way is as clear, or the long way too far."""
    error = math.remainder(error, 2 * math.pi)
    if error == 0.0 or math.degrees(2 * math.pi - 2 * abs(error)) > max_extra_deg:
        return None
    short = sweep_touches(cspace, at, heading, error, reach_m, same_contact_deg)
    if short == 0:
        return None
    side = -1 if error > 0 else 1
    longer = sweep_touches(cspace, at, heading, error + side * 2 * math.pi, reach_m,
                           same_contact_deg)
    return side if longer < short else None


def _sweep_rays(cspace: ConfigurationSpace, at: Point, heading: float, turn: float,
                reach_m: float, ignore_within: tuple[Point, float] | None = None
                ) -> NDArray[np.bool_]:
    """Per ray of a turn's sweep (every 5° from ``heading`` through ``turn``) and per cell
    out along it (from the hand to the cane's tip): whether it lies on an occupied cell."""
    return _occupied_on_rays(cspace, np.asarray(at, dtype=np.float64),
                             _sweep_angles(heading, turn), reach_m, ignore_within)


def walk_end_hits(cspace: ConfigurationSpace, at: Point, heading: float, reach_m: float,
                  half_angle_deg: float, *,
                  ignore_within: tuple[Point, float] | None = None) -> int:
    """How many samples of the area the walking cane sweeps past a turn at ``at`` lie on
    occupied cells: walking in at ``heading``, the cane swept ``half_angle_deg`` to each side
    reaches ``reach_m`` on from the hand ahead of the body, so before the body stands on the
    turn the tip has been that far past it. A turn short of a wall ahead touches the wall."""
    steps = int(2 * half_angle_deg / _SWEEP_STEP_DEG) + 1 if half_angle_deg > 0 else 1
    spread = math.radians(half_angle_deg)
    return _occupied_in_fan(cspace, np.asarray(at, dtype=np.float64),
                            heading + np.linspace(-spread, spread, steps), reach_m,
                            ignore_within)


def _occupied_in_fan(cspace: ConfigurationSpace, at: Point, angles: NDArray[np.float64],
                     reach_m: float, ignore_within: tuple[Point, float] | None = None) -> int:
    """Occupied samples on the rays at ``angles`` from ``at``, from the hand out to the
    cane's tip (``reach_m`` on from the hand), a cell apart."""
    return int(np.count_nonzero(_occupied_on_rays(cspace, at, angles, reach_m,
                                                  ignore_within)))


def _occupied_on_rays(cspace: ConfigurationSpace, at: Point, angles: NDArray[np.float64],
                      reach_m: float, ignore_within: tuple[Point, float] | None = None
                      ) -> NDArray[np.bool_]:
    """Per ray at ``angles`` from ``at`` and per sample out along it (from the hand to the
    cane's tip, ``reach_m`` on from the hand, a cell apart): whether it is occupied."""
    points = _ray_points(cspace, at, angles, reach_m)
    flat = points.reshape(-1, 2)
    occupied = cspace.grid.state_at(flat) == CellState.OCCUPIED
    if ignore_within is not None:
        centre, radius = ignore_within
        occupied &= np.hypot(*(flat - np.asarray(centre, dtype=np.float64)[:2]).T) > radius
    return occupied.reshape(points.shape[:2])


def _ray_points(cspace: ConfigurationSpace, at: Point, angles: NDArray[np.float64],
                reach_m: float) -> NDArray[np.float64]:
    """Samples (rays × samples × 2) on the rays at ``angles`` from ``at``, from the hand to
    the cane's tip (``reach_m`` on from the hand), a cell apart."""
    radii = np.arange(_SWEEP_FROM_M, _SWEEP_FROM_M + reach_m + 1e-9, cspace.grid.resolution)
    return np.asarray(at[None, None, :] + radii[None, :, None]
                      * np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, None, :],
                      dtype=np.float64)


def turn_touches(cspace: ConfigurationSpace, before: Point, at: Point, after: Point,
                 reach_m: float, walk_half_angle_deg: float, *,
                 ignore_within: tuple[Point, float] | None = None) -> int:
    """What the cane touches at a turn from ``before`` → ``at`` onto ``at`` → ``after``:
    the turn's sweep, and the walking cane's reach past it on the way in (occupied samples;
    those within ``ignore_within``, a centre and a radius, left out)."""
    heading_in = math.atan2(float(at[1] - before[1]), float(at[0] - before[0]))
    heading_out = math.atan2(float(after[1] - at[1]), float(after[0] - at[0]))
    touched = turn_sweep_hits(cspace, at, heading_in, heading_out, reach_m,
                              ignore_within=ignore_within)
    if walk_half_angle_deg > 0:
        touched += walk_end_hits(cspace, at, heading_in, reach_m, walk_half_angle_deg,
                                 ignore_within=ignore_within)
    return touched


def place_turns(waypoints: list[Point], raw: list[Point], cspace: ConfigurationSpace,
                comfortable_m: float, reach_m: float, slide_m: float,
                walk_half_angle_deg: float = 0.0) -> list[Point]:
    """Move each turn (an inner waypoint, where the user turns in place and the held cane
    sweeps round) along the path it was pruned from, by up to ``slide_m``, to where the cane
    touches least — the sweep of the turn, and (``walk_half_angle_deg`` > 0) the walking
    cane's reach past the turn on the way in (``walk_end_hits``) — keeping both its segments
    free and as clear as they were (capped at ``comfortable_m``). The first and the last
    points stay."""
    if len(waypoints) <= 2 or slide_m <= 0:
        return [np.asarray(p, dtype=np.float64) for p in waypoints]
    test = keeps_clearance(cspace, comfortable_m)
    dense = np.vstack([segment_samples(np.asarray(a), np.asarray(b), cspace.grid.resolution)
                       for a, b in itertools.pairwise(raw)])
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    placed = [np.asarray(p, dtype=np.float64) for p in waypoints]
    for k in range(1, len(placed) - 1):
        before, here, after = placed[k - 1], placed[k], placed[k + 1]
        floor_before, floor_after = (
            float(clearance_at(cspace, segment_samples(a, b, cspace.segment_step)).min())
            for a, b in ((before, here), (here, after)))
        best = (turn_touches(cspace, before, here, after, reach_m, walk_half_angle_deg),
                0.0, here)
        if best[0] == 0:
            continue
        nearest = int(np.argmin(np.linalg.norm(dense - here, axis=1)))
        window = np.flatnonzero(np.abs(along - along[nearest]) <= slide_m)
        for index in window:
            candidate = dense[index]
            shift = float(np.linalg.norm(candidate - here))
            if np.allclose(candidate, before) or np.allclose(candidate, after):
                continue
            hits = turn_touches(cspace, before, candidate, after, reach_m,
                                 walk_half_angle_deg)
            if (hits, shift) >= best[:2]:
                continue
            if test(before, candidate, floor_before) and test(candidate, after, floor_after):
                best = (hits, shift, candidate)
        placed[k] = np.asarray(best[2], dtype=np.float64)
    return placed
