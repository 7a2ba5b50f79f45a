"""T265-like odometry drift and the IMU stream."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from seatcane_common.transforms import invert_transform, wrap_angle
from sim.config import ImuConfig, OdometryConfig
from sim.kinematics import CaneMount, ScanMotion
from sim.odometry import ImuSimulator, OdometrySimulator, OdometryStream

SPEED = 0.7
RATE = 200.0


def _open_walk(seed: int, config: OdometryConfig | None = None, legs: int = 12
               ) -> tuple[float, float, OdometrySimulator]:
    """Walk straight legs of 3–8 m with turns in place between; return error and distance."""
    path_rng = np.random.default_rng(1000 + seed)
    odometry = OdometrySimulator((2.0, 1.0, 0.5), config, rng=np.random.default_rng(seed))
    t, x, y, yaw = 0.0, 2.0, 1.0, 0.5
    dt = 1.0 / RATE
    sample = odometry.update(t, (x, y, yaw))
    for _ in range(legs):
        for _ in range(int(path_rng.uniform(3, 8) / SPEED / dt)):
            x, y, t = x + SPEED * dt * math.cos(yaw), y + SPEED * dt * math.sin(yaw), t + dt
            sample = odometry.update(t, (x, y, yaw))
        turn = path_rng.uniform(-1.5, 1.5)
        for _ in range(int(abs(turn) / math.radians(45) / dt)):
            yaw, t = yaw + math.copysign(math.radians(45), turn) * dt, t + dt
            sample = odometry.update(t, (x, y, yaw))
    error = math.dist(sample.pose[:2], sample.true_pose[:2])
    return error, odometry.distance_travelled, odometry


@functools.cache
def _default_walk(seed: int) -> tuple[float, float]:
    """A 12-leg walk with the default odometry: error and distance. Cached: the two drift
    tests share their long walks (same seeds, same draws)."""
    error, distance, _ = _open_walk(seed)
    return error, distance


def test_drift_is_about_one_percent_of_distance_travelled() -> None:
    ratios = np.array([e / d for e, d in (_default_walk(seed) for seed in range(20))])
    # "About 1 %" (PERF.md 1f: users report 25 cm per 25 m, 0.8 m per 50–60 m). 20 walks of
    # ~67 m: the median (1.2 % with these seeds) lies inside 0.6–1.6 %; single walks spread
    # from ~0.1 % to ~3.3 %.
    assert 0.006 < float(np.median(ratios)) < 0.016
    assert ratios.max() < 0.05


def test_drift_grows_with_distance_and_knobs_scale_it() -> None:
    short = np.mean([_open_walk(s, legs=3)[0] for s in range(10)])
    long = np.mean([_default_walk(s)[0] for s in range(10)])
    assert long > 2 * short
    quiet = OdometryConfig(scale_error_sigma=0, yaw_scale_error_sigma=0, yaw_bias_sigma_deg_s=0,
                           yaw_bias_walk_deg_s_per_sqrt_s=0, translation_noise_m_per_sqrt_m=0,
                           yaw_noise_deg_per_sqrt_s=0, tilt_noise_deg=0)
    error, distance, _ = _open_walk(0, quiet)
    assert error < 1e-9 * distance + 1e-9  # no error source, no drift


def test_stream_runs_at_200_hz_and_starts_without_error() -> None:
    scan = ScanMotion((1.0, 1.0, 0.3))
    odometry = OdometrySimulator(scan.pose(0.0), rng=np.random.default_rng(1))
    stream = OdometryStream(lambda t: (scan.pose(t), scan.cane(t)), odometry)
    first = stream.advance_to(0.0)
    assert len(first) == 1
    assert first[0].pose == pytest.approx(first[0].true_pose, abs=1e-12)
    samples = stream.advance_to(1.0)
    assert len(samples) == 200
    assert np.allclose(np.diff([s.t for s in samples]), 1 / 200.0)


def test_tilt_does_not_drift_and_world_frame_is_the_start() -> None:
    mount = CaneMount()
    scan = ScanMotion((3.0, 2.0, 1.0), mount=mount)
    odometry = OdometrySimulator(scan.pose(0.0), rng=np.random.default_rng(5), mount=mount)
    stream = OdometryStream(lambda t: (scan.pose(t), scan.cane(t)), odometry)
    stream.advance_to(scan.duration)
    last = stream.latest
    assert last is not None
    true_camera = odometry.true_camera_world(scan.pose(last.t), scan.cane(last.t))
    # Gravity direction in the camera frame: estimated vs true, within the 0.2° tilt noise (5σ).
    down_est = invert_transform(last.T_world_camera)[:3, :3] @ np.array([0, 0, -1.0])
    down_true = invert_transform(true_camera)[:3, :3] @ np.array([0, 0, -1.0])
    angle = math.degrees(math.acos(np.clip(down_est @ down_true, -1, 1)))
    assert angle < 1.0
    # A scan in place: the heading error stays small (about a degree after 400°).
    assert abs(math.degrees(wrap_angle(last.pose[2] - last.true_pose[2]))) < 3.0
    start_world = odometry.to_world(scan.pose(0.0))
    assert start_world == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_imu_measures_the_scan_turn_rate_and_gravity() -> None:
    scan = ScanMotion((1.0, 1.0, 0.0))
    imu = ImuSimulator(scan.camera_pose, rng=np.random.default_rng(3))
    samples = imu.samples(2.0, 4.0)
    gyros = np.array([s.gyro for s in samples if s.gyro is not None])
    accels = np.array([s.accel for s in samples if s.accel is not None])
    assert len(gyros) == 400 and len(accels) == 200
    # Turn rate about the world's vertical, seen in the camera frame: project on "up".
    rates = []
    for t, gyro in zip(np.arange(2.0, 4.0, 1 / 200.0), gyros, strict=True):
        up_in_camera = scan.camera_pose(float(t))[:3, :3].T @ np.array([0, 0, 1.0])
        rates.append(gyro @ up_in_camera)
    body_rate = (scan.turned(4.0) - scan.turned(2.0)) / 2.0
    # The hand's wobble adds to the body's turn; a noise-free IMU gives the camera's own rate.
    exact = ImuSimulator(scan.camera_pose, ImuConfig(gyro_noise_rad_s=0, gyro_bias_sigma_rad_s=0))
    true_rates = [exact.gyro(float(t)) @ (scan.camera_pose(float(t))[:3, :3].T @ [0, 0, 1.0])
                  for t in np.arange(2.0, 4.0, 1 / 200.0)]
    assert np.mean(true_rates) == pytest.approx(body_rate, abs=0.05)
    # Mean over 2 s: white noise 3 mrad/s/√400 plus a bias of 2 mrad/s (σ): 0.01 is > 4σ.
    assert np.mean(rates) == pytest.approx(np.mean(true_rates), abs=0.01)
    assert np.linalg.norm(accels.mean(axis=0)) == pytest.approx(9.81, abs=0.3)
