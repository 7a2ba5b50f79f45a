"""The session's planning to a seat: and when there is no way, the report says why."""

from __future__ import annotations

import numpy as np

from seatcane.config import load_config
from seatcane.session.planning import SeatPlanner
from seatcane_common.grid import CellState, GridMap
from slam.landmarks.landmark_map import Landmark


def _room(boxed_in: bool) -> GridMap:
    """A 6 × 6 m room of free floor, walled; the chair at (4, 3), with a ring of obstacles
    round it 0.75–0.95 m out when ``boxed_in`` (a desk end, a partition, a neighbour)."""
    states = np.full((120, 120), CellState.FREE, dtype=np.int8)
    states[[0, -1], :] = CellState.OCCUPIED
    states[:, [0, -1]] = CellState.OCCUPIED
    rows, cols = np.mgrid[0:120, 0:120]
    centres = np.stack([(cols + 0.5) * 0.05, (rows + 0.5) * 0.05], axis=-1)
    distance = np.hypot(centres[..., 0] - 4.0, centres[..., 1] - 3.0)
    states[distance < 0.3] = CellState.OCCUPIED                   # the chair itself
    if boxed_in:
        states[(distance > 0.75) & (distance < 0.95)] = CellState.OCCUPIED
    return GridMap(states, 0.05, (0.0, 0.0))


def test_a_boxed_in_seat_gets_no_path_and_the_reason_is_kept() -> None:
    planner = SeatPlanner(load_config())
    chair = Landmark(id=7, role="seat", mean=np.array([4.0, 3.0]))
    chair.classes["chair"] = 5
    assert planner.path_to(_room(boxed_in=True), (1.0, 3.0, 0.0), chair) is None
    assert "no free spot near it" in planner.failures[7]
    # Once a way opens, the seat has a path and its old reason is gone.
    path = planner.path_to(_room(boxed_in=False), (1.0, 3.0, 0.0), chair)
    assert path is not None and path.plan.plan.found
    assert 7 not in planner.failures
