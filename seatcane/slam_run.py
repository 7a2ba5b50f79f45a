"""Run the landmark SLAM backend and the paper's EKF baseline on one simulated venue, on the
same observations, and score both against ground truth.

The scan turns the user in place at the venue's start; a venue with a walking ``route``
(the generated floors) is walked along it after the scan. Frames go through the simulated
detector and the real projection (``semantics``), are levelled with the odometry's camera
pose, and reach both backends as identical planar frames.
"""

from __future__ import annotations

import functools
import math
import time
from collections import Counter
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike
from seatcane_common.transforms import invert_transform, pose2_to_transform
from semantics.detector import Detection
from semantics.projection import Observation, project_all
from sim.camera import SimCamera
from sim.config import CameraConfig, DetectorConfig, OdometryConfig, ScanConfig
from sim.detector import SimulatedDetector
from sim.geometry import VenueScene
from sim.kinematics import CaneMount, RouteMotion, ScanMotion, SequenceMotion
from sim.odometry import OdometrySimulator, OdometryStream
from sim.venues import Venue
from slam.backend_config import BackendConfig
from slam.baseline_ekf import EkfObjectMap
from slam.depth_cloud import camera_frame_points
from slam.map_output import write_landmarks_json, write_tum
from slam.metrics import AssociationScore, MappedObject, ate_rmse, score_association
from slam.object_slam import ObjectSlam, PlanarFrame
from slam.place_recognition import level_cloud
from slam.planar import PlanarObservation, Pose2, level, planar_pose

VariantKey = TypeVar("VariantKey", bound=Hashable)


@dataclass
class SlamRun:
    venue: str
    seed: int
    world_in_venue: tuple[float, float, float]
    frames: int
    ours: dict[str, float | int]
    baseline_ekf: dict[str, float | int]
    step_ms: dict[str, float]
    slam: ObjectSlam
    # Per frame: keyframes in the graph after the step, the step's time (association and
    # iSAM2) and its iSAM2 update's alone (NaN when the step added nothing to solve).
    steps: list[tuple[int, float, float]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"venue": self.venue, "seed": self.seed,
                "world_in_venue": list(self.world_in_venue), "frames": self.frames,
                "ours": self.ours, "baseline_ekf": self.baseline_ekf, "step_ms": self.step_ms}


def run_slam(venue: Venue, *, seed: int = 0, frame_rate_hz: float = 10.0,
             walk_route: bool | None = None, backend: BackendConfig | None = None,
             detector: DetectorConfig | None = None, odometry: OdometryConfig | None = None,
             scan: ScanConfig | None = None, out_dir: Path | None = None) -> SlamRun:
    """One backend configuration on one simulated walk of the venue."""
    return run_slam_variants(venue, {"run": backend}, seed=seed, frame_rate_hz=frame_rate_hz,
                             walk_route=walk_route, detector=detector, odometry=odometry,
                             scan=scan, out_dirs={"run": out_dir} if out_dir else None)["run"]


