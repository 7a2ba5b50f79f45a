"""RGB-D odometry with Open3D on the real TUM fr1_rpy frames, against motion capture."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from seatcane_common.pinhole import Intrinsics
from slam.odometry.rgbd_odometry import RgbdOdometry
from tests.conftest import shared_data

TUM = Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)   # fr1, from MANIFEST.md


def _groundtruth(times: list[float]) -> list[np.ndarray]:
    rows = np.array([[float(v) for v in line.split()] for line in
                     shared_data("rgbd/tum_fr1_rpy/groundtruth.txt").read_text().splitlines()
                     if line and not line.startswith("#")])
    slerp = Slerp(rows[:, 0], Rotation.from_quat(rows[:, 4:8]))
    poses = []
    for t in times:
        pose = np.eye(4)
        pose[:3, :3] = slerp([t]).as_matrix()[0]
        pose[:3, 3] = [np.interp(t, rows[:, 0], rows[:, k]) for k in (1, 2, 3)]
        poses.append(pose)
    return poses


def test_rgbd_odometry_relative_pose_error_on_tum_fr1_rpy() -> None:
    folder = shared_data("rgbd/tum_fr1_rpy")
    pairs = [line.split() for line in
             (folder / "subset_associations.txt").read_text().splitlines()][:8]
    odometry = RgbdOdometry(TUM, depth_scale=5000.0)
    frames = [odometry.frame(cv2.cvtColor(cv2.imread(str(folder / rgb)), cv2.COLOR_BGR2RGB),
                             cv2.imread(str(folder / depth), cv2.IMREAD_UNCHANGED))
              for _, rgb, _, depth in pairs]
    truth = _groundtruth([float(p[0]) for p in pairs])
    translation, rotation = [], []
    for k in range(len(frames) - 1):
        estimate = odometry.motion(frames[k], frames[k + 1])
        assert estimate is not None
        reference = np.linalg.inv(truth[k]) @ truth[k + 1]
        error = np.linalg.inv(reference) @ estimate
        translation.append(float(np.linalg.norm(error[:3, 3])))
        rotation.append(float(np.degrees(Rotation.from_matrix(error[:3, :3]).magnitude())))
    rpe_t = float(np.sqrt(np.mean(np.square(translation))))
    rpe_r = float(np.sqrt(np.mean(np.square(rotation))))
    print(f"\nTUM fr1_rpy, 7 pairs at 30 Hz: RPE {rpe_t * 100:.2f} cm, {rpe_r:.2f}°")
    # fr1_rpy turns fast (up to ~50°/s); frame-to-frame RGB-D odometry is published at about
    # 1–3 cm and 1–2° per frame on fr1 sequences: the thresholds leave room above that.
    assert rpe_t <= 0.03 and rpe_r <= 2.0
