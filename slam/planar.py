"""From camera-frame observations to the floor plane.

The graph's poses are planar (x, y, yaw of the camera's line of sight on the floor) and its
landmarks are floor points: a cane user's map is a floor plan, and the camera's tilt — held to
gravity by the tracking camera's IMU, never drifting — is applied here, once, to level each
observation, so no tilt can leak into the floor-plane estimate (a 6-DoF graph would have to
keep roll, pitch and height pinned with priors to the same effect, and pay 3 more unknowns per
keyframe).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import rot_z

Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class PlanarObservation:
    """An object seen from a pose, in that pose's level frame (x forward, y left), metres."""

    cls: str
    xy: NDArray[np.float64]          # (2,)
    covariance: NDArray[np.float64]  # 2×2, m²
    role: str = "obstacle"
    score: float = 1.0
    true_object_id: str | None = None  # simulation only, for scoring the association
    observation_id: int = -1           # the caller's tag, carried to the measurement record


def planar_pose(T_world_camera: NDArray[np.float64]) -> Pose2:  # noqa: N803
    """The camera's floor pose: its position and the heading of its optical axis (z)."""
    forward = T_world_camera[:3, 2]
    return (float(T_world_camera[0, 3]), float(T_world_camera[1, 3]),
            math.atan2(float(forward[1]), float(forward[0])))


def level(T_world_camera: NDArray[np.float64], position: NDArray[np.float64],  # noqa: N803
          covariance: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A camera-frame point and covariance in the level frame of ``planar_pose`` (2-D)."""
    rotation = levelling_rotation(T_world_camera, planar_pose(T_world_camera)[2])
    xy = (rotation @ position)[:2]
    cov = (rotation @ covariance @ rotation.T)[:2, :2]
    return xy, 0.5 * (cov + cov.T)


def levelling_rotation(T_world_camera: NDArray[np.float64], yaw: float  # noqa: N803
                       ) -> NDArray[np.float64]:
    """Camera frame → the level frame of a floor pose with heading ``yaw`` (z up)."""
    return rot_z(-yaw) @ np.asarray(T_world_camera[:3, :3], dtype=float)


def transform_point(pose: Pose2, xy: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * xy[0] - s * xy[1], pose[1] + s * xy[0] + c * xy[1]])


def rotation(yaw: float) -> NDArray[np.float64]:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def point_jacobian_wrt_pose(pose: Pose2, xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """d(pose ⊕ xy)/d(pose) with pose perturbed in its own frame (GTSAM's Pose2 retraction):
    2×3, columns (x, y, yaw)."""
    r = rotation(pose[2])
    return np.column_stack([r, r @ np.array([-xy[1], xy[0]])])


def bearing_range(xy: NDArray[np.float64], covariance: NDArray[np.float64]
                  ) -> tuple[float, float, NDArray[np.float64]]:
    """A level-frame point as bearing and range, with the covariance carried over."""
    x, y = float(xy[0]), float(xy[1])
    r2 = x * x + y * y
    r = math.sqrt(r2)
    jacobian = np.array([[-y / r2, x / r2], [x / r, y / r]])
    return math.atan2(y, x), r, jacobian @ covariance @ jacobian.T