def run_slam_variants(venue: Venue, backends: Mapping[VariantKey, BackendConfig | None], *,
                      seed: int = 0, frame_rate_hz: float = 10.0,
                      walk_route: bool | None = None, detector: DetectorConfig | None = None,
                      odometry: OdometryConfig | None = None, scan: ScanConfig | None = None,
                      out_dirs: Mapping[VariantKey, Path] | None = None
                      ) -> dict[VariantKey, SlamRun]:
    """Several backend configurations on one simulated walk: every frame is rendered once
    and reaches each of them (and an EKF baseline beside each) identically, so the runs
    differ by their configuration alone — a paired comparison at the cost of one render."""
    if not backends:
        raise ValueError("run_slam_variants needs at least one backend configuration")
    rng = np.random.default_rng(seed)
    start = venue.start.sample(rng)
    mount = CaneMount()
    phase = float(rng.uniform(0, 2 * math.pi))
    scan_motion = ScanMotion(start, scan, mount, phase=phase)
    motion: ScanMotion | SequenceMotion = scan_motion
    walk = bool(venue.route) if walk_route is None else walk_route
    if walk and venue.route:
        route = RouteMotion(scan_motion.pose(scan_motion.duration),
                            [(float(p[0]), float(p[1])) for p in venue.route], mount, phase=phase)
        motion = SequenceMotion([scan_motion, route])
    scene = VenueScene(venue)
    camera = SimCamera(scene, CameraConfig(render_color=False),
                       np.random.default_rng(rng.integers(1 << 32)))
    sim_detector = SimulatedDetector(venue, detector, np.random.default_rng(rng.integers(1 << 32)))
    simulator = OdometrySimulator(start, odometry, np.random.default_rng(rng.integers(1 << 32)),
                                  mount)
    stream = OdometryStream(lambda t: (motion.pose(t), motion.cane(t)), simulator)
    T_world_venue = invert_transform(pose2_to_transform(*start))  # noqa: N806
    variants = {name: _Variant(ObjectSlam(config)) for name, config in backends.items()}
    truth_poses: list[tuple[float, Pose2]] = []
    odometry_poses: list[tuple[float, Pose2]] = []
    times = np.arange(0.0, motion.duration, 1.0 / frame_rate_hz)
    for t in times:
        T_venue_camera = motion.camera_pose(float(t))  # noqa: N806
        image = camera.render(T_venue_camera, float(t))
        stream.advance_to(float(t))
        assert stream.latest is not None
        T_world_camera = stream.latest.T_world_camera  # noqa: N806
        detections = [Detection(d.cls, d.score, d.box, d.mask, d.true_object_id)
                      for d in sim_detector.detect(image)]
        planar = planar_observations(
            project_all(detections, image.depth, image.intrinsics, float(t)), T_world_camera)
        odometry_pose = planar_pose(T_world_camera)
        clouds = _CloudMaker(image.depth, image.intrinsics, T_world_camera, odometry_pose[2])
        for variant in variants.values():
            voxel_m = variant.slam.config.loop_closure.voxel_m
            variant.step(PlanarFrame(float(t), odometry_pose, planar,
                                     cloud=functools.partial(clouds.at, voxel_m)))
        truth_poses.append((float(t), planar_pose(T_world_venue @ T_venue_camera)))
        odometry_poses.append((float(t), odometry_pose))
    runs = {name: variant.finish(venue, seed, start, len(times), T_world_venue, truth_poses,
                                 odometry_poses)
            for name, variant in variants.items()}
    for name, out_dir in (out_dirs or {}).items():
        slam = runs[name].slam
        runs[name].files.extend([write_tum(slam.trajectory(), out_dir / "trajectory.tum"),
                                 write_landmarks_json(slam, out_dir / "landmarks.json"),
                                 slam.graph.write_g2o(out_dir / "graph.g2o")])
    return runs


class _Variant:
    """One backend configuration of a run, with the EKF baseline fed the same frames."""

    def __init__(self, slam: ObjectSlam) -> None:
        self.slam = slam
        self.ekf = EkfObjectMap(
            seats_interchangeable=slam.config.association.seat_classes_interchangeable)
        self.step_times: list[float] = []
        self.steps: list[tuple[int, float, float]] = []

    def step(self, frame: PlanarFrame) -> None:
        slam = self.slam
        updates = slam.graph.updates
        begin = time.perf_counter()
        slam.step(frame)
        self.step_times.append((time.perf_counter() - begin) * 1e3)
        self.steps.append((slam.graph.keyframes, self.step_times[-1], slam.graph.last_update_ms
                           if slam.graph.updates > updates else math.nan))
        self.ekf.step(frame)

    def finish(self, venue: Venue, seed: int, start: Pose2, frames: int,
               T_world_venue: NDArray[np.float64],  # noqa: N803
               truth_poses: list[tuple[float, Pose2]],
               odometry_poses: list[tuple[float, Pose2]]) -> SlamRun:
        slam = self.slam
        slam.finish()
        truth_xy, seats = venue_truth(venue, T_world_venue)
        ours = score_slam(slam, venue, T_world_venue)
        ekf_map = [MappedObject(o.mean, o.true_ids) for o in self.ekf.objects]
        baseline = score_association(ekf_map, Counter(), truth_xy, seats,
                                     slam.config.association.confirm_hits)
        keyframe_truth = _at_times(truth_poses, slam.keyframe_times)
        keyframe_odometry = _at_times(odometry_poses, slam.keyframe_times)
        run = SlamRun(
            venue.name, seed, start, frames,
            ours=_figures(ours, ate_rmse(slam.trajectory(), keyframe_truth),
                          len(slam.live_landmarks())),
            baseline_ekf=_figures(baseline, ate_rmse(keyframe_odometry, keyframe_truth),
                                  len(ekf_map)),
            step_ms={"p50": float(np.median(self.step_times)),
                     "p99": float(np.percentile(self.step_times, 99))},
            slam=slam, steps=self.steps)
        run.ours.update({"loop_closures": slam.stats.loop_closures,
                         "place_matches": slam.stats.place_matches,
                         "rejected_measurements": slam.stats.rejected,
                         "merged_landmarks": slam.stats.merged,
                         "expired_tentatives": slam.stats.expired,
                         "keyframes": slam.stats.keyframes})
        return run


