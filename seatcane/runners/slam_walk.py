"""``seatcane slam run``: the landmark SLAM backend and the paper's EKF baseline on one
simulated walk, on the same observations, both scored against ground truth.

The walk (``sim.walk.SimWalk``) turns the user in place at the venue's start; a venue with a
walking ``route`` (the generated floors) is walked along it after the scan. Frames go
through the simulated detector and the real projection (``semantics``), are levelled with
the odometry's camera pose, and reach both backends as identical planar frames. The truth
of each detection is kept here, by observation id, and joined to the maps at the end
(``slam.eval.truth``).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from seatcane.config import SeatcaneConfig, resolve_simulation, simulation, write_config
from seatcane.runners.evaluation import at_times
from seatcane_common.planes import FloorPlane
from semantics.backends import SimulatedBackend
from semantics.projection import project_all
from sim.groundtruth import object_positions
from sim.venues import Venue
from sim.walk import SimWalk
from slam.eval.metrics import AssociationScore, ate_rmse
from slam.eval.truth import TruthTable, score_ekf, score_slam
from slam.landmarks.baseline_ekf import EkfObjectMap
from slam.landmarks.config import SlamConfig
from slam.landmarks.map_output import write_landmarks_json, write_tum
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import (
    PlanarFrame,
    Pose2,
    observation_id,
    planar_observations,
    planar_pose,
    planar_view,
)
from slam.landmarks.registration import keyframe_cloud

VariantKey = TypeVar("VariantKey", bound=Hashable)


@dataclass
class SlamRun:
    venue: str
    seed: int
    world_in_venue: tuple[float, float, float]
    frames: int
    ours: dict[str, float | int]
    baseline_ekf: dict[str, float | int]
    # The EKF trusts the odometry: its trajectory is the odometry's, whose ATE this is.
    odometry_ate_rmse_m: float
    step_ms: dict[str, float]
    slam: ObjectSlam
    truth: TruthTable
    # Per frame: keyframes in the graph after the step, the step's time (association and
    # iSAM2) and its iSAM2 update's alone (NaN when the step added nothing to solve).
    steps: list[tuple[int, float, float]] = field(default_factory=list)
    # Each frame's time, the camera's true floor pose and the odometry's (the walk itself).
    walk_poses: list[tuple[float, Pose2, Pose2]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"venue": self.venue, "seed": self.seed,
                "world_in_venue": list(self.world_in_venue), "frames": self.frames,
                "ours": self.ours, "baseline_ekf": self.baseline_ekf,
                "odometry_ate_rmse_m": self.odometry_ate_rmse_m, "step_ms": self.step_ms}


def run_slam(venue: Venue, config: SeatcaneConfig, *, walk_route: bool | None = None,
             out_dir: Path | None = None) -> SlamRun:
    """The configuration's backend (``config.slam``) on one simulated walk of the venue."""
    return run_slam_variants(venue, config, {"run": config.slam}, walk_route=walk_route,
                             out_dirs={"run": out_dir} if out_dir else None)["run"]


