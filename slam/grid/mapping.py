"""The grid mapper: one ``step()`` per depth frame; keyframe scans kept for rebuilds.

It takes camera poses from whoever provides them (ground truth, odometry, the factor graph):
it never estimates poses. After a loop closure moves keyframe poses, :meth:`GridMapper.rebuild`
re-fuses the stored keyframe scans; only the part of the grid the moved keyframes touch is
recomputed, which gives exactly the grid a fusion from scratch would (cells are independent).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seatcane_common.grid import GridMap
from seatcane_common.open3d_loader import o3d
from seatcane_common.pinhole import PinholeLike
from slam.errors import SlamError
from slam.grid.config import GridConfig
from slam.grid.depth_cloud import InputStats, depth_to_world, valid_pose
from slam.grid.floor import FloorEstimator, heights_above
from slam.grid.occupancy import ClassifiedScan, OccupancyGrid, ScanStats, classify

logger = logging.getLogger(__name__)

# Keyframe points are stored as int16 millimetres in the camera frame (±32 m, 6 bytes a point).
_MM = 1000.0


@dataclass
class KeyframeScan:
    """A keyframe's depth, compactly: voxel-downsampled camera-frame points."""

    key: int
    points_mm: NDArray[np.int16]       # N×3, camera frame
    T_world_camera: NDArray[np.float64]
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # at T_world_camera
    # The floor plane this frame saw (``grid.frame_floor``), in the camera frame (unit normal,
    # offset: n·p + d = 0), so that it moves with the keyframe when a rebuild moves it; None
    # when the frame saw no floor.
    floor_camera: tuple[NDArray[np.float64], float] | None = None

    def move(self, T_world_camera: NDArray[np.floating]) -> None:  # noqa: N803
        self.T_world_camera = np.asarray(T_world_camera, dtype=np.float64)
        self.bounds = _pose_bounds(self, self.T_world_camera)

    def world_points(self, T_world_camera: NDArray[np.float64] | None = None  # noqa: N803
                     ) -> NDArray[np.float32]:
        pose = self.T_world_camera if T_world_camera is None else T_world_camera
        points = self.points_mm.astype(np.float32) / np.float32(_MM)
        return (points @ pose[:3, :3].T.astype(np.float32) + pose[:3, 3].astype(np.float32))

    def floor_plane(self, T_world_camera: NDArray[np.float64] | None = None  # noqa: N803
                    ) -> tuple[NDArray[np.float64], float] | None:
        """The frame's floor plane in the world, at the keyframe's pose (or the one given)."""
        if self.floor_camera is None:
            return None
        pose = self.T_world_camera if T_world_camera is None else T_world_camera
        normal = pose[:3, :3] @ self.floor_camera[0]
        return normal, float(self.floor_camera[1] - normal @ pose[:3, 3])

    @property
    def nbytes(self) -> int:
        return int(self.points_mm.nbytes)


@dataclass(frozen=True)
class StepResult:
    fused: bool
    floor_z: float
    stats: ScanStats | None = None


