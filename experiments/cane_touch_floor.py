"""How few obstacles the simulated user's cane could touch at best, in the pilot's rooms: the
share of start poses from which *no* walk reaches the seat without the cane coming onto
something else first (issue 20's "obstacles touched per scenario ≤ 0.5").

    .venv/bin/python -m experiments.cane_touch_floor [--starts 100] [--sweep-deg 15]

The walker here is ideal — it walks exactly where it is told, never veers, turns exactly on
the mark — and the planner knows the venue exactly; the body and the cane are the simulated
user's (``sim.user``: a body of ``UserConfig.body_radius_m``; a line from the hand,
``CaneGeometry``: 0.3 m ahead and 0.12 m right, to the tip 1.1 m on, swept ±``sweep`` while
walking and held straight ahead while standing and turning in place, the hand going round
with the body). Every way the user could go is searched at once: a state is a grid cell (the
venue rasterised, 5 cm), one of sixteen headings and walking or standing; the user walks one
lattice move (along, diagonal or a knight's move) or turns one heading step in place. A move
or a turn that brings the cane onto an occupied cell it was not on costs 1, all else
nothing, and the walk ends as soon as the cane touches the seat (the pilot's arrival:
``SimulatedUser`` stops there). Dijkstra from each start gives the fewest touches any walk
needs; a walk that touches something touches at least one obstacle.

An estimate of the floor, not a proof: the walking cane counts as sweeping its whole fan at
every cell (the simulated one is a single line at its sweep's phase, so it can pass beside
a thing the fan meets), only sixteen headings are walked and the start's heading is rounded
to the nearest, all of which count touches a real walk might avoid; while the cane rests on
something, coming onto a second thing is not counted, which counts fewer. A real walker, who
veers and stops late, needs more room than this one.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from experiments.studies.config import PAPER_ROOMS
from navigation.cspace import ConfigurationSpace
from seatcane_common.cane import CaneGeometry
from seatcane_common.grid import CellState
from sim.config import CaneMotionConfig, UserConfig
from sim.groundtruth import rasterize_venue
from sim.venues import Venue, load_venue

# The lattice's sixteen headings as moves (columns, rows): 0°, 26.6°, 45°, 63.4°, 90°, ...
MOVES: tuple[tuple[int, int], ...] = (
    (1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1),
    (-1, 0), (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1))
ANGLES = np.array([math.atan2(dr, dc) for dc, dr in MOVES])
HEADINGS = len(MOVES)
STANDING, WALKING = 0, 1
# The cane's line is drawn with samples this many cells apart and this many degrees apart.
_SAMPLE_CELLS = 0.5
_SAMPLE_DEG = 1.0


@dataclass(frozen=True)
class RoomFloor:
    room: str
    starts: int                   # start poses where the body fits (the others skipped)
    needing_a_touch: float        # the share of them from which every walk touches
    least_touches: NDArray[np.int64]   # per start, the fewest touches any walk needs


def cane_cells(heading: float, sweep_from: float, sweep_to: float, geometry: CaneGeometry,
               cell_m: float, *, turning: bool = False) -> set[tuple[int, int]]:
    """The (row, column) offsets, in cells from the body's, that the cane's line covers: the
    body facing ``heading`` and the cane swept about the hand from ``sweep_from`` to
    ``sweep_to`` (rad, relative to the heading); ``turning``: the body itself turning in
    place through those angles, the cane held straight ahead (the hand goes round with it)."""
    steps = max(1, math.ceil(abs(math.degrees(sweep_to - sweep_from)) / _SAMPLE_DEG))
    offsets = np.linspace(sweep_from, sweep_to, steps + 1)
    bodies = heading + offsets if turning else np.full_like(offsets, heading)
    angles = heading + offsets
    hand_x = np.cos(bodies) * geometry.mount_forward_m - np.sin(bodies) * geometry.mount_left_m
    hand_y = np.sin(bodies) * geometry.mount_forward_m + np.cos(bodies) * geometry.mount_left_m
    radii = np.arange(0.0, geometry.tip_reach_m + 1e-9, _SAMPLE_CELLS * cell_m)
    xs = (hand_x[:, None] + np.outer(np.cos(angles), radii)) / cell_m
    ys = (hand_y[:, None] + np.outer(np.sin(angles), radii)) / cell_m
    return set(zip(np.rint(ys).astype(int).ravel().tolist(),
                   np.rint(xs).astype(int).ravel().tolist(), strict=True))


def covers(mask: NDArray[np.bool_], stencils: list[set[tuple[int, int]]]) -> NDArray[np.bool_]:
    """Per stencil and per cell: whether the stencil placed there covers a cell of ``mask``
    (a correlation, by FFT)."""
    radius = max(max(abs(r), abs(c)) for stencil in stencils for r, c in stencil)
    h, w = mask.shape
    shape = (h + 2 * radius, w + 2 * radius)
    spectrum = np.fft.rfft2(mask.astype(np.float64), shape)
    out = np.empty((len(stencils), h, w), dtype=bool)
    for index, stencil in enumerate(stencils):
        kernel = np.zeros(shape)
        for r, c in stencil:
            kernel[(-r) % shape[0], (-c) % shape[1]] = 1.0
        out[index] = np.fft.irfft2(spectrum * np.fft.rfft2(kernel), shape)[:h, :w] > 0.5
    return out


def room_floor(venue: Venue, starts: int, sweep_deg: float, seed: int = 0,
               geometry: CaneGeometry | None = None) -> RoomFloor:
    """The floor for one venue, its expected seat the goal, over ``starts`` start poses drawn
    from its start area."""
    geometry = geometry or CaneGeometry()
    grid = rasterize_venue(venue)
    cspace = ConfigurationSpace(grid, UserConfig().body_radius_m)
    cell_m = grid.resolution
    height, width = grid.shape
    rows_all, cols_all = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    centres = grid.centers(rows_all, cols_all)
    seat = venue.object(venue.expected_preferred[0])
    seat_mask = shapely.intersects(seat.footprint().buffer(cell_m / 2),
                                   shapely.points(centres.reshape(-1, 2))).reshape(grid.shape)
    occupied = (grid.states == CellState.OCCUPIED) & ~seat_mask
    sweep = math.radians(sweep_deg)
    fan = [cane_cells(a, -sweep, sweep, geometry, cell_m) for a in ANGLES]
    held = [cane_cells(a, 0.0, 0.0, geometry, cell_m) for a in ANGLES]
    # A one-step turn sweeps the held cane from one heading to the next.
    turn = [cane_cells(a, 0.0, math.remainder(b - a, 2 * math.pi), geometry, cell_m,
                       turning=True) for a, b in zip(ANGLES, np.roll(ANGLES, -1), strict=True)]
    fan_on, held_on, turn_on = covers(occupied, fan), covers(occupied, held), \
        covers(occupied, turn)
    fan_seat, held_seat = covers(seat_mask, fan), covers(seat_mask, held)

    free = cspace.free_mask
    cells = height * width
    index = np.arange(cells).reshape(height, width)

    def node(mode: int, heading: int) -> int:
        return (mode * HEADINGS + heading) * cells

    sources, targets, weights = [], [], []
    rows, cols = np.nonzero(free)
    for k, (dc, dr) in enumerate(MOVES):
        r2, c2 = rows + dr, cols + dc
        ok = (r2 >= 0) & (r2 < height) & (c2 >= 0) & (c2 < width)
        ok[ok] = free[r2[ok], c2[ok]]
        a_r, a_c, b_r, b_c = rows[ok], cols[ok], r2[ok], c2[ok]
        a_xy, b_xy = centres[a_r, a_c], centres[b_r, b_c]
        between = np.ones(len(a_r), dtype=bool)
        for t in np.linspace(0.0, 1.0, 6)[1:-1]:
            between &= cspace.free_at(a_xy + t * (b_xy - a_xy))
        a_r, a_c, b_r, b_c = a_r[between], a_c[between], b_r[between], b_c[between]
        # Walking on: a touch where the fan comes onto something it was not on; setting off
        # from standing, where the fan reaches what the held cane did not.
        for mode, before in ((WALKING, fan_on[k]), (STANDING, held_on[k])):
            sources.append(node(mode, k) + index[a_r, a_c])
            targets.append(node(WALKING, k) + index[b_r, b_c])
            weights.append((fan_on[k, b_r, b_c] & ~before[a_r, a_c]).astype(np.float64))
        sources.append(node(WALKING, k) + index[rows, cols])     # stopping
        targets.append(node(STANDING, k) + index[rows, cols])
        weights.append(np.zeros(len(rows)))
    for k in range(HEADINGS):
        k2 = (k + 1) % HEADINGS
        for a, b in ((k, k2), (k2, k)):
            sources.append(node(STANDING, a) + index[rows, cols])
            targets.append(node(STANDING, b) + index[rows, cols])
            weights.append((turn_on[k, rows, cols] & ~held_on[a, rows, cols]).astype(np.float64))
    nodes = 2 * HEADINGS * cells
    # A small cost per step keeps Dijkstra's ties finite; touches are whole numbers above it.
    weight = np.concatenate(weights) + 1e-6
    graph = coo_matrix((weight, (np.concatenate(sources), np.concatenate(targets))),
                       shape=(nodes, nodes)).tocsr()
    arrived = np.zeros(nodes, dtype=bool)
    for k in range(HEADINGS):
        arrived[node(WALKING, k):node(WALKING, k) + cells] = (fan_seat[k] & free).ravel()
        arrived[node(STANDING, k):node(STANDING, k) + cells] = (held_seat[k] & free).ravel()

    rng = np.random.default_rng(seed)
    least = []
    for _ in range(starts):
        x, y, yaw = venue.start.sample(rng)
        (row,), (col,) = grid.cells(np.array([[x, y]]))
        if not free[row, col]:
            continue   # too near a wall for the body: the planner would step away first
        k0 = int(np.argmin(np.abs(np.remainder(ANGLES - yaw + math.pi, 2 * math.pi)
                                  - math.pi)))
        costs = dijkstra(graph, indices=node(STANDING, k0) + int(index[row, col]))
        best = float(costs[arrived].min())
        if not math.isfinite(best):
            raise ValueError(f"{venue.name}: no walk from ({x:.2f}, {y:.2f}) reaches the seat "
                             f"{seat.id}")
        least.append(math.floor(best + 1e-3))
    counts = np.array(least, dtype=np.int64)
    return RoomFloor(venue.name, len(counts), float(np.mean(counts >= 1)) if len(counts)
                     else float("nan"), counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=100)
    parser.add_argument("--sweep-deg", type=float, default=CaneMotionConfig().sweep_amplitude_deg,
                        help="the walking cane's sweep to each side (the simulated user's: 15)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    floors = [room_floor(load_venue(room), args.starts, args.sweep_deg, args.seed)
              for room in PAPER_ROOMS]
    print(f"cane swept ±{args.sweep_deg:g}°, an ideal walker, the venue known exactly")
    print(f"{'room':8}{'starts':>8}{'need a touch':>14}{'least touches (mean)':>22}")
    for floor in floors:
        print(f"{floor.room:8}{floor.starts:>8}{floor.needing_a_touch:>14.2f}"
              f"{floor.least_touches.mean():>22.2f}")
    print(f"the floor (an estimate) under the mean obstacles touched per scenario: "
          f"{np.mean([f.needing_a_touch for f in floors]):.2f}")


if __name__ == "__main__":
    main()
