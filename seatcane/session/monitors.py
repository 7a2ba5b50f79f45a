"""Watching for what ends guidance: the tracking lost (the odometry jumps farther than anyone
walks or turns in a frame, or freezes while the user is being guided), and the goal taken
(a person mapped on it)."""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from semantics.roles import ClassRole
from slam.landmarks.landmark_map import Landmark

log = logging.getLogger(__name__)


class TrackingMonitor:
    def __init__(self, jump_m: float, jump_rad: float, frozen_s: float) -> None:
        self.jump_m = jump_m
        self.jump_rad = jump_rad
        self.frozen_s = frozen_s
        self._previous: NDArray[np.float64] | None = None
        self._still_since: float | None = None

    def lost(self, t: float, T_world_camera: NDArray[np.float64], guiding: bool  # noqa: N803
             ) -> bool:
        """Whether this frame's pose says the tracking is lost."""
        pose = np.asarray(T_world_camera, dtype=np.float64)
        previous, self._previous = self._previous, pose
        if previous is None:
            return False
        jump = float(np.linalg.norm(pose[:3, 3] - previous[:3, 3]))
        turn = math.acos(float(np.clip((np.trace(previous[:3, :3].T @ pose[:3, :3]) - 1) / 2,
                                       -1.0, 1.0)))
        if jump > self.jump_m or turn > self.jump_rad:
            log.warning("odometry jumped %.2f m / %.0f° in one frame", jump, math.degrees(turn))
            return True
        if guiding and np.array_equal(pose, previous):
            self._still_since = self._still_since if self._still_since is not None else t
            if t - self._still_since >= self.frozen_s:
                log.warning("odometry frozen for %.1f s", t - self._still_since)
                return True
        else:
            self._still_since = None
        return False


def goal_taken(landmarks: Iterable[Landmark], goal: tuple[float, float], radius_m: float,
               min_observations: int) -> bool:
    """A person is mapped (seen often enough) within ``radius_m`` of the goal seat."""
    centre = np.array(goal)
    return any(lm.role == ClassRole.HUMAN.value and lm.observations >= min_observations
               and float(np.linalg.norm(lm.mean - centre)) <= radius_m for lm in landmarks)
