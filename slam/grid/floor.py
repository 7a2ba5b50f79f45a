"""The floor plane under the cane: given, or found by RANSAC on the lowest points and refined
over frames. Heights are measured from it in the gravity-aligned world frame, so the camera's
tilt never decides what is an obstacle.

The RANSAC (``seatcane_common.planes.fit_plane``) is ours (NumPy, every hypothesis scored at
once) and draws from the estimator's own seeded generator: Open3D's ``segment_plane`` draws
from Open3D's one global generator, which every estimator and anything else in the process
share, so an estimator's floor depended on what ran before it in the process. (Four
estimators on one frame found four floors 0.1–0.5 mm apart — the cloud's order varied too,
see ``depth_cloud`` — enough to move a grid cell, a replanned path, and a replay's decisions
away from the recorded run's.)
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from seatcane_common.planes import fit_plane
from slam.grid.config import FloorMode, GridConfig

logger = logging.getLogger(__name__)


class FloorEstimator:
    """Tracks the floor's height (world z)."""

    def __init__(self, config: GridConfig | None = None, seed: int = 0) -> None:
        self.config = config or GridConfig()
        self.height = self.config.floor_height_m
        self.estimates = 0
        self.rejected = 0
        # The last frame's own floor plane (unit normal up, offset: n·p + d = 0), when one was
        # fitted and accepted; None for a frame that showed no floor.
        self.frame_plane: tuple[NDArray[np.float64], float] | None = None
        self._rng = np.random.default_rng(seed)

    def update(self, points: NDArray[np.float32],
               camera_xy: NDArray[np.floating] | None = None) -> float:
        """Refine the floor from a frame's world points; return the height to use.

        Once the floor is known, a plane higher above it than the noise and the pose's tilt
        allow at the plane's distance from the camera (``camera_xy``) is something standing
        on it (a platform, a seat, a desk), never the floor: on the real TUM desk scan,
        accepting those walked the floor up onto the desk (0.63 m) in 70 frames, made the
        desk free floor and the real floor a drop-off. A lower plane is accepted: nothing lies
        below the floor but drop-offs."""
        cfg = self.config
        self.frame_plane = None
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
        normal = np.array([a, b, c], dtype=np.float64)
        scale = float(np.linalg.norm(normal)) * (1.0 if c > 0 else -1.0)
        plane = (normal / scale, float(fitted[0][3]) / scale)
        on_plane = candidates[inliers]
        height = float(np.median(on_plane[:, 2]))
        if self.estimates > 0 and height - self.height > self._allowed_rise(on_plane, camera_xy):
            self.rejected += 1
            logger.debug("plane %.2f m above the floor rejected: something standing on it",
                         height - self.height)
            return self.height
        self.frame_plane = plane
        weight = 1.0 if self.estimates == 0 else cfg.floor_smoothing
        self.height = (1.0 - weight) * self.height + weight * height
        self.estimates += 1
        return self.height

    def _allowed_rise(self, on_plane: NDArray[np.floating],
                      camera_xy: NDArray[np.floating] | None) -> float:
        """How far above the known floor a frame's plane may lie and still be the floor: the
        noise, plus what a pose's tilt lifts the floor at the plane's distance."""
        cfg = self.config
        if camera_xy is None:
            return cfg.floor_max_rise_m
        x, y = (float(v) for v in np.ravel(camera_xy)[:2])
        reach = float(np.median(np.hypot(on_plane[:, 0] - x, on_plane[:, 1] - y)))
        return cfg.floor_max_rise_m + reach * math.tan(math.radians(cfg.floor_rise_tilt_deg))


def heights_above(points: NDArray[np.floating], plane: tuple[NDArray[np.float64], float]
                  ) -> NDArray[np.float64]:
    """Each point's height above ``plane`` (unit normal up, offset)."""
    normal, offset = plane
    return np.asarray(points, dtype=np.float64) @ normal + offset
