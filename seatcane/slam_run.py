"""Run the landmark SLAM backend and the paper's EKF baseline on one simulated venue, on the
same observations, and score both against ground truth.

The scan turns the user in place at the venue's start; a venue with a walking ``route``
(the generated floors) is walked along it after the scan. Frames go through the simulated
detector and the real projection (``semantics``), are levelled with the odometry's camera
pose, and reach both backends as identical planar frames.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
    slam = ObjectSlam(backend)
    ekf = EkfObjectMap(seats_interchangeable=slam.config.association.seat_classes_interchangeable)
    truth_poses: list[tuple[float, Pose2]] = []
    odometry_poses: list[tuple[float, Pose2]] = []
    step_times = []
    steps: list[tuple[int, float, float]] = []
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
        frame = PlanarFrame(float(t), odometry_pose, planar,
                            cloud=_cloud_maker(image.depth, image.intrinsics, T_world_camera,
                                               odometry_pose[2], slam.config))
        updates = slam.graph.updates
        begin = time.perf_counter()
        slam.step(frame)
        step_times.append((time.perf_counter() - begin) * 1e3)
        steps.append((slam.graph.keyframes, step_times[-1], slam.graph.last_update_ms
                      if slam.graph.updates > updates else math.nan))
        ekf.step(frame)
        truth_poses.append((float(t), planar_pose(T_world_venue @ T_venue_camera)))
        odometry_poses.append((float(t), frame.odometry))
    slam.finish()
    truth_xy, seats = venue_truth(venue, T_world_venue)
    ours = score_slam(slam, venue, T_world_venue)
    ekf_map = [MappedObject(o.mean, o.true_ids) for o in ekf.objects]
    baseline = score_association(ekf_map, Counter(), truth_xy, seats,
                                 slam.config.association.confirm_hits)
    keyframe_truth = _at_times(truth_poses, slam.keyframe_times)
    keyframe_odometry = _at_times(odometry_poses, slam.keyframe_times)
    run = SlamRun(
        venue.name, seed, start, len(times),
        ours=_figures(ours, ate_rmse(slam.trajectory(), keyframe_truth),
                      len(slam.live_landmarks())),
        baseline_ekf=_figures(baseline, ate_rmse(keyframe_odometry, keyframe_truth),
                              len(ekf_map)),
        step_ms={"p50": float(np.median(step_times)),
                 "p99": float(np.percentile(step_times, 99))},
        slam=slam, steps=steps)
    run.ours.update({"loop_closures": slam.stats.loop_closures,
                     "place_matches": slam.stats.place_matches,
                     "rejected_measurements": slam.stats.rejected,
                     "merged_landmarks": slam.stats.merged,
                     "expired_tentatives": slam.stats.expired,
                     "keyframes": slam.stats.keyframes})
    if out_dir is not None:
        run.files.append(write_tum(slam.trajectory(), out_dir / "trajectory.tum"))
        run.files.append(write_landmarks_json(slam, out_dir / "landmarks.json"))
        run.files.append(slam.graph.write_g2o(out_dir / "graph.g2o"))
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


def _cloud_maker(depth: NDArray[np.float32], intrinsics: PinholeLike,
                 T_world_camera: NDArray[np.float64], yaw: float,  # noqa: N803
                 config: BackendConfig) -> Callable[[], NDArray[np.float32]]:
    def make() -> NDArray[np.float32]:
        points = camera_frame_points(depth, intrinsics, stride=4)
        return level_cloud(points, T_world_camera, yaw, config.loop_closure.voxel_m)

    return make


def _at_times(poses: list[tuple[float, Pose2]], times: list[float]) -> list[tuple[float, Pose2]]:
    lookup = dict(poses)
    return [(t, lookup[t]) for t in times]


def _figures(score: Any, ate: float, landmarks: int) -> dict[str, float | int]:
    return {"association_precision": score.precision, "association_recall": score.recall,
            "duplicate_landmarks": score.duplicates, "duplicate_seats": score.duplicate_seats,
            "missed_landmarks": score.missed, "seat_rmse_m": score.seat_rmse_m,
            "landmark_rmse_m": score.landmark_rmse_m, "ate_rmse_m": ate,
            "landmarks": landmarks}
