"""The floor seen in a single frame, for a projection without a pose (``seatcane detect`` on
an image, a recording without motion): the largest plane below the camera whose normal is
near the expected up direction, found by RANSAC on the frame's points. Where the camera's
pose is known the floor comes from it instead (``FloorPlane.from_pose``).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike, deproject
from seatcane_common.planes import FloorPlane, fit_plane
from semantics.config import FloorFitConfig

logger = logging.getLogger(__name__)


def up_from_pitch(pitch_deg: float) -> tuple[float, float, float]:
    """The up direction in the optical frame of a level camera pitched ``pitch_deg`` down."""
    pitch = math.radians(pitch_deg)
    return (0.0, -math.cos(pitch), -math.sin(pitch))


def floor_from_mount(height_m: float, pitch_deg: float) -> FloorPlane:
    """The floor of a level camera ``height_m`` above it, pitched ``pitch_deg`` down."""
    return FloorPlane(up_from_pitch(pitch_deg), height_m)


def estimate_floor(depth: NDArray[np.floating], intrinsics: PinholeLike,
                   config: FloorFitConfig | None = None,
                   up_hint: tuple[float, float, float] = (0.0, -1.0, 0.0),
                   seed: int = 0) -> FloorPlane | None:
    """The floor in one depth frame, or None when no plane fits (no floor in view)."""
    config = config or FloorFitConfig()
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero((depth > 0) & (depth < config.max_depth_m))
    if rows.size < config.min_inliers:
        return None
    if rows.size > config.max_points:
        pick = rng.choice(rows.size, config.max_points, replace=False)
        rows, cols = rows[pick], cols[pick]
    points = deproject(intrinsics, cols, rows, depth[rows, cols]).astype(np.float64)
    hint = np.asarray(up_hint, dtype=float)
    hint /= np.linalg.norm(hint)
    cos_tilt = math.cos(math.radians(config.max_tilt_deg))
    for _ in range(config.attempts):
        if len(points) < config.min_inliers:
            return None
        fitted = fit_plane(points, config.distance_m, config.iterations, rng)
        if fitted is None:
            return None
        (a, b, c, offset), inliers = fitted
        normal = np.array([a, b, c])
        if normal @ hint < 0:        # the normal pointing up, toward the hint
            normal, offset = -normal, -offset
        height = offset               # the camera's (the origin's) height above the plane
        if (inliers.size >= config.min_inliers and normal @ hint >= cos_tilt
                and config.min_height_m <= height <= config.max_height_m):
            return FloorPlane((float(normal[0]), float(normal[1]), float(normal[2])),
                              float(height))
        # A wall, a table top or the ceiling: set its points aside and look again.
        points = np.delete(points, inliers, axis=0)
    logger.debug("no floor plane in the frame")
    return None
