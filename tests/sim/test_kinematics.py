"""Cane camera pose and the scan motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane_common.cane import CaneGeometry
from sim.config import CaneMotionConfig, ScanConfig
from sim.kinematics import CaneMount, CaneState, ScanMotion


def test_camera_sits_at_the_grip_pitched_down() -> None:
    mount = CaneMount(CaneGeometry(pitch_deg=30.0, mount_height_m=0.9))
    pose = mount.camera_pose((1.0, 2.0, math.pi / 2))
    assert pose[2, 3] == pytest.approx(0.9)
    optical_z = pose[:3, 2]  # where the camera looks, in the venue frame
    assert math.degrees(math.asin(-optical_z[2])) == pytest.approx(30.0)
    assert math.degrees(math.atan2(optical_z[1], optical_z[0])) == pytest.approx(90.0)
    optical_x = pose[:3, 0]  # image right = the user's right when not rolled
    assert optical_x == pytest.approx(np.array([1.0, 0.0, 0.0]), abs=1e-12)
    # In front of the body and in the right hand.
    assert pose[1, 3] > 2.0 and pose[0, 3] > 1.0
    rotation = pose[:3, :3]
    assert rotation.T @ rotation == pytest.approx(np.eye(3), abs=1e-12)


def test_sweep_and_roll_change_the_camera_not_the_hand() -> None:
    mount = CaneMount()
    still = mount.camera_pose((0.0, 0.0, 0.0))
    swept = mount.camera_pose((0.0, 0.0, 0.0), CaneState(sweep=0.3, roll=0.2))
    assert swept[:3, 3] == pytest.approx(still[:3, 3])
    forward = swept[:3, 2]
    assert math.atan2(forward[1], forward[0]) == pytest.approx(0.3, abs=1e-9)
    walking = [mount.walking_cane(t) for t in np.linspace(0, 2, 200)]
    amplitude = math.radians(CaneMotionConfig().sweep_amplitude_deg)
    assert max(c.sweep for c in walking) == pytest.approx(amplitude, rel=0.02)


def test_scan_turns_in_place_with_varying_rate() -> None:
    config = ScanConfig(turn_rate_deg_s=30.0, total_turn_deg=360.0, rate_variation=0.4)
    scan = ScanMotion((2.0, 3.0, 0.5), config)
    assert scan.duration == pytest.approx(12.0, rel=0.1)
    assert math.degrees(scan.turned(scan.duration)) == pytest.approx(360.0, abs=1e-6)
    times = np.linspace(0, scan.duration, 400)
    angles = np.array([scan.turned(t) for t in times])
    rates = np.diff(angles) / np.diff(times)
    assert (rates > 0).all()  # always turning the same way
    assert rates.max() / rates.min() > 1.5  # gradual, not constant
    for t in times:
        x, y, _ = scan.pose(float(t))
        assert math.dist((x, y), (2.0, 3.0)) <= config.shuffle_m * 1.5  # in place
    assert scan.pose(scan.duration + 5.0) == scan.pose(scan.duration)
    clockwise = ScanMotion((0, 0, 0), ScanConfig(clockwise=True))
    assert clockwise.pose(1.0)[2] < 0