class GridMapper:
    """Depth frames + camera poses → occupancy grid."""

    def __init__(self, intrinsics: PinholeLike, config: GridConfig | None = None) -> None:
        self.config = config or GridConfig()
        self.intrinsics = intrinsics
        self.grid = OccupancyGrid(self.config)
        # The keyframe scans alone, kept fused as they arrive: what a rebuild starts from. The
        # live grid also holds every other frame; after a rebuild it restarts from this one
        # (the other frames were fused at poses the loop closure has just corrected).
        self.keyframe_grid = OccupancyGrid(self.config)
        self.floor = FloorEstimator(self.config)
        self.keyframes: dict[int, KeyframeScan] = {}
        self.input_stats = InputStats()

    def step(self, depth: NDArray[np.floating], T_world_camera: NDArray[np.floating],  # noqa: N803
             keyframe: int | None = None) -> StepResult:
        """Fuse one depth frame seen from ``T_world_camera`` (optical frame). With a keyframe
        key, its scan is also kept for rebuilds."""
        points = depth_to_world(depth, self.intrinsics, T_world_camera,
                                depth_max=self.config.depth_max_m, stride=self.config.stride,
                                stats=self.input_stats)
        if points is None:
            return StepResult(False, self.floor.height)
        pose = np.asarray(T_world_camera, dtype=np.float64)
        floor_z = self.floor.update(points, pose[:2, 3])
        plane = self.floor.frame_plane if self.config.frame_floor else None
        stats = self.grid.integrate(self._classify(points, pose, floor_z, plane))
        if keyframe is not None:
            self._keep(keyframe, points, pose, plane)
        return StepResult(True, floor_z, stats)

    def _classify(self, points: NDArray[np.float32], pose: NDArray[np.float64],
                  floor_z: float, plane: tuple[NDArray[np.float64], float] | None
                  ) -> ClassifiedScan:
        if plane is not None:
            # Heights above the floor this frame sees, not above the map's level floor: a
            # degree of the pose's tilt (gravity's error, a mocap's calibration) would lift
            # the far floor into the obstacle band.
            points = points.copy()
            points[:, 2] = floor_z + heights_above(points, plane)
        return classify(points, pose[:2, 3], floor_z, self.config, camera_z=float(pose[2, 3]))

    def _keep(self, key: int, points: NDArray[np.float32], pose: NDArray[np.float64],
              plane: tuple[NDArray[np.float64], float] | None) -> None:
        cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(np.ascontiguousarray(points)))
        down = cloud.voxel_down_sample(self.config.keyframe_voxel_m).point.positions.numpy()
        camera = (down - pose[:3, 3]) @ pose[:3, :3]  # world → camera: Rᵀ(p − t)
        floor_camera = None
        if plane is not None:  # n_c = Rᵀ n_w, d_c = d_w + n_w · t
            floor_camera = (pose[:3, :3].T @ plane[0], float(plane[1] + plane[0] @ pose[:3, 3]))
        keyframe = KeyframeScan(key, np.round(camera * _MM).astype(np.int16), pose,
                                floor_camera=floor_camera)
        keyframe.move(pose)
        self.keyframes[key] = keyframe
        self.keyframe_grid.integrate(self._scan(keyframe, pose))

    def _scan(self, keyframe: KeyframeScan, pose: NDArray[np.float64]) -> ClassifiedScan:
        """A kept keyframe's scan at ``pose``, above its own floor plane (moved with it)."""
        return self._classify(keyframe.world_points(pose), pose, self.floor.height,
                              keyframe.floor_plane(pose))

    def rebuild(self, poses: Mapping[int, NDArray[np.floating]] | None = None,
                incremental: bool = True) -> set[int]:
        """Re-fuse the keyframe scans with new poses (keys not given keep theirs); return the
        keys that moved. With ``incremental``, only the cells the moved keyframes touch (at
        their old or new pose) are recomputed."""
        poses = dict(poses or {})
        for key, pose in poses.items():
            if key not in self.keyframes:
                raise SlamError(f"no keyframe {key} to move")
            if not valid_pose(pose):
                raise SlamError(f"pose of keyframe {key} is not a finite rigid transform")
        moved = {key for key, pose in poses.items()
                 if not np.allclose(pose, self.keyframes[key].T_world_camera, atol=1e-9)}
        old_bounds = [self.keyframes[k].bounds for k in moved]
        for key in moved:
            self.keyframes[key].move(poses[key])
        if not incremental:
            self.keyframe_grid = OccupancyGrid(self.config)
            for keyframe in self.keyframes.values():
                self.keyframe_grid.integrate(self._scan(keyframe, keyframe.T_world_camera))
            self.grid = self.keyframe_grid.copy()
            return moved
        if not moved:
            return moved
        new_bounds = [self.keyframes[k].bounds for k in moved]
        boxes = np.array(old_bounds + new_bounds)
        res = self.grid.resolution
        # The window the moved keyframes touch, at their old or their new pose, plus the
        # few centimetres the carving may reach past a scan's points.
        margin = 2 * res
        x0, y0 = boxes[:, 0].min() - margin, boxes[:, 1].min() - margin
        x1, y1 = boxes[:, 2].max() + margin, boxes[:, 3].max() + margin
        rows = slice(int(np.floor(y0 / res)), int(np.floor(y1 / res)) + 1)
        cols = slice(int(np.floor(x0 / res)), int(np.floor(x1 / res)) + 1)
        window = OccupancyGrid(self.config)
        for keyframe in self.keyframes.values():
            kx0, ky0, kx1, ky1 = keyframe.bounds
            if kx1 + margin < x0 or kx0 - margin > x1 or ky1 + margin < y0 or \
                    ky0 - margin > y1:
                continue  # this keyframe never touches the window
            window.integrate(self._scan(keyframe, keyframe.T_world_camera))
        self.keyframe_grid.copy_window(window, rows, cols)
        self.grid = self.keyframe_grid.copy()
        return moved

    def gridmap(self) -> GridMap:
        return self.grid.to_gridmap()


def _pose_bounds(keyframe: KeyframeScan, pose: NDArray[np.float64]
                 ) -> tuple[float, float, float, float]:
    """(min_x, min_y, max_x, max_y) of a keyframe's points and camera at a pose."""
    xy = keyframe.world_points(pose)[:, :2]
    low = np.minimum(xy.min(axis=0), pose[:2, 3]) if len(xy) else pose[:2, 3]
    high = np.maximum(xy.max(axis=0), pose[:2, 3]) if len(xy) else pose[:2, 3]
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))
