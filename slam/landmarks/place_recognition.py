"""Keyframe place recognition: registering keyframe point clouds with Open3D.

Each keyframe keeps a levelled, voxel-filtered cloud of what its camera saw (in its own floor
frame: x forward, y left, z up; the floor itself cut away, so walls and furniture register).
When the estimate brings the camera back near an old keyframe, the two clouds are registered:
global registration (Open3D's FPFH features, mutual matches, a planar RANSAC of our own),
refined by Open3D's point-to-plane ICP, then verified (overlap and RMS) and checked against the
guess; an accepted match is a planar relative pose for a robust between-factor.

Why our own RANSAC: Open3D's ``registration_ransac_based_on_feature_matching`` is not
reproducible even when seeded (isl-org/Open3D#7475, open), so a walk's loop closures — and its
ATE — changed from run to run (0.03 to 0.10 m on one floor). The clouds are level, so the motion
has three degrees of freedom: two matches make a hypothesis (Open3D samples three for six), and
a seeded NumPy generator makes the result the same in every run and on any thread count.
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from seatcane_common.open3d_loader import o3d
from seatcane_common.pinhole import PinholeLike
from seatcane_common.transforms import between_pose2
from slam.grid.depth_cloud import camera_frame_points
from slam.landmarks.config import PlaceRecognitionConfig
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.landmark_map import SlamStats
from slam.landmarks.loop_verification import PlaceMatch, Tolerance, verified
from slam.landmarks.planar import Pose2, levelling_rotation

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Registration:
    delta: Pose2          # the old keyframe → the new one
    fitness: float
    rmse_m: float


def level_cloud(points_camera: NDArray[np.floating], T_world_camera: NDArray[np.float64],  # noqa: N803
                camera_yaw: float, config: PlaceRecognitionConfig) -> NDArray[np.float32]:
    """Camera-frame points → the keyframe's level floor frame, cut and voxel-filtered."""
    rotation = levelling_rotation(T_world_camera, camera_yaw)
    level = np.asarray(points_camera, dtype=float) @ rotation.T
    height = level[:, 2] + float(T_world_camera[2, 3])
    keep = (height > config.floor_cut_m) & (height < config.ceiling_cut_m)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(level[keep]))
    filtered = np.asarray(cloud.voxel_down_sample(config.voxel_m).points, dtype=np.float32)
    # Open3D's voxel filter returns its points in no fixed order (a parallel hash map), and
    # the order steers the normals' neighbours and RANSAC's samples: sorted, the same frame
    # gives the same registration in every run.
    return filtered[np.lexsort(filtered.T[::-1])]


def keyframe_cloud(depth: NDArray[np.floating], intrinsics: PinholeLike,
                   T_world_camera: NDArray[np.float64], camera_yaw: float,  # noqa: N803
                   config: PlaceRecognitionConfig) -> NDArray[np.float32]:
    """A depth frame's keyframe cloud: its points (one pixel in ``cloud_stride``²), levelled,
    cut and voxel-filtered (:func:`level_cloud`)."""
    points = camera_frame_points(depth, intrinsics, stride=config.cloud_stride)
    return level_cloud(points, T_world_camera, camera_yaw, config)


@dataclass(frozen=True)
class PreparedCloud:
    """A keyframe cloud with its normals and FPFH features: computed once, however many
    registrations the keyframe takes part in (the features cost as much as RANSAC)."""

    points: int
    cloud: Any
    features: Any


def prepare(points: NDArray[np.float32], voxel_m: float, min_points: int) -> PreparedCloud:
    if len(points) < min_points:
        return PreparedCloud(len(points), None, None)   # too little to register
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel_m, max_nn=30))
    features = o3d.pipelines.registration.compute_fpfh_feature(
        cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=10 * voxel_m, max_nn=100))
    return PreparedCloud(len(points), cloud, features)


