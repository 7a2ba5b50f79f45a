"""The goal of a walk: a free point from which the cane can touch the seat, on its open side.

The seat itself is an obstacle (it is in the grid). Candidates lie around it, as close as the
body's radius allows and no farther than the cane's reach from its edge; the front is preferred
when the seat's orientation is known (a chair is sat on from the front), else the side nearest
the user. Only candidates the user can reach (one connected free region) are offered.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from navigation.cspace import ConfigurationSpace
from seatcane_common.grid import CellState

Point = NDArray[np.float64]

# Candidate bearings around the seat, and the radial step between candidate distances.
_BEARINGS = 36
_RADIAL_STEP_M = 0.05
# Bearings within this of the seat's front count as "the front".
_FRONT_HALF_ANGLE = math.radians(60.0)


def approach_candidates(cspace: ConfigurationSpace, seat: Point, seat_radius: float,
                        user: Point, reach: float, seat_yaw: float | None = None,
                        clear_beyond_m: float | None = None) -> list[Point]:
    """Free approach points, best first, that the user can reach from where they stand.
    With ``clear_beyond_m``, a point counts only if nothing mapped occupied lies between it
    and the seat farther than that from the seat's centre (a cane reaches the seat, not
    through a partition; nearer, the cells are the seat's own)."""
    seat = np.asarray(seat, dtype=np.float64)[:2]
    user = np.asarray(user, dtype=np.float64)[:2]
    component = cspace.component_of(*user)
    distances = np.arange(seat_radius + _RADIAL_STEP_M, seat_radius + reach + 1e-9,
                          _RADIAL_STEP_M)
    found: list[tuple[float, Point]] = []
    for k in range(_BEARINGS):
        angle = -math.pi + 2 * math.pi * k / _BEARINGS
        direction = np.array([math.cos(angle), math.sin(angle)])
        for distance in distances:  # the nearest free point on this bearing
            point = seat + distance * direction
            if not cspace.is_free(*point):
                continue
            if component is not None:
                rows, cols = cspace.grid.cells(point[None, :])
                if not component[rows[0], cols[0]]:
                    break
            if clear_beyond_m is not None and not _reach_clear(cspace, seat, direction,
                                                                 clear_beyond_m, distance):
                break
            if seat_yaw is not None:
                off_front = abs(math.remainder(angle - seat_yaw, 2 * math.pi))
                # Front candidates first (by how square they face the seat), then the rest.
                rank = off_front if off_front <= _FRONT_HALF_ANGLE else 10.0 + off_front
            else:
                rank = float(np.linalg.norm(point - user))
            found.append((rank + 1e-3 * distance, point))
            break
    found.sort(key=lambda item: item[0])
    return [point for _, point in found]


def _reach_clear(cspace: ConfigurationSpace, seat: Point, direction: Point, from_m: float,
                 to_m: float) -> bool:
    """No occupied cell on the ray from the seat between ``from_m`` and ``to_m``."""
    step = cspace.grid.resolution / 2
    if to_m <= from_m:
        return True
    samples = seat + np.arange(from_m, to_m, step)[:, None] * direction
    return not bool(np.any(cspace.grid.state_at(samples) == CellState.OCCUPIED))
