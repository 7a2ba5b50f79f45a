"""The detector on image files (``seatcane detect``): detections, their masks and, with a
registered depth image, where each object is in the camera frame — the library behind the
command, so that what it prints is what the session's perception computes."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from seatcane_common.errors import SeatcaneError
from seatcane_common.pinhole import Intrinsics
from seatcane_common.planes import FloorPlane
from semantics.backends import make_detector
from semantics.config import (
    DetectorSettings,
    FloorFitConfig,
    ProjectionConfig,
    RoleConfig,
    SegmenterSettings,
)
from semantics.detector import Detection
from semantics.floor import estimate_floor, floor_from_mount, up_from_pitch
from semantics.masks import MaskedDetector
from semantics.projection import DropReason, project

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DetectOptions:
    detector: DetectorSettings
    segmenter: SegmenterSettings
    projection: ProjectionConfig
    roles: RoleConfig
    floor_fit: FloorFitConfig
    depth_scale: float                     # depth units per metre
    intrinsics: tuple[float, float, float, float] | None = None   # fx, fy, cx, cy
    camera_height_m: float | None = None   # with the pitch: the floor without fitting
    camera_pitch_deg: float = 0.0
    remove_floor: bool = True


def parse_intrinsics(text: str) -> tuple[float, float, float, float]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise SeatcaneError(f"--intrinsics {text!r}: expected fx,fy,cx,cy (numbers)") from None
    if len(values) != 4 or not all(math.isfinite(v) for v in values) or values[0] <= 0 \
            or values[1] <= 0:
        raise SeatcaneError(f"--intrinsics {text!r}: expected fx,fy,cx,cy with fx, fy > 0")
    return values[0], values[1], values[2], values[3]


def read_depth(path: Path, shape: tuple[int, int], scale: float) -> NDArray[np.float32]:
    """A depth image in metres (0: no depth); a clear error if unreadable or of another size
    than the colour image."""
    if scale <= 0:
        raise SeatcaneError(f"--depth-scale must be positive, got {scale}")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise SeatcaneError(f"{path}: cannot read the depth image")
    if raw.ndim != 2:
        raise SeatcaneError(f"{path}: a depth image has one channel, this one {raw.shape[2]}")
    if raw.dtype not in (np.uint16, np.float32):
        raise SeatcaneError(f"{path}: a depth image is 16-bit (or 32-bit float), this one is "
                            f"{raw.dtype}: an 8-bit image cannot hold depth")
    if raw.shape != shape:
        raise SeatcaneError(f"{path}: the depth image is {raw.shape[1]}×{raw.shape[0]}, the "
                            f"colour image {shape[1]}×{shape[0]}: they must be registered")
    depth = raw.astype(np.float32) / np.float32(scale)
    depth[~np.isfinite(depth)] = 0.0
    return depth


def detect_images(images: list[Path], depths: list[Path] | None, options: DetectOptions,
                  png_out: Path | None = None, floors: list[FloorPlane | None] | None = None
                  ) -> list[dict[str, Any]]:
    """Each image's detections as rows (class, score, box, mask pixels and kind; with depth,
    the position, footprint and height, or why the projection dropped it). ``floors``, one
    per image, where the caller knows them (from the camera's pose) instead of the options'
    mount or fit."""
    detector = make_detector(options.detector, segmenter=options.segmenter)
    results = []
    for number, path in enumerate(images):
        read = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if read is None:
            raise SeatcaneError(f"{path}: cannot read the image")
        image: NDArray[np.uint8] = np.asarray(read, dtype=np.uint8)
        detections = detector.detect(image)
        rows = [_row(d) for d in detections]
        if isinstance(detector, MaskedDetector):   # what the segmenter stage dropped, too
            rows += [{**_row(d), "dropped": outcome.value}
                     for d, outcome in detector.last_dropped]
        if depths is not None:
            depth = read_depth(depths[number], image.shape[:2], options.depth_scale)
            intrinsics = _intrinsics(options, depth)
            floor = floors[number] if floors is not None \
                else choose_floor(depth, intrinsics, options)
            _place(rows, detections, depth, intrinsics, floor, options)
        results.append({"image": str(path), "detections": rows})
        if png_out is not None:
            if len(images) > 1:
                png_out.mkdir(parents=True, exist_ok=True)
                # Two images of one name (color/1.png, other/1.png) must not overwrite.
                stem = path.stem if [p.stem for p in images].count(path.stem) == 1 \
                    else f"{number:03d}_{path.stem}"
                target = png_out / f"{stem}.png"
            else:
                target = png_out
            _draw(image, detections, target)
    return results


def _row(detection: Detection) -> dict[str, Any]:
    x1, y1, x2, y2 = detection.box
    if detection.mask is None:
        kind, pixels = "box", int(max(x2 - x1, 0) * max(y2 - y1, 0))
    else:
        kind = "segmenter" if not detection.instance_mask else "detector"
        pixels = int(np.count_nonzero(detection.mask))
    return {"class": detection.cls, "score": round(detection.score, 4),
            "box": [round(v, 1) for v in detection.box], "mask": kind, "mask_pixels": pixels}


def _intrinsics(options: DetectOptions, depth: NDArray[np.float32]) -> Intrinsics:
    if options.intrinsics is None:
        raise SeatcaneError("--depth needs --intrinsics fx,fy,cx,cy")
    fx, fy, cx, cy = options.intrinsics
    return Intrinsics(depth.shape[1], depth.shape[0], fx, fy, cx, cy)


def choose_floor(depth: NDArray[np.float32], intrinsics: Intrinsics, options: DetectOptions
                 ) -> FloorPlane | None:
    """The floor to remove: none if asked, the mount's if given, else fitted to the frame
    (none when no plane fits)."""
    if not options.remove_floor:
        return None
    if options.camera_height_m is not None:
        return floor_from_mount(options.camera_height_m, options.camera_pitch_deg)
    floor = estimate_floor(depth, intrinsics, options.floor_fit,
                           up_from_pitch(options.camera_pitch_deg))
    if floor is None:
        log.info("no floor found in the depth image: projecting without removing it")
    return floor


def _place(rows: list[dict[str, Any]], detections: list[Detection],
           depth: NDArray[np.float32], intrinsics: Intrinsics, floor: FloorPlane | None,
           options: DetectOptions) -> None:
    for index, (row, detection) in enumerate(zip(rows, detections, strict=False)):
        result = project(detection, depth, intrinsics, detection_id=index,
                         config=options.projection, roles=options.roles, floor=floor)
        if isinstance(result, DropReason):
            row["dropped"] = result.value
            continue
        row["position_m"] = [round(float(v), 3) for v in result.position]
        row["footprint_radius_m"] = round(result.footprint_radius_m, 3)
        row["height_m"] = round(result.height_m, 3)
        row["role"] = result.role.value


def _draw(image: NDArray[np.uint8], detections: list[Detection], target: Path) -> None:
    canvas = image.copy()
    for index, detection in enumerate(detections):
        colour = tuple(int(c) for c in np.random.default_rng(index).integers(64, 256, 3))
        if detection.mask is not None:
            canvas[detection.mask] = (0.5 * canvas[detection.mask]
                                      + 0.5 * np.array(colour)).astype(np.uint8)
        x1, y1, x2, y2 = (int(v) for v in detection.box)
        cv2.rectangle(canvas, (x1, y1), (x2, y2), colour, 2)
        cv2.putText(canvas, f"{detection.cls} {detection.score:.2f}", (x1 + 2, y1 + 14),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    if not cv2.imwrite(str(target), canvas):
        raise SeatcaneError(f"{target}: cannot write the image")