def register(old: NDArray[np.float32] | PreparedCloud, new: NDArray[np.float32] | PreparedCloud,
             guess: Pose2, config: PlaceRecognitionConfig, seed: int = 0
             ) -> Registration | None:
    """The new keyframe's pose in the old one's frame, or None when no verified match."""
    voxel = config.voxel_m
    old = old if isinstance(old, PreparedCloud) else prepare(old, voxel, config.min_points)
    new = new if isinstance(new, PreparedCloud) else prepare(new, voxel, config.min_points)
    if old.points < config.min_points or new.points < config.min_points:
        return None
    rng = np.random.default_rng(seed)
    coarse = planar_ransac(np.asarray(new.cloud.points), np.asarray(old.cloud.points),
                           _mutual_matches(np.asarray(new.features.data).T,
                                           np.asarray(old.features.data).T),
                           3 * voxel, config.min_pair_span_voxels * voxel, rng,
                           config.ransac_hypotheses, config.edge_length_similarity)
    reg = o3d.pipelines.registration
    start = _matrix(coarse if coarse is not None else guess)
    fine = reg.registration_icp(new.cloud, old.cloud, 2 * voxel, start,
                                reg.TransformationEstimationPointToPlane())
    if fine.fitness < config.min_fitness or fine.inlier_rmse > config.max_rmse_m:
        return None
    transform = np.asarray(fine.transformation)
    # Planar: the clouds are level, so a real match has no roll or pitch to speak of.
    if abs(transform[2, 0]) > config.max_tilt or abs(transform[2, 1]) > config.max_tilt or \
            abs(transform[2, 3]) > config.max_height_offset_m:
        return None
    delta = (float(transform[0, 3]), float(transform[1, 3]),
             math.atan2(float(transform[1, 0]), float(transform[0, 0])))
    return Registration(delta, float(fine.fitness), float(fine.inlier_rmse))


