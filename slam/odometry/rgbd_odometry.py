"""RGB-D odometry between keyframes with Open3D, for a camera without a tracking module.

Open3D's colour + depth odometry (the hybrid term of Park et al.) gives the camera's motion
between two frames; chained, it is a pose stream the backend turns into between-factors like
the tracking camera's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from seatcane_common.open3d_loader import o3d
from seatcane_common.pinhole import PinholeLike
from slam.errors import SlamError


class RgbdOdometry:
    def __init__(self, intrinsics: PinholeLike, depth_scale: float = 1000.0,
                 depth_max_m: float = 4.0) -> None:
        self.intrinsic = o3d.camera.PinholeCameraIntrinsic(
            int(intrinsics.width), int(intrinsics.height), float(intrinsics.fx),
            float(intrinsics.fy), float(intrinsics.ppx), float(intrinsics.ppy))
        self.depth_scale = depth_scale
        self.depth_max_m = depth_max_m
        self.option = o3d.pipelines.odometry.OdometryOption()
        self.option.depth_max = depth_max_m

    def frame(self, color: NDArray[np.uint8], depth: NDArray[np.uint16]) -> object:
        if color.shape[:2] != depth.shape[:2]:
            raise SlamError(f"colour {color.shape[:2]} and depth {depth.shape[:2]} differ in "
                            "size")
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(color)),
            o3d.geometry.Image(np.ascontiguousarray(depth)), depth_scale=self.depth_scale,
            depth_trunc=self.depth_max_m, convert_rgb_to_intensity=True)

    def motion(self, source: object, target: object,
               guess: NDArray[np.float64] | None = None) -> NDArray[np.float64] | None:
        """T_source_target (target's camera in source's frame, optical), or None when the
        odometry does not converge."""
        ok, transform, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            source, target, self.intrinsic, np.eye(4) if guess is None else guess,
            o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(), self.option)
        if not ok:
            return None
        # Open3D returns the transform that maps source points into the target frame.
        return np.linalg.inv(np.asarray(transform))
