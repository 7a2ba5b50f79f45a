"""Registering two keyframe point clouds with Open3D (pure functions of the clouds).

Each keyframe keeps a levelled, voxel-filtered cloud of what its camera saw (in its own floor
frame: x forward, y left, z up; the floor itself cut away, so walls and furniture register).
Two clouds are first brought together coarsely — by default a correlative search over every
planar motion in the window the odometry's drift allows (the new cloud's footprint scored on
a likelihood field of the old one's, one FFT correlation per yaw; Olson's correlative scan
matching for 2-D lidar), or by global registration (Open3D's FPFH features, mutual matches,
a planar RANSAC of our own) — then refined by Open3D's point-to-plane ICP, then verified
(overlap and RMS); place recognition (``place_recognition``) decides which clouds to
register and what a match is worth, and ``registration_worker`` runs the registrations off
the frame loop.

Why our own RANSAC: Open3D's ``registration_ransac_based_on_feature_matching`` is not
reproducible even when seeded (isl-org/Open3D#7475, open), so a walk's loop closures — and its
ATE — changed from run to run (0.03 to 0.10 m on one floor). The clouds are level, so the motion
has three degrees of freedom: two matches make a hypothesis (Open3D samples three for six), and
a seeded NumPy generator makes the result the same in every run and on any thread count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, signal
from scipy.spatial import cKDTree

from seatcane_common.open3d_loader import o3d
from seatcane_common.pinhole import PinholeLike
from slam.grid.depth_cloud import camera_frame_points
from slam.landmarks.config import CoarseRegistration, PlaceRecognitionConfig
from slam.landmarks.planar import Pose2, levelling_rotation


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
class SearchWindow:
    """Where the new keyframe may be in the old one's frame: within ``xy_m`` and ``yaw_rad``
    of the guess (the drift's gate)."""

    xy_m: float
    yaw_rad: float


@dataclass(frozen=True)
class LikelihoodField:
    """The old cloud's footprint as a grid of how likely a point lands on it (1 on a point,
    falling off as a Gaussian of the distance to the nearest one)."""

    origin: NDArray[np.float64]    # the world position of cell (0, 0)
    values: NDArray[np.float64]


@dataclass
class PreparedCloud:
    """A keyframe cloud with its normals, and what its registrations need of it (FPFH
    features, its likelihood field) made once on first use, however many registrations the
    keyframe takes part in (the features cost as much as RANSAC)."""

    points: int
    cloud: Any
    voxel_m: float
    _features: Any = None
    _field: LikelihoodField | None = None

    def features(self) -> Any:
        if self._features is None:
            self._features = o3d.pipelines.registration.compute_fpfh_feature(
                self.cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=10 * self.voxel_m,
                                                                 max_nn=100))
        return self._features

    def field(self, cell_m: float, sigma_m: float) -> LikelihoodField:
        """Made at the first call's cell and σ (a worker registers under one configuration)."""
        if self._field is None:
            self._field = likelihood_field(np.asarray(self.cloud.points)[:, :2], cell_m,
                                           sigma_m)
        return self._field


def prepare(points: NDArray[np.float32], voxel_m: float, min_points: int) -> PreparedCloud:
    if len(points) < min_points:
        return PreparedCloud(len(points), None, voxel_m)   # too little to register
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel_m, max_nn=30))
    return PreparedCloud(len(points), cloud, voxel_m)


def likelihood_field(points: NDArray[np.float64], cell_m: float, sigma_m: float
                     ) -> LikelihoodField:
    """The footprint of planar points on a grid with a margin of 3σ, blurred by σ."""
    margin = 3 * sigma_m + cell_m
    origin = points.min(axis=0) - margin
    cells = np.floor((points - origin) / cell_m).astype(np.intp)
    shape = tuple(int(n) for n in np.floor((points.max(axis=0) + margin - origin) / cell_m) + 1)
    empty = np.ones(shape, dtype=bool)
    empty[cells[:, 0], cells[:, 1]] = False
    distance = ndimage.distance_transform_edt(empty) * cell_m
    return LikelihoodField(origin, np.exp(-0.5 * (distance / sigma_m) ** 2))


@dataclass(frozen=True)
class CorrelativeMatch:
    pose: Pose2     # the new keyframe in the old one's frame, to a cell and a yaw step
    score: float    # the mean likelihood a point lands on (1: all on the old footprint)
    rival: float    # the best score of a motion more than ``distinct_m`` from it


