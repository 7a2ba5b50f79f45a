"""Frames → the map: each frame's detections projected (``semantics``), levelled with the
odometry's camera pose and fed to the landmark backend (``slam.landmarks``); its depth fused
into the occupancy grid (``slam.grid``) while scanning, and at keyframes while walking.

Each observation is tagged with ``observation_id(frame, detection)``: the id of the
detection's index in its frame, so that a caller who knows more about a detection (the
simulator: the true object) can join it to the map without the map holding it.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from navigation.reactive import blocking_points
from seatcane.config import SeatcaneConfig
from seatcane.session.state import SessionFrame
from seatcane_common.cane import body_position
from seatcane_common.grid import CellState, GridMap
from seatcane_common.pinhole import PinholeLike
from seatcane_common.planes import FloorPlane
from seatcane_common.transforms import compose_pose2, invert_transform, pose2_to_transform
from semantics.config import RoleConfig
from semantics.detector import Detection
from semantics.projection import project_all
from semantics.roles import ClassRole, role_of
from slam.grid.depth_cloud import depth_to_world
from slam.grid.mapping import GridMapper
from slam.landmarks.departures import DepartureWatch, evidence
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import (
    PlanarFrame,
    PlanarObservation,
    Pose2,
    planar_observations,
    planar_pose,
    planar_view,
    rotation,
    transform_point,
)
from slam.landmarks.registration import keyframe_cloud

# The grid's "stood here" marks use every this many logged poses (ten a second: two a
# second is ample for a walking person).
STOOD_POSE_STRIDE = 5


def moved_to(observations: list[PlanarObservation], then: Pose2, now: Pose2
             ) -> list[PlanarObservation]:
    """Observations in the level frame of the odometry pose ``then`` re-expressed in that of
    ``now``, through the odometry between the two (a few frames: its drift is negligible)."""
    moved = []
    back = rotation(-now[2])
    turn = rotation(then[2] - now[2])
    for obs in observations:
        world = transform_point(then, obs.xy)
        xy = back @ (world - np.array(now[:2]))
        moved.append(dataclasses.replace(obs, xy=xy, covariance=turn @ obs.covariance @ turn.T))
    return moved


class Perception:
    """The landmark map and the occupancy grid, built from the session's frames."""

    def __init__(self, config: SeatcaneConfig, intrinsics: PinholeLike) -> None:
        self.config = config
        self.slam = ObjectSlam(config.slam)
        self.mapper = GridMapper(intrinsics, config.grid)
        self.departures = DepartureWatch(config.slam.departures)
        self.poses: list[tuple[float, Pose2]] = []   # the camera's floor pose per frame
        self._grid: GridMap | None = None
        self.bumped: list[tuple[float, float]] = []   # where the body was stopped (``bump``)

    def step(self, frame: SessionFrame, index: int, fuse_grid: bool) -> bool:
        """One frame (the session's ``index``-th) into the map; True when it became a
        keyframe. The grid takes the frame's depth when ``fuse_grid`` or at a keyframe."""
        semantics = self.config.semantics
        floor_z = self.mapper.floor.height
        observations = project_all(frame.detections, frame.depth, frame.intrinsics, frame.t,
                                   semantics.projection, roles=semantics.roles,
                                   floor=FloorPlane.from_pose(frame.T_world_camera, floor_z))
        planar = planar_observations(observations, frame.T_world_camera, index)
        odometry = planar_pose(frame.T_world_camera)
        for earlier in frame.earlier:
            seen = project_all(earlier.detections, earlier.depth, earlier.intrinsics,
                               earlier.t, semantics.projection, roles=semantics.roles,
                               floor=FloorPlane.from_pose(earlier.T_world_camera, floor_z))
            then = planar_observations(seen, earlier.T_world_camera,
                                       index - earlier.frames_ago)
            planar += moved_to(then, planar_pose(earlier.T_world_camera), odometry)
        cloud = functools.partial(keyframe_cloud, frame.depth, frame.intrinsics,
                                  frame.T_world_camera, odometry[2],
                                  self.config.slam.place_recognition) \
            if self.config.session.place_recognition_clouds else None
        keyframes = self.slam.graph.keyframes
        self.slam.step(PlanarFrame(frame.t, odometry, planar, cloud=cloud,
                                   gyro_yaw=frame.gyro_yaw,
                                   gyro_yaw_sigma_rad=frame.gyro_yaw_sigma_rad,
                                   view=planar_view(frame.intrinsics.width,
                                                    frame.intrinsics.fx,
                                                    semantics.projection.max_range_m)))
        new_keyframe = self.slam.graph.keyframes > keyframes
        if self.config.slam.departures.enabled:
            self._watch_people(frame, odometry)
        # Keyframe scans are not kept for rebuilds: a room-sized session closes no loop that
        # would move them, and keeping one costs 13 ms (voxel filter).
        if fuse_grid or new_keyframe:
            self.mapper.step(frame.depth, self.map_camera(frame))
            self._grid = None
        self.poses.append((frame.t, self.pose()))
        return new_keyframe

    def _watch_people(self, frame: SessionFrame, odometry: Pose2) -> None:
        """Forget the people the detector no longer finds in view where they were
        (``slam.landmarks.departures``). A landmark's place is in the map's frame; the depth
        is seen from the odometry's. A worker's detections are of earlier frames: the view
        judged is the one they were made on, each result one run of the detector."""
        now = self.pose()
        back = rotation(-now[2])
        floor_z = self.mapper.floor.height
        roles = self.config.semantics.roles
        views = [(seen.depth, seen.intrinsics, seen.T_world_camera,
                  _person_boxes(seen.detections, roles)) for seen in frame.earlier] \
            if frame.earlier else [(frame.depth, frame.intrinsics, frame.T_world_camera,
                                    _person_boxes(frame.detections, roles))]
        for landmark in self.slam.live_landmarks():
            if landmark.role != ClassRole.HUMAN.value:
                continue
            place = transform_point(odometry, back @ (landmark.mean - np.array(now[:2])))
            detected = self.slam.frame_index in landmark.frames
            for depth, intrinsics, pose, boxes in views:
                seen = evidence(place, floor_z, depth, intrinsics, pose,
                                self.config.slam.departures, boxes)
                if self.departures.update(frame.t, landmark, seen, frame.detector_ran,
                                          detected=detected):
                    break

    def pose(self) -> Pose2:
        """The camera's floor pose now, from the optimised keyframe and the odometry since."""
        keyframe, delta = self.slam.last_anchor
        return compose_pose2(self.slam.graph.pose(keyframe), delta)

    def grid(self) -> GridMap:
        """The occupancy grid, with the ground the user has stood on marked free (a camera on
        a cane cannot see the floor under its user, who stands in no obstacle): around the
        camera and around the body behind it (the planner's start is the body, a third of a
        metre back; a disc round the camera alone left it in no free space at a desk)."""
        if self._grid is None:
            cane = self.config.cane
            cameras = [pose for _, pose in self.poses[::STOOD_POSE_STRIDE]] + [self.pose()]
            stood = np.array([pose[:2] for pose in cameras]
                             + [body_position(pose[:2], pose[2], cane) for pose in cameras])
            grid = self.mapper.gridmap().stood_on(stood, self.config.session.stood_radius_m)
            if self.bumped:
                states = grid.states.copy()
                states[grid.near(np.array(self.bumped), self.config.session.bump_radius_m)] = \
                    CellState.OCCUPIED
                grid = GridMap(states, grid.resolution, grid.origin)
            self._grid = grid
        return self._grid

    def bump(self, point: tuple[float, float]) -> None:
        """Something stands at ``point`` that the camera did not map (the body, told to
        walk, made no way: what it presses against is below or beside the camera's view, or
        the ground stood on was marked free over it): an obstacle in the grid from now on."""
        self.bumped.append((float(point[0]), float(point[1])))
        self._grid = None

    def map_camera(self, frame: SessionFrame) -> NDArray[np.float64]:
        """The frame's camera pose in the map's frame (call after :meth:`step` took it): the
        odometry's, moved by what the landmark map has corrected of it so far — the pose
        now against the odometry's, a turn about the vertical and a shift.

        The grid is fused, and the depth ahead read, at this pose, so that the grid, the
        landmarks and the user's pose (all three guide the walk) share one frame. Fused at
        the odometry's, the grid drifted from the other two as the walk went on: in café
        choice trial r12, after 15 m walked looking for a seat, the odometry was 0.4 m and
        9° off (the landmark map's pose 0.08 m at worst), the grid 0.75 m off the truth by
        the wall chairs while their landmarks were 0.05 m off, and the wall behind them
        missed their anchor rays."""
        odometry = pose2_to_transform(*planar_pose(frame.T_world_camera))
        correction = pose2_to_transform(*self.pose()) @ invert_transform(odometry)
        return np.asarray(correction @ frame.T_world_camera, dtype=np.float64)

    def fuse(self, frame: SessionFrame) -> None:
        """Take this frame's depth into the grid now (an obstacle that appeared while the
        user walked, which the keyframes alone would take in late)."""
        self.mapper.step(frame.depth, self.map_camera(frame))
        self._grid = None

    def obstacle_ahead(self, frame: SessionFrame, body: Pose2,
                       ignore: tuple[tuple[float, float], float] | None = None) -> int:
        """The frame's points in the corridor the body walks into next that the map does
        not have (``navigation.reactive``); ``ignore``: the goal seat's surroundings."""
        nav = self.config.navigation
        points = depth_to_world(frame.depth, frame.intrinsics, self.map_camera(frame),
                                depth_max=self.config.grid.depth_max_m,
                                stride=self.config.grid.stride)
        if points is None:
            return 0
        return blocking_points(points, self.mapper.floor.height, body, nav.body_radius_m,
                               self.grid(), nav.reactive, ignore)

    def forget_grid(self) -> None:
        """Derive the grid afresh at the next :meth:`grid` (the user has moved on)."""
        self._grid = None


def _person_boxes(detections: Sequence[Detection], roles: RoleConfig
                  ) -> tuple[tuple[float, float, float, float], ...]:
    """The image boxes of the frame's person detections, projected or not: where the
    detector found someone, a person landmark is not missed (a standing person close by is
    cut by the image's top and gives no observation, yet is plainly there)."""
    boxes = []
    for detection in detections:
        if role_of(detection.cls, roles) is ClassRole.HUMAN:
            x1, y1, x2, y2 = detection.box
            boxes.append((float(x1), float(y1), float(x2), float(y2)))
    return tuple(boxes)
