"""Benchmark: one step of the landmark backend (association + iSAM2 update) against the
number of keyframes and landmarks (budget: median ≤ 5 ms at 1,000 keyframes and 200
landmarks; p99 reported too), with the iSAM2 update alone as the baseline in the same run.

A walker circles a 160 × 100 m hall lined with 200 chairs once (about 1,030 steps), one
keyframe per step (0.4 m), and sees the chairs within 4 m (σ 5 cm), so the map grows to 200
landmarks at 1,000 keyframes (``slam.datasets.hall``); `--keyframes 1100` walks on past the
start. The odometry has drifted some 12 m by then, along a row of evenly spaced chairs: the
return cannot be told by geometry from a return shifted by a few chairs, and no loop should
close (the landmarks that mix two chairs are counted: a false tie makes one).

    .venv/bin/python experiments/bench/bench_slam.py [--keyframes N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from slam.datasets.hall import hall_lap, mixed_landmarks
from slam.landmarks.config import OdometryNoise, SlamConfig
from slam.landmarks.object_slam import ObjectSlam


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keyframes", type=int, default=1000)
    args = parser.parse_args()
    pin_to_one_core()
    # The odometry here has no heading-rate bias (and the time stamps, 3 s apart, would make
    # a modelled one look enormous).
    slam = ObjectSlam(SlamConfig(odometry=OdometryNoise(yaw_bias_sigma_rad_per_s=0.0)))
    times, isam_times = [], []
    for frame in hall_lap(args.keyframes):
        begin = time.perf_counter()
        slam.step(frame)
        times.append((time.perf_counter() - begin) * 1e3)
        isam_times.append(slam.graph.last_update_ms)
    for upto in sorted({n for n in (250, 500, args.keyframes) if n <= args.keyframes}):
        window = np.array(times[max(upto - 100, 0):upto])
        isam = np.array(isam_times[max(upto - 100, 0):upto])
        print(f"keyframes {upto:5d}: step median {np.median(window):.2f} ms, p99 "
              f"{np.percentile(window, 99):.2f} ms, max {window.max():.2f} ms; iSAM2 update "
              f"alone median {np.median(isam):.2f} ms, p99 {np.percentile(isam, 99):.2f} ms "
              f"(step/update median ratio {np.median(window) / np.median(isam):.2f})")
    print(f"landmarks {len(slam.live_landmarks())}, keyframes {slam.stats.keyframes}, "
          f"associated {slam.stats.associated}, merged {slam.stats.merged}, rejected "
          f"{slam.stats.rejected}, loop closures {slam.stats.loop_closures}, landmarks mixing "
          f"two chairs {len(mixed_landmarks(slam))} (budget: median ≤ 5 ms at 1,000 "
          "keyframes, 200 landmarks)")


if __name__ == "__main__":
    main()