def correlative_search(field: LikelihoodField, points: NDArray[np.float64], guess: Pose2,
                       window: SearchWindow, cell_m: float, yaw_step_rad: float,
                       distinct_m: float) -> CorrelativeMatch | None:
    """The planar motion within the window around the guess that lands the points best on
    the field, its score, and the best score of any motion translated more than
    ``distinct_m`` from it (a corridor of rooms alike matches itself one room along: a
    rival nearly as good means the place is ambiguous). Every yaw on a grid of the step;
    for each, every translation on the cell grid at once, as one FFT cross-correlation of
    the rotated points' raster with the field. None when no motion of the window brings
    the two clouds together at all."""
    steps = max(1, math.ceil(window.yaw_rad / yaw_step_rad))
    maps: list[tuple[float, NDArray[np.float32], NDArray[np.float64], NDArray[np.float64]]] = []
    for yaw in guess[2] + yaw_step_rad * np.arange(-steps, steps + 1):
        c, s = math.cos(yaw), math.sin(yaw)
        rotated = points @ np.array([[c, s], [-s, c]])
        low = rotated.min(axis=0)
        cells = np.floor((rotated - low) / cell_m).astype(np.intp)
        raster = np.zeros(tuple(cells.max(axis=0) + 1))
        np.add.at(raster, (cells[:, 0], cells[:, 1]), 1.0)
        # scores[k] = Σ_u raster[u] · field[u + k − (raster.shape − 1)]: the points moved by
        # t = field.origin − low + (k − raster.shape + 1) · cell.
        scores = signal.fftconvolve(field.values, raster[::-1, ::-1], mode="full")
        offset = field.origin - low - (np.array(raster.shape) - 1) * cell_m
        tx = offset[0] + cell_m * np.arange(scores.shape[0])
        ty = offset[1] + cell_m * np.arange(scores.shape[1])
        outside = np.hypot(*np.meshgrid(tx - guess[0], ty - guess[1], indexing="ij")) \
            > window.xy_m
        scores[outside] = -np.inf
        maps.append((float(yaw), scores.astype(np.float32), tx, ty))
    peaks = [np.unravel_index(int(np.argmax(m[1])), m[1].shape) for m in maps]
    values = [float(m[1][k]) for m, k in zip(maps, peaks, strict=True)]
    top = int(np.argmax(values))
    if not np.isfinite(values[top]) or values[top] <= 0:
        return None
    yaw, _, tx, ty = maps[top]
    best = (float(tx[peaks[top][0]]), float(ty[peaks[top][1]]), yaw)
    rival = 0.0
    for _, scores, tx, ty in maps:
        away = np.hypot(*np.meshgrid(tx - best[0], ty - best[1], indexing="ij")) > distinct_m
        if away.any():
            rival = max(rival, float(np.max(scores[away])))
    return CorrelativeMatch(best, values[top] / len(points), rival / len(points))


def register(old: NDArray[np.float32] | PreparedCloud, new: NDArray[np.float32] | PreparedCloud,
             guess: Pose2, config: PlaceRecognitionConfig, seed: int = 0,
             window: SearchWindow | None = None) -> Registration | None:
    """The new keyframe's pose in the old one's frame, or None when no verified match. The
    correlative coarse step searches ``window`` around the guess (never narrower than the
    configuration's least window; that alone when None); FPFH needs none."""
    voxel = config.voxel_m
    old = old if isinstance(old, PreparedCloud) else prepare(old, voxel, config.min_points)
    new = new if isinstance(new, PreparedCloud) else prepare(new, voxel, config.min_points)
    if old.points < config.min_points or new.points < config.min_points:
        return None
    coarse: Pose2 | None
    if config.coarse is CoarseRegistration.CORRELATIVE:
        window = SearchWindow(max(window.xy_m if window else 0.0, config.min_window_xy_m),
                              max(window.yaw_rad if window else 0.0, config.min_window_yaw_rad))
        found = correlative_search(
            old.field(config.correlation_cell_m, config.correlation_field_sigma_m),
            np.asarray(new.cloud.points)[:, :2], guess, window, config.correlation_cell_m,
            config.correlation_yaw_step_rad, config.correlation_distinct_m)
        if found is None or found.rival > config.correlation_max_rival_ratio * found.score:
            return None   # nothing, or as good a match elsewhere: ambiguous
        coarse = found.pose
    else:
        rng = np.random.default_rng(seed)
        coarse = planar_ransac(np.asarray(new.cloud.points), np.asarray(old.cloud.points),
                               _mutual_matches(np.asarray(new.features().data).T,
                                               np.asarray(old.features().data).T),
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
    if abs(transform[2, 0]) > config.max_tilt or abs(transform[2, 1]) > config.max_tilt or (
            config.max_height_offset_m is not None
            and abs(transform[2, 3]) > config.max_height_offset_m):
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
