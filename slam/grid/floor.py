"""The floor plane under the cane: given, or found by RANSAC on the lowest points and refined
over frames. Heights are measured from it in the gravity-aligned world frame, so the camera's
tilt never decides what is an obstacle.

The RANSAC is ours (NumPy, every hypothesis scored at once) and draws from the estimator's
own seeded generator: Open3D's ``segment_plane`` draws from Open3D's one global generator,
which every estimator and anything else in the process share, so an estimator's floor
depended on what ran before it in the process. (Four estimators on one frame found four
floors 0.1–0.5 mm apart — the cloud's order varied too, see ``depth_cloud`` — enough to move
a grid cell, a replanned path, and a replay's decisions away from the recorded run's.)
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from slam.grid.config import FloorMode, GridConfig

logger = logging.getLogger(__name__)


class FloorEstimator:
    """Tracks the floor's height (world z)."""

    def __init__(self, config: GridConfig | None = None, seed: int = 0) -> None:
        self.config = config or GridConfig()
        self.height = self.config.floor_height_m
        self.estimates = 0
        self.rejected = 0
        self._rng = np.random.default_rng(seed)

    def update(self, points: NDArray[np.float32]) -> float:
        """Refine the floor from a frame's world points; return the height to use."""
        cfg = self.config
        if cfg.floor_mode is FloorMode.GIVEN:
            return self.height
        band = np.abs(points[:, 2] - self.height) < cfg.floor_search_band_m
        candidates = points[band]
        if len(candidates) < cfg.floor_min_inliers:
            return self.height
        if len(candidates) > cfg.floor_ransac_max_points:
            pick = self._rng.choice(len(candidates), cfg.floor_ransac_max_points, replace=False)
            candidates = candidates[pick]
        fitted = fit_plane(np.asarray(candidates, dtype=np.float64),
                           cfg.floor_ransac_distance_m, cfg.floor_ransac_iterations, self._rng)
        if fitted is None:
            return self.height
        (a, b, c, _), inliers = fitted
        inlier_count = int(inliers.size)
        tilt = math.degrees(math.acos(min(1.0, abs(c) / math.sqrt(a * a + b * b + c * c))))
        scaled_min = cfg.floor_min_inliers * len(candidates) / max(int(band.sum()), 1)
        if tilt > cfg.floor_max_tilt_deg or inlier_count < min(scaled_min, 0.3 * len(candidates)):
            self.rejected += 1
            logger.debug("floor candidate rejected: tilt %.1f°, %d inliers", tilt, inlier_count)
            return self.height
        height = float(np.median(candidates[inliers, 2]))
        weight = 1.0 if self.estimates == 0 else cfg.floor_smoothing
        self.height = (1.0 - weight) * self.height + weight * height
        self.estimates += 1
        return self.height


def fit_plane(points: NDArray[np.float64], distance_m: float, iterations: int,
              rng: np.random.Generator
              ) -> tuple[tuple[float, float, float, float], NDArray[np.intp]] | None:
    """RANSAC: the plane ax + by + cz + d = 0 (unit normal) through three points that most
    points lie within ``distance_m`` of, and those points' indices; None when every sample
    is degenerate. All hypotheses are scored at once."""
    if len(points) < 3:
        return None
    picks = np.stack([rng.choice(len(points), 3, replace=False) for _ in range(iterations)])
    a, b, c = points[picks[:, 0]], points[picks[:, 1]], points[picks[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    usable = norms > 1e-9
    if not usable.any():
        return None
    normals = normals[usable] / norms[usable, None]
    offsets = -np.einsum("ij,ij->i", normals, a[usable])
    # (hypotheses × points) distances in chunks: bounded memory for large clouds.
    best_count, best = -1, 0
    for start in range(0, len(normals), 64):
        chunk = slice(start, start + 64)
        distances = np.abs(normals[chunk] @ points.T + offsets[chunk, None])
        counts = (distances <= distance_m).sum(axis=1)
        top = int(np.argmax(counts))
        if counts[top] > best_count:
            best_count, best = int(counts[top]), start + top
    normal, offset = normals[best], float(offsets[best])
    inliers = np.flatnonzero(np.abs(points @ normal + offset) <= distance_m)
    return (float(normal[0]), float(normal[1]), float(normal[2]), offset), inliers
