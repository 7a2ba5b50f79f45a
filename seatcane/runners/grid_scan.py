"""``seatcane slam grid``: a simulated venue's occupancy grid from the scan, with
ground-truth (or odometry) camera poses, measured against the venue's ground truth.

The grid issue asks that the grid be reachable with ground-truth poses on its own (``slam
run`` runs the landmark backend). The walk is the one ``slam run`` and ``demo`` see with the
same venue, seed and configuration (``sim.walk.SimWalk``); a frame is a keyframe (its scan
kept for rebuilds) when the landmark backend's keyframe policy (``config.slam.keyframes``)
says so.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from seatcane.config import SeatcaneConfig, resolve_simulation, simulation, write_config
from sim.groundtruth import rasterize_venue
from sim.venues import Venue
from sim.walk import SimWalk
from slam.eval.grid_metrics import grid_metrics
from slam.grid.map_io import save_png, save_ros_map
from slam.grid.mapping import GridMapper
from slam.landmarks.keyframes import needs_keyframe
from slam.landmarks.planar import Pose2, planar_pose


class PoseSource(StrEnum):
    TRUTH = "truth"
    ODOMETRY = "odometry"


@dataclass
class GridRun:
    venue: str
    seed: int
    poses: PoseSource
    world_in_venue: tuple[float, float, float]
    frames: int
    grid: dict[str, float]
    step_ms: dict[str, float]
    mapper: GridMapper
    # Each frame's time, the camera's true floor pose and the odometry's (the walk itself).
    walk_poses: list[tuple[float, Pose2, Pose2]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        stats = self.mapper.input_stats
        return {
            "venue": self.venue, "seed": self.seed, "poses": self.poses.value,
            "backend": "occupancy grid",
            "world_in_venue": list(self.world_in_venue), "frames": self.frames,
            "grid": self.grid, "step_ms": self.step_ms,
            "floor_height_m": self.mapper.floor.height,
            "skipped_frames": dict(stats.frames_skipped),
            "invalid_pixels": dict(stats.pixels_invalid),
        }


def run_grid_scan(venue: Venue, config: SeatcaneConfig, *,
                  poses: PoseSource = PoseSource.TRUTH, map_out: Path | None = None) -> GridRun:
    """Scan the venue by turning in place at its start and fuse every frame into a grid in
    the world frame (the start pose)."""
    walk = SimWalk(venue, simulation(config), config.cane, config.seed)
    mapper = GridMapper(walk.intrinsics, config.grid)
    policy = config.slam.keyframes
    step_times = []
    walk_poses = []
    keyframe: tuple[float, Pose2] | None = None
    for shot in walk.scripted_frames():
        pose = shot.true_T_world_camera if poses is PoseSource.TRUTH else shot.T_world_camera
        floor_pose = planar_pose(pose)
        if keyframe is None or needs_keyframe(keyframe[1], floor_pose, shot.t - keyframe[0],
                                              policy.distance_m, policy.angle_rad,
                                              policy.interval_s):
            keyframe = (shot.t, floor_pose)
            index: int | None = shot.index
        else:
            index = None
        begin = time.perf_counter()
        mapper.step(shot.image.depth, pose, keyframe=index)
        step_times.append((time.perf_counter() - begin) * 1e3)
        walk_poses.append((shot.t, planar_pose(shot.true_T_world_camera),
                           planar_pose(shot.T_world_camera)))
    gridmap = mapper.gridmap()
    metrics = grid_metrics(gridmap, rasterize_venue(venue, gridmap.resolution), walk.start)
    run = GridRun(venue.name, config.seed, poses, walk.start, walk.index, metrics,
                  {"p50": float(np.median(step_times)),
                   "p99": float(np.percentile(step_times, 99))}, mapper, walk_poses)
    if map_out is not None:
        run.files.extend(save_ros_map(gridmap, map_out))
        run.files.append(save_png(gridmap, map_out / "map.png"))
        write_config(resolve_simulation(config), map_out / "config.yaml")
        run.files.append(map_out / "config.yaml")
    return run

