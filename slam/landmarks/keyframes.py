"""The keyframe chain: which frames become keyframes, the noise of the odometry between them,
a gyro's heading between them, and the variance accumulated along the chain.

The cumulative variance makes the uncertainty between any two keyframes a difference: the
association gates a landmark seen lately through the chain since it was seen, and the loop
closure bounds a relocalisation by the drift the chain may have had since the old view.
"""

from __future__ import annotations

import math
from typing import Any

import gtsam
import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import between_pose2, compose_pose2
from slam.landmarks.config import OdometryNoise, SlamConfig
from slam.landmarks.graph import LandmarkGraph
from slam.landmarks.planar import PlanarFrame, Pose2

# The drift bound's lever (how far the path reached from the current pose) is taken over
# every this many keyframes of the excursion: the path is smooth at that spacing.
LEVER_SAMPLE_KEYFRAMES = 5


def odometry_sigmas(delta: Pose2, dt: float, noise: OdometryNoise) -> tuple[float, float, float]:
    """σ of an odometry increment (x, y, yaw) from what it travelled and how long it took."""
    distance = math.hypot(delta[0], delta[1])
    sigma_xy = max(noise.translation_floor_sigma_m, noise.translation_sigma_per_m * distance)
    sigma_yaw = max(noise.yaw_floor_sigma_rad,
                    noise.yaw_sigma_per_rad * abs(delta[2]) + noise.yaw_sigma_rad_per_s * dt)
    return sigma_xy, sigma_xy, sigma_yaw


def needs_keyframe(last: Pose2, pose: Pose2, elapsed_s: float, distance_m: float,
                   angle_rad: float, interval_s: float) -> bool:
    """The keyframe policy: moved, turned or waited enough since the last keyframe."""
    step = between_pose2(last, pose)
    return (math.hypot(step[0], step[1]) >= distance_m or abs(step[2]) >= angle_rad
            or elapsed_s >= interval_s)


