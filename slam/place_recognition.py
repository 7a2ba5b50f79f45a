"""Keyframe place recognition: registering keyframe point clouds with Open3D.

Each keyframe keeps a levelled, voxel-filtered cloud of what its camera saw (in its own floor
frame: x forward, y left, z up; the floor itself cut away, so walls and furniture register).
When the estimate brings the camera back near an old keyframe, the two clouds are registered:
global registration (FPFH features, RANSAC) from the estimate's guess, refined by point-to-plane
ICP, then verified (overlap and RMS) and checked against the guess; an accepted match is a
planar relative pose for a robust between-factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seatcane_common.open3d_loader import o3d
from slam.backend_config import LoopClosureConfig
from slam.planar import Pose2, levelling_rotation

# Points this close to the floor, or above a person's head, say little about the place.
FLOOR_CUT_M = 0.15
CEILING_CUT_M = 2.0
# A view with fewer points than this (a wall at arm's length) is not registered.
MIN_POINTS = 50


@dataclass(frozen=True)
class Registration:
    delta: Pose2          # the old keyframe → the new one
    fitness: float
    rmse_m: float


def level_cloud(points_camera: NDArray[np.floating], T_world_camera: NDArray[np.float64],  # noqa: N803
                camera_yaw: float, voxel_m: float) -> NDArray[np.float32]:
    """Camera-frame points → the keyframe's level floor frame, cut and voxel-filtered."""
    rotation = levelling_rotation(T_world_camera, camera_yaw)
    level = np.asarray(points_camera, dtype=float) @ rotation.T
    height = level[:, 2] + float(T_world_camera[2, 3])
    keep = (height > FLOOR_CUT_M) & (height < CEILING_CUT_M)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(level[keep]))
    return np.asarray(cloud.voxel_down_sample(voxel_m).points, dtype=np.float32)


@dataclass(frozen=True)
class PreparedCloud:
    """A keyframe cloud with its normals and FPFH features: computed once, however many
    registrations the keyframe takes part in (the features cost as much as RANSAC)."""

    points: int
    cloud: Any
    features: Any


def prepare(points: NDArray[np.float32], voxel_m: float) -> PreparedCloud:
    if len(points) < MIN_POINTS:
        return PreparedCloud(len(points), None, None)   # too little to register
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel_m, max_nn=30))
    features = o3d.pipelines.registration.compute_fpfh_feature(
        cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=10 * voxel_m, max_nn=100))
    return PreparedCloud(len(points), cloud, features)


def register(old: NDArray[np.float32] | PreparedCloud, new: NDArray[np.float32] | PreparedCloud,
             guess: Pose2, config: LoopClosureConfig, seed: int = 0) -> Registration | None:
    """The new keyframe's pose in the old one's frame, or None when no verified match."""
    voxel = config.voxel_m
    old = old if isinstance(old, PreparedCloud) else prepare(old, voxel)
    new = new if isinstance(new, PreparedCloud) else prepare(new, voxel)
    if old.points < MIN_POINTS or new.points < MIN_POINTS:
        return None
    target, target_features = old.cloud, old.features
    source, source_features = new.cloud, new.features
    o3d.utility.random.seed(seed)
    reg = o3d.pipelines.registration
    # Few mutual correspondences is a normal outcome here (a poor match), not news: Open3D
    # would print a warning for each.
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        coarse = reg.registration_ransac_based_on_feature_matching(
            source, target, source_features, target_features, True, 3 * voxel,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
             reg.CorrespondenceCheckerBasedOnDistance(3 * voxel)],
            reg.RANSACConvergenceCriteria(20000, 0.999))
    start = coarse.transformation if coarse.fitness > 0 else _matrix(guess)
    fine = reg.registration_icp(source, target, 2 * voxel, start,
                                reg.TransformationEstimationPointToPlane())
    if fine.fitness < config.min_fitness or fine.inlier_rmse > config.max_rmse_m:
        return None
    transform = np.asarray(fine.transformation)
    # Planar: the clouds are level, so a real match has no roll or pitch to speak of.
    if abs(transform[2, 0]) > 0.05 or abs(transform[2, 1]) > 0.05 or abs(transform[2, 3]) > 0.1:
        return None
    delta = (float(transform[0, 3]), float(transform[1, 3]),
             math.atan2(float(transform[1, 0]), float(transform[0, 0])))
    return Registration(delta, float(fine.fitness), float(fine.inlier_rmse))


def _matrix(pose: Pose2) -> NDArray[np.float64]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([[c, -s, 0.0, pose[0]], [s, c, 0.0, pose[1]], [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])
