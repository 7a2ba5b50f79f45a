"""The floor-loop figures of the SLAM issue: ATE with and without loop closure on the
generated floor (floor:size=3,seed=1), the corridor loop walked after the scan, with an
odometry whose heading drifts like RGB-D odometry without an IMU (the backend told so).

    .venv/bin/python -m experiments.floor_loop [--seeds 0,1,3] [--scale-sigma 0.005]

The test (tests/slam/test_landmark_slam.py) runs seed 0; this prints every seed asked for.
"""

from __future__ import annotations

import argparse
import math

from seatcane.slam_run import run_slam_variants
from sim.config import OdometryConfig
from sim.venues import load_venue
from slam.backend_config import BackendConfig, LoopClosureConfig, OdometryNoise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,3")
    parser.add_argument("--scale-sigma", type=float, default=0.005)
    parser.add_argument("--yaw-bias-deg-s", type=float, default=0.3)
    args = parser.parse_args()
    venue = load_venue("floor:size=3,seed=1")
    odometry = OdometryConfig(yaw_bias_sigma_deg_s=args.yaw_bias_deg_s,
                              scale_error_sigma=args.scale_sigma)
    noise = OdometryNoise(translation_sigma_per_m=0.04, yaw_sigma_rad_per_s=math.radians(0.5),
                          yaw_bias_sigma_rad_per_s=math.radians(args.yaw_bias_deg_s))
    for seed in (int(s) for s in args.seeds.split(",")):
        runs = run_slam_variants(venue, {enabled: BackendConfig(
            odometry=noise, loop_closure=LoopClosureConfig(enabled=enabled))
            for enabled in (True, False)}, seed=seed, odometry=odometry)
        ate = {enabled: float(run.ours["ate_rmse_m"]) for enabled, run in runs.items()}
        odometry_ate = float(runs[True].baseline_ekf["ate_rmse_m"])
        print(f"seed {seed}: ATE {ate[True]:.3f} m with loop closure, {ate[False]:.3f} m "
              f"without (ratio {ate[True] / ate[False]:.2f}); odometry alone {odometry_ate:.3f} m")


if __name__ == "__main__":
    main()