class KeyframeChain:
    """Adds keyframe poses (and gyro heading factors) to the graph as the odometry moves."""

    def __init__(self, config: SlamConfig, graph: LandmarkGraph) -> None:
        self.config = config
        self.graph = graph
        self.times: list[float] = []
        self.odometry: Pose2 = (0.0, 0.0, 0.0)   # the last keyframe's odometry pose
        self.t = 0.0
        # Cumulative odometry variance along the chain (x-y per axis, yaw).
        self._xy: list[float] = [0.0]
        self._yaw: list[float] = [0.0]
        # Each keyframe's odometry position: the drift bound's lever (a path's reach is the
        # same in the odometry's frame, and reading it costs no iSAM2 estimates).
        self._positions: list[tuple[float, float]] = []
        self._previous_odometry: Pose2 = (0.0, 0.0, 0.0)
        self._given_covariance: NDArray[np.float64] | None = None  # since the keyframe
        # The gyro's heading change and variance since the last keyframe.
        self._gyro_yaw, self._gyro_var, self._gyro_frames = 0.0, 0.0, 0

    def accumulate(self, frame: PlanarFrame) -> None:
        """Take in a frame's given increment covariance and gyro heading."""
        self._accumulate_covariance(frame)
        if frame.gyro_yaw is not None and self.graph.keyframes > 0:
            self._gyro_yaw += frame.gyro_yaw
            self._gyro_var += frame.gyro_yaw_sigma_rad ** 2
            self._gyro_frames += 1

    def _accumulate_covariance(self, frame: PlanarFrame) -> None:
        """Carry a given increment covariance to the keyframe's frame (first order)."""
        if frame.increment_covariance is None or self.graph.keyframes == 0:
            self._previous_odometry = frame.odometry
            return
        increment = between_pose2(self._previous_odometry, frame.odometry)
        if self._given_covariance is None:
            self._given_covariance = np.zeros((3, 3))
        # δ_kf→now = δ_kf→prev ∘ inc: the older part's error is seen through inc⁻¹'s adjoint.
        adjoint = gtsam.Pose2(*increment).inverse().AdjointMap()
        self._given_covariance = (adjoint @ self._given_covariance @ adjoint.T
                                  + frame.increment_covariance)
        self._previous_odometry = frame.odometry

    def delta_covariance(self, delta: Pose2, t: float) -> NDArray[np.float64]:
        """The covariance of the odometry from the last keyframe to a frame at ``t``."""
        if self._given_covariance is not None:
            return self._given_covariance
        return np.diag(np.square(odometry_sigmas(delta, t - self.t, self.config.odometry)))

    def advance(self, frame: PlanarFrame) -> bool:
        """Make the frame a keyframe if the policy says so (the first frame always); True
        when it did. No iSAM2 update here: the pose waits for this frame's measurements (one
        update per frame), and its estimate meanwhile is the guess."""
        policy = self.config.keyframes
        if self.graph.keyframes == 0:
            self.graph.add_first_pose(frame.odometry)
        elif needs_keyframe(self.odometry, frame.odometry, frame.t - self.t,
                            policy.distance_m, policy.angle_rad, policy.interval_s):
            delta = between_pose2(self.odometry, frame.odometry)
            guess = compose_pose2(self.graph.pose(self.graph.keyframes - 1), delta)
            step_cov = self.delta_covariance(delta, frame.t)
            self.graph.add_pose(delta, step_cov, guess)
            self._xy.append(self._xy[-1] + 0.5 * float(step_cov[0, 0] + step_cov[1, 1]))
            self._yaw.append(self._yaw[-1] + float(step_cov[2, 2]))
            if self._given_covariance is not None:
                self._given_covariance = np.zeros((3, 3))
            if self._gyro_frames:
                keyframe = self.graph.keyframes - 1
                self.graph.add_heading_constraint(
                    keyframe - 1, keyframe, self._gyro_yaw,
                    max(math.sqrt(self._gyro_var), self.config.odometry.yaw_floor_sigma_rad))
                self._gyro_yaw, self._gyro_var, self._gyro_frames = 0.0, 0.0, 0
        else:
            return False
        self.odometry = frame.odometry
        self.t = frame.t
        self.times.append(frame.t)
        self._positions.append((frame.odometry[0], frame.odometry[1]))
        return True

    def relative(self, since: int, keyframe: int) -> NDArray[np.float64]:
        """The odometry chain's covariance (x, y, yaw) between two keyframes."""
        return np.diag([self._xy[keyframe] - self._xy[since]] * 2
                       + [self._yaw[keyframe] - self._yaw[since]])

    def drift(self, since: int, keyframe: int) -> tuple[float, float]:
        """Variance of the position shift (m²) and heading (rad²) the odometry chain may
        have drifted between two keyframes; the heading acts through the path's reach, and a
        heading-rate bias adds an error that grows linearly with time."""
        path = np.asarray(self._positions[since:keyframe + 1:LEVER_SAMPLE_KEYFRAMES])
        lever = float(np.max(np.hypot(*(path - np.asarray(self._positions[keyframe])).T)))
        shift, drift_yaw = self._drift_from(keyframe, self.times[since], self._xy[since],
                                            self._yaw[since], lever)
        return float(shift), float(drift_yaw)

    def drift_to(self, keyframe: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`drift` from every keyframe up to ``keyframe`` at once (index ``i``: from
        keyframe ``i``), the lever from every keyframe's odometry position between."""
        end = keyframe + 1
        positions = np.asarray(self._positions[:end], dtype=np.float64)
        reach = np.hypot(*(positions - positions[-1]).T)
        lever = np.maximum.accumulate(reach[::-1])[::-1]   # the farthest from i on
        shift, drift_yaw = self._drift_from(keyframe, np.asarray(self.times[:end]),
                                            np.asarray(self._xy[:end]),
                                            np.asarray(self._yaw[:end]), lever)
        return np.asarray(shift, dtype=np.float64), np.asarray(drift_yaw, dtype=np.float64)

    def _drift_from(self, keyframe: int, since_t: Any, since_xy: Any, since_yaw: Any,
                    lever: Any) -> tuple[Any, Any]:
        """The drift bound to ``keyframe`` from the chain's state at the start (time,
        cumulative variances; scalars, or arrays for many starts at once) and the path's
        lever: the chain's own variance, a heading-rate bias's linear growth, and the
        heading's error acting through the lever."""
        elapsed = self.times[keyframe] - since_t
        drift_yaw = self._yaw[keyframe] - since_yaw \
            + (self.config.odometry.yaw_bias_sigma_rad_per_s * elapsed) ** 2
        return self._xy[keyframe] - since_xy + lever**2 * drift_yaw, drift_yaw
