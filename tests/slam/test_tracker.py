"""The camera tracker (frame-to-keyframe RGB-D odometry on decimated images, levelled by
gravity) on the real TUM scan against its motion capture, and its pure pieces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane.sources.tum import TUM_DEPTH_UNITS_PER_M, load_tum_folder
from seatcane_common.pinhole import Intrinsics
from slam.errors import SlamError
from slam.eval.trajectory import ate_se3
from slam.odometry.config import TrackingConfig
from slam.odometry.rgbd_odometry import RgbdOdometry, decimated
from slam.odometry.tracker import CameraTracker, level_pose, tilt_corrected
from tests.conftest import shared_data

TUM = Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)
FRAMES = 60   # two seconds of the scan, about 30° of turn


def test_the_tracker_follows_the_real_scan_as_well_as_full_resolution_odometry() -> None:
    folder = load_tum_folder(shared_data("rgbd/tum_fr1_rpy_tail"))
    frames = folder.frames[:FRAMES]
    tracker = CameraTracker(TUM, TUM_DEPTH_UNITS_PER_M, TrackingConfig())
    up = folder.up_at(frames[0].t)
    assert up is not None
    tracker.start(level_pose(up, 1.4))
    poses = [tracker.step(*f.read(), folder.up_at(f.t)) for f in frames]
    truth = [f.T_world_camera for f in frames]
    assert all(t is not None for t in truth)
    ate = ate_se3([f.t for f in frames], poses, truth)   # type: ignore[arg-type]
    # The benchmark's figure over all 274 frames is 0.025 m (Open3D's full-resolution
    # odometry alone 0.040 m); over these 2 s the motion capture's own noise (~1 cm) and
    # the hand's jitter leave the tracker within 3 cm.
    assert ate < 0.03, ate
    assert tracker.failures == 0 and tracker.keyframes >= 3
    # Levelled: the world's z is up to within the accelerometer's error (median 4.4°).
    true_up = truth[-1][:3, :3].T @ [0.0, 0.0, 1.0]   # type: ignore[index]
    tracked_up = poses[-1][:3, :3].T @ [0.0, 0.0, 1.0]
    assert math.degrees(math.acos(float(np.clip(true_up @ tracked_up, -1, 1)))) < 8.0


def test_level_pose_puts_up_on_z_and_the_optical_axis_on_x() -> None:
    pitch = math.radians(30.0)
    up = np.array([0.0, -math.cos(pitch), -math.sin(pitch)])   # pitched 30° down
    pose = level_pose(up, 1.2)
    assert np.allclose(pose[:3, :3] @ up, [0, 0, 1], atol=1e-12)
    forward = pose[:3, :3] @ [0.0, 0.0, 1.0]
    assert forward[1] == pytest.approx(0.0, abs=1e-12) and forward[0] > 0
    assert pose[2, 3] == 1.2
    with pytest.raises(SlamError, match="no up direction"):
        level_pose([0.0, 0.0, 0.0], 1.0)
    with pytest.raises(SlamError, match="straight up or down"):
        level_pose([0.0, 0.0, 1.0], 1.0)
    with pytest.raises(SlamError, match="no up direction"):
        level_pose([math.nan, 1.0, 0.0], 1.0)


def test_tilt_correction_turns_toward_the_measured_up_and_keeps_the_heading() -> None:
    truth_up = np.array([0.0, -1.0, 0.0])
    tilted = level_pose(np.array([0.0, -math.cos(0.1), math.sin(0.1)]), 1.0)   # 5.7° off
    corrected = tilted
    for _ in range(200):
        corrected = tilt_corrected(corrected, truth_up, 0.05)
    assert np.allclose(corrected[:3, :3] @ truth_up, [0, 0, 1], atol=1e-3)
    heading = corrected[:3, :3] @ [0.0, 0.0, 1.0]
    assert math.atan2(heading[1], heading[0]) == pytest.approx(0.0, abs=1e-9)
    assert np.array_equal(corrected[:3, 3], tilted[:3, 3])
    assert tilt_corrected(tilted, truth_up, 0.0) is tilted
    assert tilt_corrected(tilted, np.array([np.nan, 0, 0]), 0.5) is tilted


def test_the_tracker_and_its_odometry_refuse_what_they_cannot_use() -> None:
    tracker = CameraTracker(TUM, TUM_DEPTH_UNITS_PER_M)
    color = np.zeros((480, 640, 3), np.uint8)
    depth = np.zeros((480, 640), np.uint16)
    with pytest.raises(SlamError, match="needs a start pose"):
        tracker.step(color, depth)
    with pytest.raises(SlamError, match="finite 4×4"):
        tracker.start(np.full((4, 4), np.nan))
    tracker.start(np.eye(4))
    with pytest.raises(SlamError, match="differ in size"):
        tracker.step(color, np.zeros((240, 320), np.uint16))
    with pytest.raises(SlamError, match="for intrinsics of 640×480"):
        tracker.step(np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320), np.uint16))
    with pytest.raises(SlamError, match="decimation"):
        RgbdOdometry(TUM, decimation=0)
    with pytest.raises(SlamError, match="iterations"):
        RgbdOdometry(TUM, iterations=())


def test_decimated_intrinsics_keep_the_pixel_centres() -> None:
    small = decimated(TUM, 4)
    assert (small.width, small.height) == (160, 120)
    # Pixel u' of the small image averages u = 4u' … 4u'+3: its centre is 4u' + 1.5.
    u = 100.0
    assert (u - TUM.ppx) / TUM.fx == pytest.approx(((u - 1.5) / 4 - small.ppx) / small.fx)
