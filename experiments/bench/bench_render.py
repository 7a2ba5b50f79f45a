"""Benchmark: rendering one 848×480 frame of the simulated D455 on one core.

Budget (issue "Foundation and the simulator"): median ≤ 25 ms on one core here. Prints the
median and p95 over the frames of a scan in each venue, for the hybrid renderer (the default:
room analytically, objects ray cast) with and without the colour image, and the ratio to the
reference renderer (every pixel ray cast by Open3D) measured in the same run.

    .venv/bin/python experiments/bench/bench_render.py [--frames N] [--venues room2,cafe]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from sim.camera import SimCamera
from sim.config import CameraConfig, RenderMode
from sim.kinematics import ScanMotion
from sim.scene import VenueScene
from sim.venues import load_venue


def _time(camera: SimCamera, poses: list[np.ndarray]) -> np.ndarray:
    camera.render(poses[0])  # warm-up: first-touch allocations
    times = []
    for pose in poses:
        start = time.perf_counter()
        camera.render(pose)
        times.append(time.perf_counter() - start)
    return np.array(times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--venues", default="room1,room2,room3,cafe,floor")
    args = parser.parse_args()
    pin_to_one_core()
    print(f"{'venue':<8} {'renderer':<22} {'median ms':>10} {'p95 ms':>8} {'× reference':>12}")
    for name in args.venues.split(","):
        venue = load_venue(name)
        scene = VenueScene(venue)
        scan = ScanMotion(venue.start.pose)
        poses = [scan.camera_pose(float(t))
                 for t in np.linspace(0.0, scan.duration, args.frames)]
        setups = {
            "reference (ray cast)": CameraConfig(renderer=RenderMode.RAYCAST),
            "hybrid, depth+labels": CameraConfig(render_color=False),
            "hybrid, +colour": CameraConfig(),
        }
        results = {label: _time(SimCamera(scene, config, np.random.default_rng(0), nthreads=1),
                                poses) for label, config in setups.items()}
        reference = float(np.median(results["reference (ray cast)"]))
        for label, times in results.items():
            median = float(np.median(times))
            print(f"{name:<8} {label:<22} {median:>10.1f} {np.percentile(times, 95):>8.1f} "
                  f"{median / reference:>12.2f}")


if __name__ == "__main__":
    main()
