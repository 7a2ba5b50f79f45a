"""The map written out: the trajectory in TUM format (planar keyframes, or a camera's 6-DoF
poses), the landmarks as JSON (the graph itself
goes out as g2o from ``graph``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import Pose2


def write_tum(poses: list[tuple[float, Pose2]], path: Path) -> Path:
    """``timestamp tx ty tz qx qy qz qw`` per line (the floor pose: z = 0, yaw only)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{t:.6f} {x:.6f} {y:.6f} 0.0 0.0 0.0 {math.sin(yaw / 2):.9f} "
             f"{math.cos(yaw / 2):.9f}" for t, (x, y, yaw) in poses]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_camera_tum(poses: list[tuple[float, NDArray[np.float64]]], path: Path) -> Path:
    """``timestamp tx ty tz qx qy qz qw`` per line: a camera's 6-DoF pose (optical frame in
    the world), as a real source's tracker gives it."""
    from scipy.spatial.transform import Rotation

    path.parent.mkdir(parents=True, exist_ok=True)
    lines = []
    for t, pose in poses:
        qx, qy, qz, qw = Rotation.from_matrix(pose[:3, :3]).as_quat()
        tx, ty, tz = pose[:3, 3]
        lines.append(f"{t:.6f} {tx:.6f} {ty:.6f} {tz:.6f} {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_landmarks_json(slam: ObjectSlam, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    items = [{"id": lm.id, "class": lm.cls, "role": lm.role,
              "mean": [float(v) for v in lm.mean],
              "covariance": [[float(v) for v in row] for row in np.asarray(lm.covariance)],
              "observations": lm.observations}
             for lm in slam.live_landmarks()]
    path.write_text(json.dumps({"frame": "world (the first keyframe)", "landmarks": items},
                               indent=2))
    return path
