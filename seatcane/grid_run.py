"""Map a simulated venue's occupancy grid from the scan, with ground-truth (or odometry)
camera poses, and measure it against the venue's ground truth.

This is ``seatcane slam grid``: the grid issue asks that the grid be reachable with
ground-truth poses on its own (``slam run`` runs the landmark backend).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from seatcane_common.transforms import invert_transform, pose2_to_transform
from sim.camera import SimCamera
from sim.config import CameraConfig, CaneConfig, OdometryConfig, ScanConfig
from sim.geometry import VenueScene
from sim.groundtruth import rasterize_venue
from sim.kinematics import CaneMount, ScanMotion
from sim.odometry import OdometrySimulator, OdometryStream
from sim.venues import Venue
from slam.config import GridConfig
from slam.grid_metrics import grid_metrics
from slam.map_io import save_png, save_ros_map
from slam.mapping import GridMapper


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


def run_grid_scan(venue: Venue, *, seed: int = 0, poses: PoseSource = PoseSource.TRUTH,
                  frame_rate_hz: float = 10.0, camera: CameraConfig | None = None,
                  cane: CaneConfig | None = None, scan: ScanConfig | None = None,
                  grid: GridConfig | None = None, odometry: OdometryConfig | None = None,
                  map_out: Path | None = None) -> GridRun:
    """Scan the venue by turning in place at its start and fuse every frame into a grid in
    the world frame (the start pose); one frame in five is a keyframe."""
    rng = np.random.default_rng(seed)
    start = venue.start.sample(rng)
    mount = CaneMount(cane)
    motion = ScanMotion(start, scan, mount, phase=float(rng.uniform(0, 2 * math.pi)))
    sim_camera = SimCamera(VenueScene(venue), camera or CameraConfig(render_color=False),
                           np.random.default_rng(rng.integers(1 << 32)))
    simulator = OdometrySimulator(start, odometry, np.random.default_rng(rng.integers(1 << 32)),
                                  mount)
    stream = OdometryStream(lambda t: (motion.pose(t), motion.cane(t)), simulator)
    T_world_venue = invert_transform(pose2_to_transform(*start))  # noqa: N806
    mapper = GridMapper(sim_camera.intrinsics, grid)
    step_times = []
    times = np.arange(0.0, motion.duration, 1.0 / frame_rate_hz)
    for index, t in enumerate(times):
        T_venue_camera = motion.camera_pose(float(t))  # noqa: N806
        image = sim_camera.render(T_venue_camera, float(t))
        if poses is PoseSource.TRUTH:
            pose = T_world_venue @ T_venue_camera
        else:
            stream.advance_to(float(t))
            assert stream.latest is not None
            pose = stream.latest.T_world_camera
        begin = time.perf_counter()
        mapper.step(image.depth, pose, keyframe=index if index % 5 == 0 else None)
        step_times.append((time.perf_counter() - begin) * 1e3)
    gridmap = mapper.gridmap()
    metrics = grid_metrics(gridmap, rasterize_venue(venue, gridmap.resolution), start)
    run = GridRun(venue.name, seed, poses, start, len(times), metrics,
                  {"p50": float(np.median(step_times)),
                   "p99": float(np.percentile(step_times, 99))}, mapper)
    if map_out is not None:
        run.files.extend(save_ros_map(gridmap, map_out))
        run.files.append(save_png(gridmap, map_out / "map.png"))
    return run
