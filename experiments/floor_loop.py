"""The floor-loop figures of the SLAM issue: ATE with and without loop closure on the
generated floor (floor:size=3,seed=1), the corridor loop walked after the scan, with an
odometry whose heading drifts like RGB-D odometry without an IMU (the backend told so: the
studies' ``RgbdOdometryProfile``).

    .venv/bin/python -m experiments.floor_loop [--seeds 0,1,3] [--scale-sigma 0.005]

The test (tests/slam/test_landmark_slam.py) runs seed 0; this prints every seed asked for.
"""

from __future__ import annotations

import argparse

from experiments.studies.config import RgbdOdometryProfile
from seatcane.config import SeatcaneConfig, with_simulation
from seatcane.runners.slam_walk import SlamRun, run_slam_variants
from sim.config import SimConfig
from sim.venues import load_venue
from slam.landmarks.config import LoopClosureConfig, SlamConfig

FLOOR = "floor:size=3,seed=1"


def floor_loop_runs(seed: int, profile: RgbdOdometryProfile | None = None,
                    venue: str = FLOOR) -> dict[bool, SlamRun]:
    """The floor's loop walked once on one seed, with and without loop closure (one walk,
    both backends on its frames), the odometry drifting as ``profile`` says."""
    profile = profile or RgbdOdometryProfile()
    config = with_simulation(SeatcaneConfig(seed=seed), SimConfig(odometry=profile.simulated()))
    return run_slam_variants(load_venue(venue), config, {enabled: SlamConfig(
        odometry=profile.backend(), loop_closure=LoopClosureConfig(enabled=enabled))
        for enabled in (True, False)})


def main() -> None:
    default = RgbdOdometryProfile()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,3")
    parser.add_argument("--scale-sigma", type=float, default=default.scale_sigma)
    parser.add_argument("--yaw-bias-deg-s", type=float, default=default.yaw_bias_deg_s)
    args = parser.parse_args()
    profile = default.model_copy(update={"scale_sigma": args.scale_sigma,
                                         "yaw_bias_deg_s": args.yaw_bias_deg_s})
    for seed in (int(s) for s in args.seeds.split(",")):
        runs = floor_loop_runs(seed, profile)
        ate = {enabled: float(run.ours["ate_rmse_m"]) for enabled, run in runs.items()}
        odometry_ate = runs[True].odometry_ate_rmse_m
        print(f"seed {seed}: ATE {ate[True]:.3f} m with loop closure, {ate[False]:.3f} m "
              f"without (ratio {ate[True] / ate[False]:.2f}); odometry alone {odometry_ate:.3f} m")


if __name__ == "__main__":
    main()
