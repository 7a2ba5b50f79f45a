"""People who leave: a mapped person the detector no longer finds where they were is forgotten.

A person is not furniture: they stand up and go. A landmark of the human role whose place
the camera has in view, unoccluded and within range, on ``frames`` detector runs in a row
that joined no observation to it and found no person over the place, is marked departed
(``Landmark.departed_t``): out of the live map, so no seat is scored near a stranger who is
gone and no goal stays "taken" by them. Someone who comes back or arrives is detected afresh
and becomes a new landmark.

Depth alone cannot say the place is empty: a seated person who leaves uncovers the chair's
back and the wall behind it, 0.2–0.4 m further, no more than a landmark's own error (room 3:
the depth still "saw someone" there). So the depth only says whether the place is in view
and not hidden behind something nearer; the detector says whether anyone is there.

The evidence per frame is a pure function of the landmark's place, the camera's pose and the
depth image (:func:`evidence`); :class:`DepartureWatch` keeps the counts.
"""

from __future__ import annotations

import logging
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike
from slam.landmarks.config import DepartureConfig
from slam.landmarks.landmark_map import Landmark

log = logging.getLogger(__name__)


class Evidence(Enum):
    OUT_OF_VIEW = "out of view"     # off the image, too near, too far, no depth
    OCCLUDED = "occluded"           # something nearer hides the place
    # A person was detected over the place, but the detection gave no observation (cut by
    # the image's border: a standing person close by has their head above the frame).
    DETECTED_THERE = "a person detected there"
    VISIBLE = "visible"             # in view: a detector run would have found them there


Box = tuple[float, float, float, float]   # x1, y1, x2, y2 (pixels)


def evidence(place_world: NDArray[np.floating], floor_z: float, depth: NDArray[np.floating],
             intrinsics: PinholeLike, T_world_camera: NDArray[np.floating],  # noqa: N803
             config: DepartureConfig, person_boxes: tuple[Box, ...] = ()) -> Evidence:
    """Whether the place ``place_world`` (x, y on the floor, in the frame of
    ``T_world_camera``, the optical camera's pose) is in this frame's view; with the boxes
    of the frame's person detections, whether one of them covers it."""
    pose = np.asarray(T_world_camera, dtype=np.float64)
    x, y = float(place_world[0]), float(place_world[1])
    points = np.array([[x, y, floor_z + h] for h in config.heights_m])
    camera = (points - pose[:3, 3]) @ pose[:3, :3]   # world → camera: Rᵀ(p − t)
    z = camera[:, 2]
    near, far = config.range_m
    ahead = (z > near) & (z < far)
    safe_z = np.where(ahead, z, 1.0)
    u = intrinsics.fx * camera[:, 0] / safe_z + intrinsics.ppx
    v = intrinsics.fy * camera[:, 1] / safe_z + intrinsics.ppy
    half = config.window_px // 2
    height, width = depth.shape[:2]
    # The heights that fall in the image (a pitched-down camera may see a far person's legs
    # and not their head).
    inside = ahead & (u >= half) & (u < width - half) & (v >= half) & (v < height - half)
    if not inside.any():
        return Evidence.OUT_OF_VIEW
    u, v, z = u[inside], v[inside], z[inside]
    hidden = seen = 0
    for ui, vi, zi in zip(u.astype(int), v.astype(int), z, strict=True):
        patch = np.asarray(depth[vi - half:vi + half + 1, ui - half:ui + half + 1],
                           dtype=np.float64)
        valid = patch[np.isfinite(patch) & (patch > 0)]
        if valid.size == 0:
            continue   # no depth (past the sensor's range, a window): no vote
        seen += 1
        hidden += float(np.median(valid)) < zi - config.margin_m
    if seen == 0:
        return Evidence.OUT_OF_VIEW
    if hidden * 2 >= seen:
        return Evidence.OCCLUDED
    if any(x1 <= ui <= x2 and y1 <= vi <= y2 for x1, y1, x2, y2 in person_boxes
           for ui, vi in zip(u, v, strict=True)):
        return Evidence.DETECTED_THERE
    return Evidence.VISIBLE


class DepartureWatch:
    """Counts, per person landmark, the detector runs in a row that missed them in view."""

    def __init__(self, config: DepartureConfig | None = None) -> None:
        self.config = config or DepartureConfig()
        self._misses: dict[int, int] = {}
        self.departed: list[tuple[float, int]] = []   # (t, landmark id)

    def update(self, t: float, person: Landmark, seen: Evidence, detector_ran: bool,
               detected: bool) -> bool:
        """One frame's news of ``person``: whether their place was in view (``seen``), the
        detector ran on the frame, and an observation joined them (``detected``); True when
        they are now departed."""
        # A detection over the place ends a row of misses as an observation does: the
        # detector found someone there (an intermittent hit on someone mostly hidden or cut
        # by the frame — its misses of them are not a row; a lounge's standing stranger 3.5 m
        # off, found on every other run, was forgotten when the misses counted across them).
        if detected or seen is Evidence.DETECTED_THERE:
            self._misses.pop(person.id, None)
            return False
        if seen is not Evidence.VISIBLE or not detector_ran:
            return False   # out of view, hidden, or nobody looked: no news, the count stands
        misses = self._misses.get(person.id, 0) + 1
        self._misses[person.id] = misses
        if misses < self.config.frames:
            return False
        person.departed_t = t
        self._misses.pop(person.id, None)
        self.departed.append((t, person.id))
        log.info("person L%d left (not found in view on %d detector runs)", person.id, misses)
        return True
