"""Simulated walks fed to the mapping stages directly, as the slam tests need them: the walk
(``sim.walk.SimWalk``), the simulated detector through ``semantics``, the projection and the
levelling, then the landmark backends or the grid — the stages themselves, without the
application's runners. The truth of each detection is kept by observation id."""

from __future__ import annotations

import functools
from collections.abc import Hashable, Mapping
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from seatcane_common.cane import CaneGeometry
from semantics.backends import SimulatedBackend
from semantics.projection import project_all
from sim.config import SimConfig
from sim.groundtruth import object_positions, rasterize_venue
from sim.venues import Venue
from sim.walk import SimWalk
from slam.eval.grid_metrics import grid_metrics
from slam.eval.metrics import AssociationScore, ate_rmse
from slam.eval.truth import score_ekf, score_slam
from slam.grid.mapping import GridMapper
from slam.landmarks.baseline_ekf import EkfObjectMap
from slam.landmarks.config import SlamConfig
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import (
    PlanarFrame,
    Pose2,
    observation_id,
    planar_observations,
    planar_pose,
)
from slam.landmarks.registration import keyframe_cloud

Key = TypeVar("Key", bound=Hashable)


@dataclass
class LandmarkWalk(Generic[Key]):
    """The backends after one walk, the EKF beside each, and the walk's truth."""

    slams: dict[Key, ObjectSlam]
    ekfs: dict[Key, EkfObjectMap]
    truth: dict[int, str | None]
    truth_xy: dict[str, NDArray[np.float64]]
    seats: list[str]
    true_poses: dict[float, Pose2] = field(default_factory=dict)
    odometry_poses: dict[float, Pose2] = field(default_factory=dict)

    def score(self, key: Key) -> AssociationScore:
        return score_slam(self.slams[key], self.truth, self.truth_xy, self.seats)

    def ekf_score(self, key: Key) -> AssociationScore:
        return score_ekf(self.ekfs[key], self.truth, self.truth_xy, self.seats,
                         self.slams[key].config.association.confirm_hits)

    def ate(self, key: Key) -> float:
        estimate = self.slams[key].trajectory()
        return ate_rmse(estimate, [(t, self.true_poses[t]) for t, _ in estimate])

    def odometry_ate(self, key: Key) -> float:
        times = self.slams[key].keyframe_times
        return ate_rmse([(t, self.odometry_poses[t]) for t in times],
                        [(t, self.true_poses[t]) for t in times])


def landmark_walk(venue: Venue, seed: int, backends: Mapping[Key, SlamConfig], *,
                  sim: SimConfig | None = None, walk_route: bool | None = None
                  ) -> LandmarkWalk[Key]:
    """One walk of the venue (its route too, when it has one), every frame fed to each
    backend and an EKF beside it; the backends finished."""
    walk = SimWalk(venue, sim or SimConfig(), CaneGeometry(), seed,
                   walk_route=bool(venue.route) if walk_route is None else walk_route)
    detector = SimulatedBackend(walk)
    slams = {key: ObjectSlam(config) for key, config in backends.items()}
    ekfs = {key: EkfObjectMap(seats_interchangeable=config.association
                              .seat_classes_interchangeable) for key, config in backends.items()}
    result = LandmarkWalk(slams, ekfs, {}, *object_positions(venue, walk.T_world_venue))
    for shot in walk.scripted_frames():
        detections = detector.detect(shot.image)
        for index, detection in enumerate(detections):
            result.truth[observation_id(shot.index, index)] = detection.true_object_id
        planar = planar_observations(project_all(detections, shot.image.depth,
                                                 shot.image.intrinsics, shot.t),
                                     shot.T_world_camera, shot.index)
        odometry = planar_pose(shot.T_world_camera)
        cloud = functools.cache(functools.partial(keyframe_cloud, shot.image.depth,
                                                  shot.image.intrinsics, shot.T_world_camera,
                                                  odometry[2]))
        for key, slam in slams.items():
            frame = PlanarFrame(shot.t, odometry, planar,
                                cloud=functools.partial(cloud, slam.config.place_recognition))
            slam.step(frame)
            ekfs[key].step(frame)
        result.true_poses[shot.t] = planar_pose(shot.true_T_world_camera)
        result.odometry_poses[shot.t] = odometry
    for slam in slams.values():
        slam.finish()
    return result


@dataclass
class GridScan:
    mapper: GridMapper
    metrics: dict[str, float]
    world_in_venue: Pose2


def grid_scan(venue: Venue, seed: int, *, cane: CaneGeometry | None = None,
              sim: SimConfig | None = None) -> GridScan:
    """The venue scanned from its start, every frame fused at its true pose."""
    walk = SimWalk(venue, sim or SimConfig(), cane or CaneGeometry(), seed)
    mapper = GridMapper(walk.intrinsics)
    for shot in walk.scripted_frames():
        mapper.step(shot.image.depth, shot.true_T_world_camera)
    gridmap = mapper.gridmap()
    metrics = grid_metrics(gridmap, rasterize_venue(venue, gridmap.resolution), walk.start)
    return GridScan(mapper, metrics, walk.start)