def _matrix(pose: Pose2) -> NDArray[np.float64]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([[c, -s, 0.0, pose[0]], [s, c, 0.0, pose[1]], [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def _mutual_matches(source: NDArray[np.float64], target: NDArray[np.float64]
                    ) -> NDArray[np.intp]:
    """(source, target) index pairs whose features are each other's nearest neighbours."""
    if len(source) == 0 or len(target) == 0:
        return np.empty((0, 2), dtype=np.intp)
    to_target = cKDTree(target).query(source)[1]
    to_source = cKDTree(source).query(target)[1]
    mutual = np.flatnonzero(to_source[to_target] == np.arange(len(source)))
    return np.column_stack([mutual, to_target[mutual]]).astype(np.intp)


def planar_ransac(source: NDArray[np.float64], target: NDArray[np.float64],
                  matches: NDArray[np.intp], inlier_m: float, min_span_m: float,
                  rng: np.random.Generator, hypotheses: int, edge_similarity: float
                  ) -> Pose2 | None:
    """The planar motion (x, y, yaw) taking source points onto their matched target points
    that most matches agree with (within ``inlier_m``, height included), refitted to those
    matches; None when no hypothesis gathers three."""
    if len(matches) < 3:
        return None
    a, b = source[matches[:, 0]], target[matches[:, 1]]
    first = rng.integers(len(matches), size=hypotheses)
    second = rng.integers(len(matches), size=hypotheses)
    span_a = a[second, :2] - a[first, :2]
    span_b = b[second, :2] - b[first, :2]
    length_a, length_b = np.hypot(*span_a.T), np.hypot(*span_b.T)
    usable = (length_a >= min_span_m) & (np.minimum(length_a, length_b)
                                         >= edge_similarity * np.maximum(length_a, length_b))
    if not usable.any():
        return None
    first, second = first[usable], second[usable]
    yaw = (np.arctan2(span_b[usable, 1], span_b[usable, 0])
           - np.arctan2(span_a[usable, 1], span_a[usable, 0]))
    c, s = np.cos(yaw), np.sin(yaw)
    # Each hypothesis's translation maps its pair's midpoint onto the target's.
    mid_a = (a[first, :2] + a[second, :2]) / 2
    mid_b = (b[first, :2] + b[second, :2]) / 2
    tx = mid_b[:, 0] - (c * mid_a[:, 0] - s * mid_a[:, 1])
    ty = mid_b[:, 1] - (s * mid_a[:, 0] + c * mid_a[:, 1])
    dz2 = (b[:, 2] - a[:, 2]) ** 2

    def inliers(h: slice) -> NDArray[np.bool_]:
        """Per hypothesis in ``h`` (a row each), the matches it maps within ``inlier_m``."""
        ch, sh = c[h, None], s[h, None]
        x = ch * a[:, 0] - sh * a[:, 1] + tx[h, None]
        y = sh * a[:, 0] + ch * a[:, 1] + ty[h, None]
        return np.asarray((x - b[:, 0]) ** 2 + (y - b[:, 1]) ** 2 + dz2 < inlier_m ** 2)

    best_count, best = 0, -1
    for chunk in range(0, len(yaw), 500):   # (hypotheses × matches) in bounded memory
        counts = inliers(slice(chunk, chunk + 500)).sum(axis=1)
        top = int(np.argmax(counts))
        if counts[top] > best_count:
            best_count, best = int(counts[top]), chunk + top
    if best_count < 3:
        return None
    kept = inliers(slice(best, best + 1))[0]
    return _fit_planar(a[kept, :2], b[kept, :2])


def _fit_planar(a: NDArray[np.float64], b: NDArray[np.float64]) -> Pose2:
    """The least-squares planar rigid motion taking points ``a`` onto ``b`` (2-D Kabsch)."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    da, db = a - ca, b - cb
    yaw = math.atan2(float(np.sum(da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0])),
                     float(np.sum(da[:, 0] * db[:, 0] + da[:, 1] * db[:, 1])))
    c, s = math.cos(yaw), math.sin(yaw)
    return (float(cb[0] - (c * ca[0] - s * ca[1])), float(cb[1] - (s * ca[0] + c * ca[1])), yaw)


class PlaceRecognizer:
    """Keeps the keyframes' clouds and, at each keyframe, registers the newest to the nearest
    old ones; adds the matches the drift allows and that agree with each other (or with the
    estimate) as Cauchy-robust between-factors."""

    def __init__(self, config: PlaceRecognitionConfig, chain: KeyframeChain,
                 stats: SlamStats) -> None:
        self.config = config
        self.chain = chain
        self.graph = chain.graph
        self.stats = stats
        self._clouds: dict[int, NDArray[np.float32]] = {}
        self._prepared: OrderedDict[int, PreparedCloud] = OrderedDict()
        self._pending: list[PlaceMatch] = []
        self._last_registration = -(10**9)
        self._last_far_search = -(10**9)

    def add(self, keyframe: int, cloud: NDArray[np.float32]) -> None:
        self._clouds[keyframe] = cloud

    def recognise(self) -> bool:
        """Try the newest keyframe; True when matches entered the graph (and were solved)."""
        config = self.config
        keyframe = self.graph.keyframes - 1
        if keyframe not in self._clouds or \
                keyframe - self._last_registration < config.registration_spacing_keyframes:
            return False
        here = self.graph.pose(keyframe)
        self._pending = [m for m in self._pending
                         if keyframe - m.new <= config.consistency_window_keyframes]
        nearby: list[tuple[float, int]] = []
        far: list[tuple[float, int]] = []
        far_search = bool(self._pending) or \
            keyframe - self._last_far_search >= config.far_search_spacing_keyframes
        shift_var, yaw_var = self.chain.drift_to(keyframe) if far_search else (None, None)
        for index in self._clouds:
            if keyframe - index < config.min_age_keyframes:
                continue
            step = between_pose2(self.graph.pose(index), here)
            # Near, and facing about the same way: the two views must overlap — as far as
            # the estimate can tell, which the odometry's drift since blurs (after a long
            # walk the old place may be metres from where the estimate has it: its 3σ, up
            # to ``max_search_radius_m``). The closest views first, a turn counting as a
            # walk of ``view_turn_m`` per radian (views from one spot in a scan differ only
            # by their heading).
            distance = math.hypot(step[0], step[1])
            turned = abs(math.degrees(step[2]))
            if distance <= config.cloud_search_radius_m and turned < config.max_view_turn_deg:
                nearby.append((distance + config.view_turn_m * abs(step[2]), index))
            elif shift_var is not None and yaw_var is not None and distance <= min(
                    max(config.cloud_search_radius_m, 3 * math.sqrt(shift_var[index])),
                    config.max_search_radius_m) and turned < min(
                    config.max_view_turn_deg + 3 * math.degrees(math.sqrt(yaw_var[index])),
                    180.0):
                far.append((distance + config.view_turn_m * abs(step[2]), index))
        if not nearby and far:
            # A registration costs a few hundred ms: views only the drift makes near are
            # tried every ``far_search_spacing_keyframes``, and every keyframe while a match
            # waits for the one that confirms it.
            nearby = far
            self._last_far_search = keyframe
        for _, old in sorted(nearby)[:config.place_candidates]:
            match = self._register(old, keyframe)
            if match is not None:
                self._pending.append(match)
        if not nearby:
            return False
        tolerance = Tolerance(config.consistency_xy_m, config.consistency_yaw_rad)
        accepted = verified(self._pending, self.graph.pose, tolerance,
                            config.min_consistent_matches)
        if not accepted:
            return False
        for match in accepted:
            self.graph.add_pose_constraint(match.old, match.new, match.delta,
                                           (config.sigma_xy_m, config.sigma_xy_m,
                                            config.sigma_yaw_rad), config.cauchy_k)
            log.info("place recognised: keyframe %d ↔ %d (fitness %.2f, RMS %.3f m)",
                     match.old, match.new, match.fitness, match.rmse_m)
        self._pending = [m for m in self._pending if m not in accepted]
        self._last_registration = keyframe
        self.graph.update()
        self.stats.place_matches += len(accepted)
        return True

    def _register(self, old: int, new: int) -> PlaceMatch | None:
        """One registration, gated by what the odometry's drift since can explain."""
        config = self.config
        guess = between_pose2(self.graph.pose(old), self.graph.pose(new))
        match = register(self._prepared_cloud(old), self._prepared_cloud(new), guess, config,
                         seed=new)
        if match is None:
            log.debug("no place match %d → %d", old, new)
            return None
        shift_var, drift_yaw = self.chain.drift(old, new)
        error = between_pose2(guess, match.delta)
        shift_sigma = math.sqrt(shift_var) + config.sigma_xy_m
        if math.hypot(error[0], error[1]) > 3 * shift_sigma or \
                abs(error[2]) > 3 * math.sqrt(drift_yaw) + config.sigma_yaw_rad:
            log.info("place match %d → %d rejected: %.2f m, %.1f° off the estimate", old, new,
                     math.hypot(error[0], error[1]), math.degrees(error[2]))
            return None
        return PlaceMatch(old, new, match.delta, match.fitness, match.rmse_m)

    def _prepared_cloud(self, keyframe: int) -> PreparedCloud:
        """The keyframe's cloud with its features, from a small cache (a revisit registers
        the same few keyframes again and again)."""
        if keyframe in self._prepared:
            self._prepared.move_to_end(keyframe)
            return self._prepared[keyframe]
        prepared = prepare(self._clouds[keyframe], self.config.voxel_m, self.config.min_points)
        self._prepared[keyframe] = prepared
        if len(self._prepared) > self.config.cache_keyframes:
            self._prepared.popitem(last=False)
        return prepared
