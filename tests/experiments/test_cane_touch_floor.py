"""The floor under the obstacles a cane touches (experiments.cane_touch_floor): zero where a
clear way exists, one where every way sweeps the cane onto something."""

from __future__ import annotations

import math

import numpy as np

from experiments.cane_touch_floor import cane_cells, covers, room_floor
from seatcane_common.cane import CaneGeometry
from sim.venues import parse_venue

# The seat straight ahead across an empty room: walked to, the cane touches only the seat.
OPEN = """
name: open
walls: [[0, 0], [6, 0], [6, 4], [0, 4]]
objects:
  - {id: c1, class: chair, pose: [4.5, 2.0, 3.1416]}
start: {pose: [1.5, 2.0, 0.0], yaw_jitter: 3.1416, size: [0.5, 0.5]}
expected: {preferred: c1}
"""
# Facing the closed end of a corridor 1 m wide, the seat behind: no way back but turning in
# place, and the held cane (1.4 m out) meets a side wall before 30° of the turn.
DEAD_END = """
name: dead_end
walls: [[0, 0], [6, 0], [6, 4], [0, 4]]
objects:
  - {id: side_a, class: wall, pose: [4.5, 1.4, 0], size: [3.0, 0.2, 2.5]}
  - {id: side_b, class: wall, pose: [4.5, 2.6, 0], size: [3.0, 0.2, 2.5]}
  - {id: c1, class: chair, pose: [1.0, 2.0, 0.0]}
start: {pose: [4.2, 2.0, 0.0], yaw_jitter: 0.0, size: [0.05, 0.05]}
expected: {preferred: c1}
"""


def test_in_an_open_room_no_start_needs_a_touch() -> None:
    floor = room_floor(parse_venue(OPEN), starts=6, sweep_deg=15.0, seed=1)
    assert floor.starts == 6
    assert floor.needing_a_touch == 0.0


def test_turning_round_in_a_narrow_dead_end_needs_one_touch() -> None:
    floor = room_floor(parse_venue(DEAD_END), starts=2, sweep_deg=15.0)
    assert floor.starts == 2
    assert floor.needing_a_touch == 1.0
    assert set(floor.least_touches.tolist()) == {1}


def test_the_turning_cane_goes_round_with_the_hand() -> None:
    """Turning a quarter turn left in place, the hand (0.3 m ahead, 0.12 m right) goes round
    with the body: the tip ends 1.4 m to the left of the body's centre, 0.12 m ahead of it.
    The cane swept about a hand held still reaches no further left than 0.98 m."""
    cell = 0.05
    tip = (round(1.4 / cell), round(0.12 / cell))
    assert tip in cane_cells(0.0, 0.0, math.pi / 2, CaneGeometry(), cell, turning=True)
    assert tip not in cane_cells(0.0, 0.0, math.pi / 2, CaneGeometry(), cell)


def test_a_stencil_covers_what_lies_at_its_offset_from_the_cell() -> None:
    """A stencil reaching 3 cells along +x (columns) and 2 along +y (rows) meets an occupied
    cell from the cell 3 columns before it and 2 rows below it, not from the mirrored one."""
    mask = np.zeros((20, 20), dtype=bool)
    mask[10, 10] = True
    out = covers(mask, [{(0, 3)}, {(2, 0)}])
    assert out[0, 10, 7] and not out[0, 10, 13]
    assert out[1, 8, 10] and not out[1, 12, 10]
    assert out[0].sum() == 1 and out[1].sum() == 1
