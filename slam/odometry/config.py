"""The camera tracker's settings (light: no Open3D import)."""

from __future__ import annotations

from pydantic import Field

from seatcane_common.config_base import FrozenModel
from slam.odometry.method import OdometryMethod


class TrackingConfig(FrozenModel):
    """Frame-to-keyframe RGB-D odometry (``slam.odometry.tracker``); defaults chosen on the
    real TUM scan by ``experiments/bench/bench_real.py``."""

    # 640×480 → 160×120: 12–16 ms a frame instead of ~300 ms, no less accurate.
    decimation: int = Field(4, ge=1, le=16)
    # Gauss–Newton iterations per pyramid level (finest first). On the TUM tail, one core:
    # (10, 5) 17.2 ms median, ATE 0.0252 m; (6, 3) 12.7 ms, 0.0268 m; (5,) 11.2 ms, 0.0360 m
    # (Open3D full-resolution alone: 0.040 m). Beside the detector the loop's frame time
    # is what the haptic latency's p99 is made of: the 4.5 ms are worth the 1.6 mm.
    iterations: tuple[int, ...] = (6, 3)
    method: OdometryMethod = OdometryMethod.HYBRID
    depth_max_m: float = Field(4.0, gt=0)
    # Corresponding points further apart in depth than this are not the same surface: at
    # 160×120 a pixel spans 4× the original, so the tolerance is looser than Open3D's 3 cm.
    depth_diff_max_m: float = Field(0.07, gt=0)
    keyframe_translation_m: float = Field(0.10, gt=0)
    keyframe_rotation_deg: float = Field(8.0, gt=0)
    # Per frame, the share of the tilt error (odometry's up against the measured up) removed.
    gravity_gain: float = Field(0.02, ge=0, le=1)
