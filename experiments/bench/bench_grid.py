"""Benchmark: fusing one 848×480 depth frame into the occupancy grid, on one core.

Budget (issue "Occupancy grid from depth"): p95 ≤ 10 ms. Prints median and p95 per frame over
a scan of room2 for strides 1–4 (Open3D's depth-to-cloud decimation), with the accuracy each
stride gives (occupied IoU and free precision against the ground truth, same frames), and the
time of a full rebuild from 500 keyframes.

    .venv/bin/python experiments/bench/bench_grid.py [--frames N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from sim.camera import SimCamera
from sim.groundtruth import rasterize_venue
from sim.kinematics import ScanMotion
from sim.scene import VenueScene
from sim.venues import load_venue
from slam.eval.grid_metrics import grid_metrics
from slam.grid.config import GridConfig
from slam.grid.mapping import GridMapper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--keyframes", type=int, default=500)
    args = parser.parse_args()
    pin_to_one_core()
    venue = load_venue("room2")
    camera = SimCamera(VenueScene(venue), rng=np.random.default_rng(0))
    scan = ScanMotion(venue.start.pose)
    times = np.linspace(0.0, scan.duration, args.frames)
    frames = [(camera.render(scan.camera_pose(float(t))).depth, scan.camera_pose(float(t)))
              for t in times]
    truth = rasterize_venue(venue, 0.05)
    print(f"{'stride':>6} {'points':>7} {'median ms':>10} {'p95 ms':>8} {'IoU':>6} "
          f"{'IoU strict':>10} {'free prec.':>10}")
    baseline = None
    for stride in (1, 2, 3, 4):
        mapper = GridMapper(camera.intrinsics, GridConfig(stride=stride))
        mapper.step(*frames[0])  # warm-up
        mapper = GridMapper(camera.intrinsics, GridConfig(stride=stride))
        samples = []
        points = 0
        for depth, pose in frames:
            start = time.perf_counter()
            result = mapper.step(depth, pose)
            samples.append((time.perf_counter() - start) * 1e3)
            if result.stats is not None:
                points = result.stats.obstacle_points + result.stats.floor_points
        metrics = grid_metrics(mapper.gridmap(), truth)
        median = float(np.median(samples))
        baseline = baseline or median
        print(f"{stride:>6} {points:>7} {median:>10.2f} {np.percentile(samples, 95):>8.2f} "
              f"{metrics['occupied_iou']:>6.3f} {metrics['occupied_iou_strict']:>10.3f} "
              f"{metrics['free_precision']:>10.4f}   ({median / baseline:.2f}× stride 1)")
    for spread in (False, True):
        # spread: the scans are laid 6 m apart in groups of 50, as keyframes along a walk
        # through ten rooms, so a loop closure that moves ten of them touches one room only.
        mapper = GridMapper(camera.intrinsics)
        for key in range(args.keyframes):
            depth, pose = frames[key % len(frames)]
            if spread:
                pose = pose.copy()
                pose[0, 3] += 6.0 * (key // 50)
            mapper.step(depth, pose, keyframe=key)
        kept = sum(k.nbytes for k in mapper.keyframes.values())
        start = time.perf_counter()
        mapper.rebuild(incremental=False)
        full = time.perf_counter() - start
        moved = {key: mapper.keyframes[key].T_world_camera.copy() for key in range(10)}
        for pose in moved.values():
            pose[0, 3] += 0.05
        start = time.perf_counter()
        mapper.rebuild(moved)
        partial = time.perf_counter() - start
        layout = "ten rooms" if spread else "one room"
        print(f"rebuild from {args.keyframes} keyframes in {layout} ({kept / 1e6:.1f} MB kept): "
              f"full {full * 1e3:.0f} ms; 10 keyframes moved, incremental "
              f"{partial * 1e3:.0f} ms ({partial / full:.2f}× full)")


if __name__ == "__main__":
    main()
