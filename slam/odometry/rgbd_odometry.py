"""RGB-D odometry between two frames with Open3D, for a camera without a tracking module.

Open3D's colour + depth odometry (the hybrid term of Park et al.) gives the camera's motion
between two frames. At 640×480 it takes about 300 ms a frame on one core here, far from a
camera's 33 ms; on images decimated by 4 (160×120: colour area-averaged, depth sampled, the
intrinsics scaled to match) with two pyramid levels it takes about 12–16 ms and is as accurate
on a handheld scan (``experiments/bench/bench_real.py``), so ``decimation`` is what a live
source uses.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from seatcane_common.open3d_loader import o3d
from seatcane_common.pinhole import Intrinsics, PinholeLike
from slam.errors import SlamError
from slam.odometry.method import OdometryMethod

# Open3D's own defaults: full resolution, three pyramid levels.
FULL_ITERATIONS = (20, 10, 5)


def decimated(intrinsics: PinholeLike, factor: int) -> Intrinsics:
    """The intrinsics of an image shrunk ``factor`` times by area (pixel centres move)."""
    shift = (factor - 1) / 2.0
    return Intrinsics(int(intrinsics.width) // factor, int(intrinsics.height) // factor,
                      float(intrinsics.fx) / factor, float(intrinsics.fy) / factor,
                      (float(intrinsics.ppx) - shift) / factor,
                      (float(intrinsics.ppy) - shift) / factor)


class RgbdOdometry:
    def __init__(self, intrinsics: PinholeLike, depth_scale: float = 1000.0,
                 depth_max_m: float = 4.0, *, decimation: int = 1,
                 iterations: Sequence[int] = FULL_ITERATIONS,
                 depth_diff_max_m: float = 0.03,
                 method: OdometryMethod = OdometryMethod.HYBRID) -> None:
        if decimation < 1:
            raise SlamError(f"the decimation must be at least 1, got {decimation}")
        if not iterations or min(iterations) < 1:
            raise SlamError(f"every pyramid level needs iterations, got {list(iterations)}")
        self.full = intrinsics
        self.decimation = decimation
        small = decimated(intrinsics, decimation) if decimation > 1 else intrinsics
        self.intrinsic = o3d.camera.PinholeCameraIntrinsic(
            int(small.width), int(small.height), float(small.fx), float(small.fy),
            float(small.ppx), float(small.ppy))
        self.depth_scale = depth_scale
        self.depth_max_m = depth_max_m
        self.option = o3d.pipelines.odometry.OdometryOption(
            o3d.utility.IntVector(list(iterations)), depth_diff_max_m, 0.0, depth_max_m)
        self.jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()
        self.method = method
        tensor = o3d.t.pipelines.odometry
        self._camera_matrix = o3d.core.Tensor(
            [[small.fx, 0.0, small.ppx], [0.0, small.fy, small.ppy], [0.0, 0.0, 1.0]],
            o3d.core.Dtype.Float64)
        self._criteria = [tensor.OdometryConvergenceCriteria(int(n)) for n in iterations]
        # Depth outliers beyond depth_diff_max_m; a Huber delta under that truncation.
        self._loss = tensor.OdometryLossParams(depth_diff_max_m, depth_diff_max_m / 2, 0.1)

    def frame(self, color: NDArray[np.uint8], depth: NDArray[np.uint16]) -> object:
        """The frame as the odometry compares it (colour RGB, depth in raw units)."""
        if color.shape[:2] != depth.shape[:2]:
            raise SlamError(f"colour {color.shape[:2]} and depth {depth.shape[:2]} differ in "
                            "size")
        if (depth.shape[1], depth.shape[0]) != (int(self.full.width), int(self.full.height)):
            raise SlamError(f"a {depth.shape[1]}×{depth.shape[0]} frame for intrinsics of "
                            f"{int(self.full.width)}×{int(self.full.height)}")
        k = self.decimation
        if k > 1:
            width, height = self.intrinsic.width, self.intrinsic.height
            color = np.asarray(cv2.resize(color[:height * k, :width * k], (width, height),
                                          interpolation=cv2.INTER_AREA), dtype=np.uint8)
            # Depth sampled, not averaged: an average across an edge is a depth nothing has.
            depth = depth[k // 2:height * k:k, k // 2:width * k:k]
        if self.method is OdometryMethod.POINT_TO_PLANE:
            return o3d.t.geometry.RGBDImage(
                o3d.t.geometry.Image(np.ascontiguousarray(color)),
                o3d.t.geometry.Image(np.ascontiguousarray(depth)))
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(color)),
            o3d.geometry.Image(np.ascontiguousarray(depth)), depth_scale=self.depth_scale,
            depth_trunc=self.depth_max_m, convert_rgb_to_intensity=True)

    def motion(self, source: object, target: object,
               guess: NDArray[np.float64] | None = None) -> NDArray[np.float64] | None:
        """T_source_target (target's camera in source's frame, optical), or None when the
        odometry does not converge. ``guess`` is a T_source_target too."""
        initial = np.eye(4) if guess is None else np.linalg.inv(guess)
        if self.method is OdometryMethod.POINT_TO_PLANE:
            tensor = o3d.t.pipelines.odometry
            result = tensor.rgbd_odometry_multi_scale(
                source, target, self._camera_matrix, o3d.core.Tensor(initial),
                self.depth_scale, self.depth_max_m, self._criteria,
                tensor.Method.PointToPlane, self._loss)
            if not np.isfinite(result.fitness) or result.fitness <= 0:
                return None
            return np.asarray(np.linalg.inv(result.transformation.numpy()), dtype=np.float64)
        ok, transform, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            source, target, self.intrinsic, initial, self.jacobian, self.option)
        if not ok:
            return None
        # Open3D returns the transform that maps source points into the target frame.
        return np.asarray(np.linalg.inv(np.asarray(transform)), dtype=np.float64)


def chained(odometry: RgbdOdometry,
            frames: Iterable[tuple[NDArray[np.uint8], NDArray[np.uint16]]]
            ) -> list[NDArray[np.float64]]:
    """Frame-to-frame odometry over ``frames`` (colour, raw depth), chained from the
    identity: the baseline the tracker is compared with. A frame the odometry does not
    converge on keeps the pose before it."""
    pose = np.eye(4)
    poses: list[NDArray[np.float64]] = []
    previous = None
    for color, depth in frames:
        current = odometry.frame(color, depth)
        if previous is not None:
            motion = odometry.motion(previous, current)
            pose = pose @ (motion if motion is not None else np.eye(4))
        poses.append(pose.copy())
        previous = current
    return poses
