"""The camera's pose from its own frames: RGB-D odometry to a keyframe, levelled by gravity.

What a cane without a tracking camera has. Each frame is registered to the current keyframe
(not to the frame before: errors then add up per keyframe, not per frame), starting from the
constant-velocity guess; a new keyframe is taken once the camera has moved
``keyframe_translation_m`` or turned ``keyframe_rotation_deg`` from it. Where the odometry
does not converge the guess stands and the failure is counted. Decimated images keep a frame
within a camera's period on one core (``rgbd_odometry``).

Gravity fixes what odometry cannot: which way is up. The first pose is levelled by the up
direction in the camera (an accelerometer at rest, or the floor's normal) at the camera's
height; later readings pull the tilt back toward the measured up by ``gravity_gain`` each
frame (a complementary filter: the accelerometer is noisy from frame to frame and true on
average; odometry is the reverse), leaving the heading to the odometry.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike
from slam.errors import SlamError
from slam.odometry.config import TrackingConfig
from slam.odometry.rgbd_odometry import RgbdOdometry

log = logging.getLogger(__name__)


def level_pose(up_camera: NDArray[np.floating] | Sequence[float], height_m: float
               ) -> NDArray[np.float64]:
    """``T_world_camera`` of a camera that sees ``up_camera`` as up (optical frame: x right,
    y down, z forward; an accelerometer at rest reads the specific force, which points up):
    the world's z up, its x the optical axis on the floor, the camera ``height_m`` up."""
    up = np.array(up_camera, dtype=np.float64)
    norm = float(np.linalg.norm(up))
    if not math.isfinite(norm) or norm < 1e-6:
        raise SlamError(f"no up direction in {up.tolist()}")
    up /= norm
    forward = np.array([0.0, 0.0, 1.0]) - up[2] * up   # the optical axis on the floor
    if np.linalg.norm(forward) < 1e-3:
        raise SlamError("the camera points straight up or down: no heading to start from")
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    pose = np.eye(4)
    pose[:3, :3] = np.vstack([forward, left, up])   # rows: world axes in camera coordinates
    pose[2, 3] = height_m
    return pose


def tilt_corrected(pose: NDArray[np.float64], up_camera: NDArray[np.floating],
                   gain: float) -> NDArray[np.float64]:
    """``pose`` turned by ``gain`` of the angle between the up it implies and the measured
    ``up_camera`` (both in the camera), about the horizontal axis between them: the heading
    stays, the position stays."""
    measured = np.asarray(up_camera, dtype=np.float64)
    norm = float(np.linalg.norm(measured))
    if gain <= 0 or not math.isfinite(norm) or norm < 1e-6:
        return pose
    measured_world = pose[:3, :3] @ (measured / norm)   # where the measured up points now
    axis = np.cross(measured_world, [0.0, 0.0, 1.0])
    sin_angle = float(np.linalg.norm(axis))
    if sin_angle < 1e-9:
        return pose
    angle = gain * math.atan2(sin_angle, float(measured_world[2]))
    axis /= sin_angle
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    turn = np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew
    corrected = pose.copy()
    corrected[:3, :3] = turn @ pose[:3, :3]
    return corrected


def _rotation_deg(transform: NDArray[np.float64]) -> float:
    cosine = (float(np.trace(transform[:3, :3])) - 1.0) / 2.0
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))


class CameraTracker:
    """One :meth:`step` per frame: the camera's pose in the levelled world."""

    def __init__(self, intrinsics: PinholeLike, depth_units_per_m: float,
                 config: TrackingConfig | None = None) -> None:
        self.config = config or TrackingConfig()
        c = self.config
        self.odometry = RgbdOdometry(intrinsics, depth_scale=depth_units_per_m,
                                     depth_max_m=c.depth_max_m, decimation=c.decimation,
                                     iterations=c.iterations,
                                     depth_diff_max_m=c.depth_diff_max_m, method=c.method)
        self.pose: NDArray[np.float64] | None = None
        self.failures = 0       # frames the odometry did not converge on
        self.keyframes = 0
        self._keyframe: object | None = None
        self._keyframe_pose = np.eye(4)
        self._velocity = np.eye(4)     # the last frame-to-frame motion (camera frame)

    def start(self, pose: NDArray[np.float64]) -> None:
        """Set the first pose (a levelled one, :func:`level_pose`; or the truth's)."""
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise SlamError("the start pose must be a finite 4×4 transform")
        self.pose = np.array(pose, dtype=np.float64)

    def step(self, color: NDArray[np.uint8], depth_raw: NDArray[np.uint16],
             up_camera: NDArray[np.floating] | None = None) -> NDArray[np.float64]:
        """The pose of this frame (``start`` first). ``up_camera``: a gravity reading."""
        if self.pose is None:
            raise SlamError("the tracker needs a start pose before its first frame")
        current = self.odometry.frame(color, depth_raw)
        if self._keyframe is None:
            self._take_keyframe(current, self.pose)
            return self.pose.copy()
        previous = self.pose
        guess = np.linalg.inv(self._keyframe_pose) @ previous @ self._velocity
        relative = self.odometry.motion(self._keyframe, current, guess)
        if relative is None:
            self.failures += 1
            relative = guess
        pose = self._keyframe_pose @ relative
        if up_camera is not None:
            pose = tilt_corrected(pose, up_camera, self.config.gravity_gain)
            # The keyframe turns with it, so that the correction lasts past this frame.
            self._keyframe_pose = pose @ np.linalg.inv(relative)
        self._velocity = np.linalg.inv(previous) @ pose
        self.pose = pose
        if (np.linalg.norm(relative[:3, 3]) >= self.config.keyframe_translation_m
                or _rotation_deg(relative) >= self.config.keyframe_rotation_deg):
            self._take_keyframe(current, pose)
        return pose.copy()

    def _take_keyframe(self, frame: object, pose: NDArray[np.float64]) -> None:
        self._keyframe, self._keyframe_pose = frame, pose.copy()
        self.keyframes += 1