def planar_observations(observations: list[Observation], T_world_camera: NDArray[np.float64]  # noqa: N803
                        ) -> list[PlanarObservation]:
    """Projected observations, levelled into the floor plane of the camera's pose."""
    planar = []
    for obs in observations:
        xy, cov = level(T_world_camera, obs.position, obs.covariance)
        planar.append(PlanarObservation(obs.cls, xy, cov, obs.role.value, obs.score,
                                        obs.true_object_id))
    return planar


def venue_truth(venue: Venue, T_world_venue: NDArray[np.float64]  # noqa: N803
                ) -> tuple[dict[str, NDArray[np.float64]], list[str]]:
    """Every object's true position in the run's world frame, and the seats' ids."""
    truth_xy = {obj.id: (T_world_venue @ np.array([obj.x, obj.y, 0.0, 1.0]))[:2]
                for obj in venue.objects}
    return truth_xy, [obj.id for obj in venue.objects if obj.is_seat]


def score_slam(slam: ObjectSlam, venue: Venue, T_world_venue: NDArray[np.float64]  # noqa: N803
               ) -> AssociationScore:
    """Our backend's association against the simulator's truth: the observations of
    tentatives that expired and of measurements removed count as lost."""
    truth_xy, seats = venue_truth(venue, T_world_venue)
    lost: Counter[str | None] = Counter(r.true_object_id for r in slam.expired_records)
    for record in slam.graph.measurements:
        if record.removed:
            lost[record.true_object_id] += 1
    mapped = [MappedObject(lm.mean, lm.true_ids) for lm in slam.live_landmarks()]
    return score_association(mapped, lost, truth_xy, seats,
                             slam.config.association.confirm_hits)


class _CloudMaker:
    """A frame's levelled keyframe cloud, made only when a backend keeps the frame as a
    keyframe, once per voxel size however many backends ask."""

    def __init__(self, depth: NDArray[np.float32], intrinsics: PinholeLike,
                 T_world_camera: NDArray[np.float64], yaw: float) -> None:  # noqa: N803
        self._depth, self._intrinsics = depth, intrinsics
        self._T_world_camera, self._yaw = T_world_camera, yaw
        self._points: NDArray[np.float32] | None = None
        self._clouds: dict[float, NDArray[np.float32]] = {}

    def at(self, voxel_m: float) -> NDArray[np.float32]:
        if voxel_m not in self._clouds:
            if self._points is None:
                self._points = camera_frame_points(self._depth, self._intrinsics, stride=4)
            self._clouds[voxel_m] = level_cloud(self._points, self._T_world_camera, self._yaw,
                                                voxel_m)
        return self._clouds[voxel_m]


def _at_times(poses: list[tuple[float, Pose2]], times: list[float]) -> list[tuple[float, Pose2]]:
    lookup = dict(poses)
    return [(t, lookup[t]) for t in times]


def _figures(score: Any, ate: float, landmarks: int) -> dict[str, float | int]:
    return {"association_precision": score.precision, "association_recall": score.recall,
            "duplicate_landmarks": score.duplicates, "duplicate_seats": score.duplicate_seats,
            "missed_landmarks": score.missed, "seat_rmse_m": score.seat_rmse_m,
            "landmark_rmse_m": score.landmark_rmse_m, "ate_rmse_m": ate,
            "landmarks": landmarks}
