"""Reading 2-D SLAM datasets in GTSAM's text formats, with errors that name file and line.

Landmark datasets (Victoria Park, ``example.graph``): ``ODOMETRY i j dx dy dθ`` followed by
the increment's covariance (upper triangle ``xx xy xθ yy yθ θθ``), ``LANDMARK i l x y`` (the
landmark in pose i's frame, with ``xx xy yy`` covariance) or ``BR i l bearing range σb σr``.
Pose graphs (INTEL, M3500) are g2o ``VERTEX_SE2`` / ``EDGE_SE2`` files, read by GTSAM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from slam.errors import DatasetError


@dataclass
class Sighting:
    pose: int
    landmark: int                    # the file's association
    xy: NDArray[np.float64]          # in the pose's frame
    covariance: NDArray[np.float64]  # 2×2


@dataclass
class LandmarkDataset:
    path: Path
    # increments[i]: pose i → i + 1 (dx, dy, dθ) and its 3×3 covariance
    increments: list[tuple[tuple[float, float, float], NDArray[np.float64]]] = \
        field(default_factory=list)
    sightings: list[Sighting] = field(default_factory=list)
    # The file's pose ids (one id space with the landmarks, so not contiguous) → 0, 1, 2…
    pose_index: dict[int, int] = field(default_factory=dict)

    @property
    def poses(self) -> int:
        return len(self.increments) + 1


def is_pose_graph(path: Path) -> bool:
    with _open(path) as handle:
        for line in handle:
            word = line.split(maxsplit=1)[0] if line.strip() else ""
            if word in ("VERTEX_SE2", "EDGE_SE2"):
                return True
            if word in ("ODOMETRY", "LANDMARK", "BR"):
                return False
    raise DatasetError(f"{path}: no dataset lines (ODOMETRY, LANDMARK, BR, VERTEX_SE2, "
                       "EDGE_SE2) found")


def _open(path: Path):  # type: ignore[no-untyped-def]
    try:
        return path.open(encoding="utf-8")
    except OSError as exc:
        raise DatasetError(f"cannot read dataset {path}: {exc.strerror}") from None


def load_landmark_dataset(path: Path) -> LandmarkDataset:
    data = LandmarkDataset(path)
    with _open(path) as handle:
        for number, line in enumerate(handle, 1):
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            where = f"{path}:{number}"
            try:
                if words[0] == "ODOMETRY":
                    _odometry(data, words, where)
                elif words[0] == "LANDMARK":
                    i, lid = _pose(data, int(words[1]), where), int(words[2])
                    x, y, vxx, vxy, vyy = (float(w) for w in words[3:8])
                    cov = np.array([[vxx, vxy], [vxy, vyy]])
                    data.sightings.append(Sighting(i, lid, np.array([x, y]), cov))
                elif words[0] == "BR":
                    i, lid = _pose(data, int(words[1]), where), int(words[2])
                    bearing, rng, sb, sr = (float(w) for w in words[3:7])
                    c, s = math.cos(bearing), math.sin(bearing)
                    jacobian = np.array([[-rng * s, c], [rng * c, s]])
                    cov = jacobian @ np.diag([sb * sb, sr * sr]) @ jacobian.T
                    data.sightings.append(Sighting(i, lid, np.array([rng * c, rng * s]), cov))
                elif words[0] in ("VERTEX2", "VERTEX_SE2", "POINT2"):
                    continue   # initial guesses: we dead-reckon from the increments
                else:
                    raise DatasetError(f"{where}: unknown line type {words[0]!r}")
            except (ValueError, IndexError):
                raise DatasetError(f"{where}: malformed {words[0]} line: {line.strip()!r}") \
                    from None
    if not data.increments:
        raise DatasetError(f"{path}: no ODOMETRY lines")
    for sighting in data.sightings:
        if not 0 <= sighting.pose < data.poses:
            raise DatasetError(f"{path}: a sighting from pose {sighting.pose}, which the "
                               f"odometry (poses 0–{data.poses - 1}) never reaches")
        if not np.all(np.isfinite(sighting.xy)) or np.linalg.det(sighting.covariance) <= 0:
            raise DatasetError(f"{path}: a sighting from pose {sighting.pose} with a bad "
                               "position or covariance")
    return data


def _pose(data: LandmarkDataset, pose_id: int, where: str) -> int:
    if pose_id not in data.pose_index:
        raise DatasetError(f"{where}: pose {pose_id} is not reached by the odometry so far")
    return data.pose_index[pose_id]


def _odometry(data: LandmarkDataset, words: list[str], where: str) -> None:
    i, j = int(words[1]), int(words[2])
    if not data.pose_index:
        data.pose_index[i] = 0
    last = next(reversed(data.pose_index))
    if i != last or j in data.pose_index:
        raise DatasetError(f"{where}: odometry {i} → {j} does not continue the chain (the "
                           f"last pose is {last})")
    data.pose_index[j] = len(data.pose_index)
    dx, dy, dtheta = (float(w) for w in words[3:6])
    xx, xy, xt, yy, yt, tt = (float(w) for w in words[6:12])
    cov = np.array([[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]])
    if np.linalg.eigvalsh(cov).min() <= 0:
        raise DatasetError(f"{where}: odometry covariance is not positive definite")
    data.increments.append(((dx, dy, dtheta), cov))
