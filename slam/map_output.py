"""The map as others consume it: a snapshot for ``social`` and ``navigation``, the trajectory
in TUM format, the landmarks as JSON (the graph itself goes out as g2o from ``graph``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.object_slam import ObjectSlam
from slam.planar import Pose2


@dataclass(frozen=True)
class LandmarkEstimate:
    id: int
    cls: str
    role: str
    mean: NDArray[np.float64]        # world frame, m
    covariance: NDArray[np.float64]  # 2×2, m²
    observations: int


@dataclass(frozen=True)
class MapSnapshot:
    poses: list[tuple[float, Pose2]]        # keyframe times and poses, world frame
    landmarks: list[LandmarkEstimate]


def snapshot(slam: ObjectSlam) -> MapSnapshot:
    return MapSnapshot(
        poses=slam.trajectory(),
        landmarks=[LandmarkEstimate(lm.id, lm.cls, lm.role, lm.mean.copy(),
                                    lm.covariance.copy(), lm.observations)
                   for lm in slam.live_landmarks()])


def write_tum(poses: list[tuple[float, Pose2]], path: Path) -> Path:
    """``timestamp tx ty tz qx qy qz qw`` per line (the floor pose: z = 0, yaw only)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{t:.6f} {x:.6f} {y:.6f} 0.0 0.0 0.0 {math.sin(yaw / 2):.9f} "
             f"{math.cos(yaw / 2):.9f}" for t, (x, y, yaw) in poses]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_landmarks_json(slam: ObjectSlam, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    items = [{"id": lm.id, "class": lm.cls, "role": lm.role,
              "mean": [float(v) for v in lm.mean],
              "covariance": [[float(v) for v in row] for row in np.asarray(lm.covariance)],
              "observations": lm.observations}
             for lm in snapshot(slam).landmarks]
    path.write_text(json.dumps({"frame": "world (the first keyframe)", "landmarks": items},
                               indent=2))
    return path
