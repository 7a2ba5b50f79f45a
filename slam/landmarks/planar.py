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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import rot_z
from slam.errors import SlamError

Pose2 = tuple[float, float, float]

# Observation ids encode (frame, detection) so that whoever fed the frames can join anything
# it knows of a detection (in simulation: the true object) without the backend holding it.
# A detector's list is far shorter (YOLOX keeps at most a few hundred boxes after NMS).
DETECTIONS_PER_FRAME = 100_000


def observation_id(frame_index: int, detection_index: int) -> int:
    """The id of a frame's ``detection_index``-th detection (its index in the detector's
    list, kept through projection as ``detection_id``)."""
    if not 0 <= detection_index < DETECTIONS_PER_FRAME:
        raise SlamError(f"a frame with {detection_index + 1} detections: more than the "
                        f"{DETECTIONS_PER_FRAME} an observation id can tell apart")
    return frame_index * DETECTIONS_PER_FRAME + detection_index


class CameraObservation(Protocol):
    """What levelling needs of a projected observation (``semantics.projection.Observation``)."""

    @property
    def cls(self) -> str: ...
    @property
    def role(self) -> str: ...
    @property
    def score(self) -> float: ...
    @property
    def position(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def detection_id(self) -> int: ...


@dataclass(frozen=True)
class PlanarObservation:
    """An object seen from a pose, in that pose's level frame (x forward, y left), metres."""

    cls: str
    xy: NDArray[np.float64]          # (2,)
    covariance: NDArray[np.float64]  # 2×2, m²
    role: str = "obstacle"
    score: float = 1.0
    # The caller's tag, carried to the measurement record: how evaluation joins ground truth
    # (``slam.eval.truth``) without the backend holding any.
    observation_id: int = -1


@dataclass(frozen=True)
class PlanarView:
    """What a frame's camera can see, on the floor plan: the horizontal half angle about its
    line of sight and the range the detections are placed out to."""

    half_angle_rad: float
    max_range_m: float

    def contains(self, camera: Pose2, points: NDArray[np.float64], margin_rad: float,
                 min_range_m: float) -> NDArray[np.bool_]:
        """Which floor points (N×2, the camera's frame of reference) lie well inside the
        view from ``camera`` (a floor pose): ``margin_rad`` in from its sides, between
        ``min_range_m`` and its range."""
        offsets = np.atleast_2d(points) - np.array(camera[:2])
        distance = np.hypot(offsets[:, 0], offsets[:, 1])
        bearing = np.abs(np.remainder(np.arctan2(offsets[:, 1], offsets[:, 0]) - camera[2]
                                      + math.pi, 2 * math.pi) - math.pi)
        return np.asarray((bearing <= self.half_angle_rad - margin_rad)
                          & (distance >= min_range_m) & (distance <= self.max_range_m))


def planar_view(width: int, fx: float, max_range_m: float) -> PlanarView:
    """The view of a pinhole camera ``width`` pixels wide with focal length ``fx`` (pixels),
    its detections placed out to ``max_range_m``."""
    return PlanarView(math.atan2(width / 2.0, fx), max_range_m)


@dataclass(frozen=True)
class PlanarFrame:
    """One frame's input: time, the odometry's floor pose (its own world frame) and what was
    seen, in this pose's level frame."""

    t: float
    odometry: Pose2
    observations: list[PlanarObservation]
    # The covariance of the odometry increment from the previous frame, when the source gives
    # one (a dataset); otherwise the backend's odometry noise model stands for it.
    increment_covariance: NDArray[np.float64] | None = None
    # The frame's levelled point cloud (``place_recognition.level_cloud``), made only if the
    # frame becomes a keyframe: for place recognition.
    cloud: Callable[[], NDArray[np.float32]] | None = None
    # A gyro's heading change since the previous frame (rad, about the world's vertical) and
    # its σ: fused in the graph as its own factor between keyframes, beside the odometry.
    gyro_yaw: float | None = None
    gyro_yaw_sigma_rad: float = 0.0
    # What the camera could see: a tentative landmark out of it is not missed by the
    # detector (``AssociationConfig.tentative_max_age_s``). None: not known.
    view: PlanarView | None = None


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


def planar_observations(observations: Sequence[CameraObservation],
                        T_world_camera: NDArray[np.float64], frame_index: int  # noqa: N803
                        ) -> list[PlanarObservation]:
    """Camera-frame observations levelled into the floor plane of the camera's pose, each
    tagged with its :func:`observation_id`."""
    planar = []
    for obs in observations:
        xy, cov = level(T_world_camera, obs.position, obs.covariance)
        planar.append(PlanarObservation(obs.cls, xy, cov, str(obs.role), obs.score,
                                        observation_id(frame_index, obs.detection_id)))
    return planar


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
