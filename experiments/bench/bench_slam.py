"""Benchmark: one step of the landmark backend (association + iSAM2 update) against the
number of keyframes and landmarks (budget: median ≤ 5 ms at 1,000 keyframes and 200
landmarks; p99 reported too), with the iSAM2 update alone as the baseline in the same run.

A walker circles a 160 × 100 m hall lined with 200 chairs once (about 1,030 steps), one
keyframe per step (0.4 m), and sees the chairs within 4 m (σ 5 cm), so the map grows to 200
landmarks at 1,000 keyframes (``slam.datasets.hall``); `--keyframes 1100` walks on past the
start. The odometry has drifted some 12 m by then, along a row of evenly spaced chairs: the
return cannot be told by geometry from a return shifted by a few chairs, and no loop should
close (the landmarks that mix two chairs are counted: a false tie makes one).

The lap is replayed ``--replays`` times (3), each on a fresh backend: the walk and every
decision are the same each time (checked), so a step's least time over the replays is its
cost without the machine's noise, which here comes in bursts (the median alone varied
2.0-6.3 ms between identical single runs on this VM). Both are printed: the first replay's
figures as they came, and the least of the replays.

    .venv/bin/python experiments/bench/bench_slam.py [--keyframes N] [--replays N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from slam.datasets.hall import hall_lap, mixed_landmarks
from slam.landmarks.config import OdometryNoise, SlamConfig
from slam.landmarks.object_slam import ObjectSlam


def _lap(keyframes: int) -> tuple[ObjectSlam, np.ndarray, np.ndarray]:
    """One lap on a fresh backend: each step's time and its iSAM2 update's (ms)."""
    # The odometry here has no heading-rate bias (and the time stamps, 3 s apart, would make
    # a modelled one look enormous).
    slam = ObjectSlam(SlamConfig(odometry=OdometryNoise(yaw_bias_sigma_rad_per_s=0.0)))
    times, isam_times = [], []
    for frame in hall_lap(keyframes):
        begin = time.perf_counter()
        slam.step(frame)
        times.append((time.perf_counter() - begin) * 1e3)
        isam_times.append(slam.graph.last_update_ms)
    return slam, np.array(times), np.array(isam_times)


def _figures(label: str, times: np.ndarray, isam_times: np.ndarray, keyframes: int) -> None:
    for upto in sorted({n for n in (250, 500, keyframes) if n <= keyframes}):
        window = times[max(upto - 100, 0):upto]
        isam = isam_times[max(upto - 100, 0):upto]
        print(f"{label} keyframes {upto:5d}: step median {np.median(window):.2f} ms, p99 "
              f"{np.percentile(window, 99):.2f} ms, max {window.max():.2f} ms; iSAM2 update "
              f"alone median {np.median(isam):.2f} ms, p99 {np.percentile(isam, 99):.2f} ms "
              f"(step/update median ratio {np.median(window) / np.median(isam):.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keyframes", type=int, default=1000)
    parser.add_argument("--replays", type=int, default=3)
    args = parser.parse_args()
    pin_to_one_core()
    laps = [_lap(args.keyframes) for _ in range(max(args.replays, 1))]
    slam = laps[0][0]
    signature = [(lap.stats, len(lap.live_landmarks())) for lap, _, _ in laps]
    if any(other != signature[0] for other in signature[1:]):
        raise SystemExit("the replays differ: the walk or the backend is not deterministic")
    _figures("first replay:", laps[0][1], laps[0][2], args.keyframes)
    if len(laps) > 1:
        _figures(f"least of {len(laps)}: ", np.min([lap[1] for lap in laps], axis=0),
                 np.min([lap[2] for lap in laps], axis=0), args.keyframes)
    print(f"landmarks {len(slam.live_landmarks())}, keyframes {slam.stats.keyframes}, "
          f"associated {slam.stats.associated}, merged {slam.stats.merged}, rejected "
          f"{slam.stats.rejected}, loop closures {slam.stats.loop_closures}, landmarks mixing "
          f"two chairs {len(mixed_landmarks(slam))} (budget: median ≤ 5 ms at 1,000 "
          "keyframes, 200 landmarks)")


if __name__ == "__main__":
    main()
