"""Depth image → point cloud in the world frame, refusing bad input.

Bad depth (NaN, ±inf, zero, negative) is never fused: those pixels are dropped and counted; a
frame without one valid pixel, or a pose that is not a finite rigid transform, is skipped with
a logged warning and counted.

The deprojection is NumPy's, in row-major pixel order. Open3D's
``PointCloud.create_from_depth_image`` gives the same points in an order that varies from
call to call (its kernel fills the cloud in parallel), and the order steers what is sampled
from the cloud downstream (the floor's RANSAC): a replay of a recording found another floor
and decided otherwise than the recorded run.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike, deproject

logger = logging.getLogger(__name__)

# A rotation is accepted as rigid when RᵀR is within this of the identity (float32 poses and
# repeated composition drift by ~1e-6).
_ORTHONORMAL_TOLERANCE = 1e-4


@dataclass
class InputStats:
    """What was refused, and why."""

    frames: int = 0
    frames_skipped: Counter[str] = field(default_factory=Counter)
    pixels_invalid: Counter[str] = field(default_factory=Counter)


def valid_pose(pose: NDArray[np.floating]) -> bool:
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        return False
    rotation = pose[:3, :3]
    return bool(np.allclose(rotation.T @ rotation, np.eye(3), atol=_ORTHONORMAL_TOLERANCE)
                and np.allclose(pose[3], [0, 0, 0, 1]))


def clean_depth(depth: NDArray[np.floating], stats: InputStats | None = None
                ) -> NDArray[np.float32]:
    """A float32 copy with every unusable pixel set to 0 (the "no depth" value)."""
    clean = np.array(depth, dtype=np.float32, copy=True)
    finite = np.isfinite(clean)
    if not finite.all():
        if stats is not None:
            stats.pixels_invalid["nan"] += int(np.isnan(clean).sum())
            stats.pixels_invalid["inf"] += int(np.isinf(clean).sum())
        clean[~finite] = 0.0
    negative = clean < 0
    if negative.any():
        if stats is not None:
            stats.pixels_invalid["negative"] += int(negative.sum())
        clean[negative] = 0.0
    return clean


def depth_to_world(depth: NDArray[np.floating], intrinsics: PinholeLike,
                   T_world_camera: NDArray[np.floating], *, depth_max: float = 6.0,  # noqa: N803
                   stride: int = 1, stats: InputStats | None = None
                   ) -> NDArray[np.float32] | None:
    """World-frame points (N×3 float32) of a metric depth image, or None when the frame must
    be skipped (bad pose, wrong shape, no valid pixel)."""
    if stats is not None:
        stats.frames += 1
    depth = np.asarray(depth)
    if depth.ndim != 2 or depth.shape != (intrinsics.height, intrinsics.width):
        _skip(stats, "shape", f"depth of shape {depth.shape} does not match the "
                                     f"intrinsics {intrinsics.width}×{intrinsics.height}")
        return None
    if not valid_pose(T_world_camera):
        _skip(stats, "pose", "camera pose is not a finite rigid transform")
        return None
    points = _deproject(clean_depth(depth, stats), intrinsics, depth_max, stride)
    if len(points) == 0:
        _skip(stats, "no valid depth", "frame has no valid depth pixel within range")
        return None
    pose = np.asarray(T_world_camera, dtype=np.float64)
    world = points @ pose[:3, :3].T + pose[:3, 3]
    return world.astype(np.float32)


def camera_frame_points(depth: NDArray[np.floating], intrinsics: PinholeLike, *,
                        depth_max: float = 6.0, stride: int = 1) -> NDArray[np.float32]:
    """Points in the camera's optical frame (for keyframe scans)."""
    return _deproject(clean_depth(depth), intrinsics, depth_max, stride).astype(np.float32)


def _deproject(clean: NDArray[np.float32], intrinsics: PinholeLike, depth_max: float,
               stride: int) -> NDArray[np.float64]:
    """Camera-frame points of every ``stride``-th pixel in each direction (from the first;
    a last, partial stride left out, as Open3D samples) whose depth lies in
    (0, ``depth_max``], row by row."""
    height, width = clean.shape
    sampled = clean[:height // stride * stride:stride, :width // stride * stride:stride]
    rows, cols = np.nonzero((sampled > 0) & (sampled <= depth_max))
    return deproject(intrinsics, cols * stride, rows * stride, sampled[rows, cols])


def _skip(stats: InputStats | None, reason: str, message: str) -> None:
    # A camera held against an object (at the seat, at a wall) sees nothing in range: normal,
    # and counted in the stats; a bad shape or pose is an input error worth a warning.
    level = logging.DEBUG if reason == "no valid depth" else logging.WARNING
    logger.log(level, "depth frame skipped: %s", message)
    if stats is not None:
        stats.frames_skipped[reason] += 1
    return None
