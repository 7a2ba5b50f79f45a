"""What the runners measure against the simulator's truth, shared by them."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sim.venues import Venue
from slam.landmarks.planar import Pose2


def venue_truth(venue: Venue, T_world_venue: NDArray[np.float64]  # noqa: N803
                ) -> tuple[dict[str, NDArray[np.float64]], list[str]]:
    """Every object's true position in the run's world frame, and the seats' ids."""
    truth_xy = {obj.id: (T_world_venue @ np.array([obj.x, obj.y, 0.0, 1.0]))[:2]
                for obj in venue.objects}
    return truth_xy, [obj.id for obj in venue.objects if obj.is_seat]


def at_times(poses: list[tuple[float, Pose2]], times: list[float]) -> list[tuple[float, Pose2]]:
    """The poses logged at exactly these times (keyframes are frames, so every one is there:
    a missing one is a bug, never skipped)."""
    lookup = dict(poses)
    return [(t, lookup[t]) for t in times]
