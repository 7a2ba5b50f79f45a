"""Benchmark: one step of the landmark backend (association + iSAM2 update) against the
number of keyframes and landmarks (budget: median ≤ 5 ms at 1,000 keyframes and 200
landmarks; p99 reported too), with the iSAM2 update alone as the baseline in the same run.

A walker circles a 160 × 100 m hall lined with 200 chairs once (about 1,030 steps), one
keyframe per step (0.4 m), and sees the chairs within 4 m (σ 5 cm), so the map grows to 200
landmarks at 1,000 keyframes; `--keyframes 1100` walks on past the start, where the lap
closes on the first chairs (map matching).

    .venv/bin/python experiments/bench/bench_slam.py [--keyframes N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from seatcane_common.transforms import between_pose2, compose_pose2
from slam.landmarks.config import OdometryNoise, SlamConfig
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import PlanarFrame, PlanarObservation

SIGMA_M = 0.05
A_M, B_M = 80.0, 50.0   # the walkway's half axes: one lap ≈ 414 m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keyframes", type=int, default=1000)
    args = parser.parse_args()
    pin_to_one_core()
    rng = np.random.default_rng(0)
    # 200 chairs beside the walkway, about 2 m apart.
    angles = np.linspace(0, 2 * math.pi, 200, endpoint=False)
    radius = 1.5 + rng.uniform(-0.3, 0.3, 200)
    chairs = np.column_stack([(A_M + radius) * np.cos(angles),
                              (B_M + radius) * np.sin(angles)])
    # The odometry here has no heading-rate bias (and the time stamps, 3 s apart, would make
    # a modelled one look enormous).
    slam = ObjectSlam(SlamConfig(odometry=OdometryNoise(yaw_bias_sigma_rad_per_s=0.0)))
    truth = (A_M, 0.0, math.pi / 2)
    odometry = truth
    times, isam_times = [], []
    for k in range(args.keyframes):
        theta = 0.4 * k / (0.5 * (A_M + B_M))    # ≈ 0.4 m per step along the ellipse
        nxt = (A_M * math.cos(theta + 0.01), B_M * math.sin(theta + 0.01))
        cur = (A_M * math.cos(theta), B_M * math.sin(theta))
        heading = math.atan2(nxt[1] - cur[1], nxt[0] - cur[0])
        new_truth = (cur[0], cur[1], heading)
        step = between_pose2(truth, new_truth)
        noisy = (step[0] * (1 + rng.normal(0, 0.01)), step[1] + rng.normal(0, 0.005),
                 step[2] + rng.normal(0, 0.003))
        odometry, truth = compose_pose2(odometry, noisy), new_truth
        observations: list[PlanarObservation] = []
        for index in np.flatnonzero(np.hypot(*(chairs - np.array(truth[:2])).T) < 4.0):
            local = between_pose2(truth, (float(chairs[index, 0]), float(chairs[index, 1]), 0.0))
            xy = np.array(local[:2]) + rng.normal(0, SIGMA_M, 2)
            observations.append(PlanarObservation("chair", xy, np.eye(2) * SIGMA_M**2, "seat",
                                                  observation_id=len(observations)))
        # One keyframe per step: the time jumps past the keyframe interval.
        frame = PlanarFrame(3.0 * k, odometry, observations)
        begin = time.perf_counter()
        slam.step(frame)
        times.append((time.perf_counter() - begin) * 1e3)
        isam_times.append(slam.graph.last_update_ms)
    for upto in sorted({n for n in (250, 500, args.keyframes) if n <= args.keyframes}):
        window = np.array(times[max(upto - 100, 0):upto])
        isam = np.array(isam_times[max(upto - 100, 0):upto])
        print(f"keyframes {upto:5d}: step median {np.median(window):.2f} ms, p99 "
              f"{np.percentile(window, 99):.2f} ms; iSAM2 update alone median "
              f"{np.median(isam):.2f} ms (ratio {np.median(window) / np.median(isam):.2f})")
    print(f"landmarks {len(slam.live_landmarks())}, keyframes {slam.stats.keyframes}, "
          f"associated {slam.stats.associated}, merged {slam.stats.merged}, rejected "
          f"{slam.stats.rejected}, loop closures {slam.stats.loop_closures} (budget: median ≤ 5 ms "
          "at 1,000 keyframes, 200 landmarks)")


if __name__ == "__main__":
    main()
