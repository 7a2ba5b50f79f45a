"""What the runners measure against the simulator's truth, shared by them."""

from __future__ import annotations

from slam.landmarks.planar import Pose2


def at_times(poses: list[tuple[float, Pose2]], times: list[float]) -> list[tuple[float, Pose2]]:
    """The poses logged at exactly these times (keyframes are frames, so every one is there:
    a missing one is a bug, never skipped)."""
    lookup = dict(poses)
    return [(t, lookup[t]) for t in times]