def run_slam_variants(venue: Venue, config: SeatcaneConfig,
                      backends: Mapping[VariantKey, SlamConfig], *,
                      walk_route: bool | None = None,
                      out_dirs: Mapping[VariantKey, Path] | None = None
                      ) -> dict[VariantKey, SlamRun]:
    """Several backend configurations on one simulated walk: every frame is rendered once
    and reaches each of them (and an EKF baseline beside each) identically, so the runs
    differ by their configuration alone — a paired comparison at the cost of one render."""
    if not backends:
        raise ValueError("run_slam_variants needs at least one backend configuration")
    walk = SimWalk(venue, simulation(config), config.cane, config.seed,
                   walk_route=bool(venue.route) if walk_route is None else walk_route)
    detector = SimulatedBackend(walk)
    variants = {name: _Variant(ObjectSlam(backend)) for name, backend in backends.items()}
    truth: dict[int, str | None] = {}
    truth_poses: list[tuple[float, Pose2]] = []
    odometry_poses: list[tuple[float, Pose2]] = []
    semantics = config.semantics
    for shot in walk.scripted_frames():
        image = shot.image
        detections = detector.detect(image)
        for index, detection in enumerate(detections):
            truth[observation_id(shot.index, index)] = detection.true_object_id
        # The floor as the session's perception removes it (the configured floor height: a
        # runner keeps no grid to refine it).
        observations = project_all(detections, image.depth, image.intrinsics, shot.t,
                                   semantics.projection, roles=semantics.roles,
                                   floor=FloorPlane.from_pose(shot.T_world_camera,
                                                              config.grid.floor_height_m))
        planar = planar_observations(observations, shot.T_world_camera, shot.index)
        odometry_pose = planar_pose(shot.T_world_camera)
        view = planar_view(image.intrinsics.width, image.intrinsics.fx,
                           semantics.projection.max_range_m)
        # Made only if a backend keeps the frame as a keyframe, once per setting however
        # many backends ask.
        cloud = functools.cache(functools.partial(keyframe_cloud, image.depth, image.intrinsics,
                                                  shot.T_world_camera, odometry_pose[2]))
        for variant in variants.values():
            places = variant.slam.config.place_recognition
            variant.step(PlanarFrame(shot.t, odometry_pose, planar,
                                     cloud=functools.partial(cloud, places), view=view))
        truth_poses.append((shot.t, planar_pose(shot.true_T_world_camera)))
        odometry_poses.append((shot.t, odometry_pose))
    runs = {name: variant.finish(venue, config.seed, walk, truth, truth_poses, odometry_poses)
            for name, variant in variants.items()}
    for name, out_dir in (out_dirs or {}).items():
        slam = runs[name].slam
        runs[name].files.extend([write_tum(slam.trajectory(), out_dir / "trajectory.tum"),
                                 write_landmarks_json(slam, out_dir / "landmarks.json"),
                                 slam.graph.write_g2o(out_dir / "graph.g2o")])
        write_config(resolve_simulation(config).model_copy(update={"slam": backends[name]}),
                     out_dir / "config.yaml")
        runs[name].files.append(out_dir / "config.yaml")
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

    def finish(self, venue: Venue, seed: int, walk: SimWalk, truth: TruthTable,
               truth_poses: list[tuple[float, Pose2]],
               odometry_poses: list[tuple[float, Pose2]]) -> SlamRun:
        slam = self.slam
        slam.finish()
        truth_xy, seats = object_positions(venue, walk.T_world_venue)
        ours = score_slam(slam, truth, truth_xy, seats)
        baseline = score_ekf(self.ekf, truth, truth_xy, seats,
                             slam.config.association.confirm_hits)
        keyframe_truth = at_times(truth_poses, slam.keyframe_times)
        odometry_ate = ate_rmse(at_times(odometry_poses, slam.keyframe_times), keyframe_truth)
        run = SlamRun(
            venue.name, seed, walk.start, len(truth_poses),
            ours=figures(ours, ate_rmse(slam.trajectory(), keyframe_truth),
                         len(slam.live_landmarks())),
            baseline_ekf=figures(baseline, odometry_ate, len(self.ekf.objects)),
            odometry_ate_rmse_m=odometry_ate,
            step_ms={"p50": float(np.median(self.step_times)),
                     "p99": float(np.percentile(self.step_times, 99))},
            slam=slam, truth=truth, steps=self.steps,
            walk_poses=[(t, true, odometry) for (t, true), (_, odometry)
                        in zip(truth_poses, odometry_poses, strict=True)])
        run.ours.update({"loop_closures": slam.stats.loop_closures,
                         "place_matches": slam.stats.place_matches,
                         "place_registrations": slam.stats.place_registrations,
                         "place_wait_s": round(slam.stats.place_wait_s, 3),
                         "rejected_measurements": slam.stats.rejected,
                         "merged_landmarks": slam.stats.merged,
                         "expired_tentatives": slam.stats.expired,
                         "absorbed_tentatives": slam.stats.absorbed,
                         "keyframes": slam.stats.keyframes})
        return run


def figures(score: AssociationScore, ate: float, landmarks: int) -> dict[str, float | int]:
    """The association's figures of one map, as runs and studies report them."""
    return {"association_precision": score.precision, "association_recall": score.recall,
            "duplicate_landmarks": score.duplicates, "duplicate_seats": score.duplicate_seats,
            "missed_landmarks": score.missed, "seat_rmse_m": score.seat_rmse_m,
            "landmark_rmse_m": score.landmark_rmse_m, "ate_rmse_m": ate,
            "landmarks": landmarks}
