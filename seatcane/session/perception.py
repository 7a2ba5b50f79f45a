"""Frames → the map: each frame's detections projected (``semantics``), levelled with the
odometry's camera pose and fed to the landmark backend (``slam.landmarks``); its depth fused
into the occupancy grid (``slam.grid``) while scanning, and at keyframes while walking.

Each observation is tagged with ``observation_id(frame, detection)``: the id of the
detection's index in its frame, so that a caller who knows more about a detection (the
simulator: the true object) can join it to the map without the map holding it.
"""

from __future__ import annotations

import functools

import numpy as np

from seatcane.config import SeatcaneConfig
from seatcane.session.state import SessionFrame
from seatcane_common.grid import GridMap
from seatcane_common.pinhole import PinholeLike
from seatcane_common.transforms import compose_pose2
from semantics.projection import project_all
from slam.grid.mapping import GridMapper
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.place_recognition import keyframe_cloud
from slam.landmarks.planar import PlanarFrame, Pose2, planar_observations, planar_pose

# The grid's "stood here" marks use every this many logged poses (ten a second: two a
# second is ample for a walking person).
STOOD_POSE_STRIDE = 5


class Perception:
    """The landmark map and the occupancy grid, built from the session's frames."""

    def __init__(self, config: SeatcaneConfig, intrinsics: PinholeLike) -> None:
        self.config = config
        self.slam = ObjectSlam(config.slam)
        self.mapper = GridMapper(intrinsics, config.grid)
        self.poses: list[tuple[float, Pose2]] = []   # the camera's floor pose per frame
        self._grid: GridMap | None = None

    def step(self, frame: SessionFrame, index: int, fuse_grid: bool) -> bool:
        """One frame (the session's ``index``-th) into the map; True when it became a
        keyframe. The grid takes the frame's depth when ``fuse_grid`` or at a keyframe."""
        semantics = self.config.semantics
        observations = project_all(frame.detections, frame.depth, frame.intrinsics, frame.t,
                                   semantics.projection, roles=semantics.roles)
        planar = planar_observations(observations, frame.T_world_camera, index)
        odometry = planar_pose(frame.T_world_camera)
        cloud = functools.partial(keyframe_cloud, frame.depth, frame.intrinsics,
                                  frame.T_world_camera, odometry[2],
                                  self.config.slam.place_recognition) \
            if self.config.session.place_recognition_clouds else None
        keyframes = self.slam.graph.keyframes
        self.slam.step(PlanarFrame(frame.t, odometry, planar, cloud=cloud,
                                   gyro_yaw=frame.gyro_yaw,
                                   gyro_yaw_sigma_rad=frame.gyro_yaw_sigma_rad))
        new_keyframe = self.slam.graph.keyframes > keyframes
        # Keyframe scans are not kept for rebuilds: a room-sized session closes no loop that
        # would move them, and keeping one costs 13 ms (voxel filter).
        if fuse_grid or new_keyframe:
            self.mapper.step(frame.depth, frame.T_world_camera)
            self._grid = None
        self.poses.append((frame.t, self.pose()))
        return new_keyframe

    def pose(self) -> Pose2:
        """The camera's floor pose now, from the optimised keyframe and the odometry since."""
        keyframe, delta = self.slam.last_anchor
        return compose_pose2(self.slam.graph.pose(keyframe), delta)

    def grid(self) -> GridMap:
        """The occupancy grid, with the ground the user has stood on marked free (a camera on
        a cane cannot see the floor under its user, who stands in no obstacle)."""
        if self._grid is None:
            stood = np.array([pose[:2] for _, pose in self.poses[::STOOD_POSE_STRIDE]]
                             + [self.pose()[:2]])
            self._grid = self.mapper.gridmap().stood_on(stood,
                                                        self.config.session.stood_radius_m)
        return self._grid

    def forget_grid(self) -> None:
        """Derive the grid afresh at the next :meth:`grid` (the user has moved on)."""
        self._grid = None
