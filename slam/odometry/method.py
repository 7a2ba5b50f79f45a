"""Which of Open3D's RGB-D odometries runs (a light module: no Open3D import)."""

from __future__ import annotations

from enum import StrEnum


class OdometryMethod(StrEnum):
    """Open3D's RGB-D odometry: the legacy colour + depth (hybrid) term, or the tensor
    pipeline's point-to-plane term (depth only, about 2.5× faster at 160×120 here)."""

    HYBRID = "hybrid"
    POINT_TO_PLANE = "point_to_plane"
