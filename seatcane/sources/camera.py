"""Raw camera frames → session frames: what every real source (a TUM folder, a RealSense
recording, the live camera) does after it has read a frame.

The pose is the odometry's (``PoseMode.ODOMETRY``, what a live cane has: frame-to-keyframe
RGB-D odometry, levelled by gravity) or the source's ground truth (``GROUNDTRUTH``, to
evaluate the mapping apart from the odometry). The first frame sets the world: z up (the
accelerometer's gravity, or the floor's normal, or a level camera), x the camera's heading on
the floor, the camera at its height above the floor (given, or the floor's distance).
Detections come from the detector inline, on every frame (reproducible: what an evaluation
wants), or from its worker at its own rate (``worker``: what a live run needs, the loop never
waiting on the model). Every pose is kept for the report's trajectory.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from seatcane.config import PoseMode
from seatcane.session.state import EarlierDetections, SessionFrame
from seatcane.sources import SourceError
from seatcane_common.affinity import ThreadPin, core_split, pin_this_thread
from seatcane_common.pinhole import PinholeLike
from seatcane_common.transforms import invert_transform, pose2_to_transform
from semantics.detector import Detection, Detector
from semantics.floor import estimate_floor
from semantics.worker import DetectionJob, DetectionWorker
from slam.landmarks.planar import planar_pose
from slam.odometry.config import TrackingConfig
from slam.odometry.tracker import CameraTracker, level_pose

log = logging.getLogger(__name__)

# A level camera's up in its optical frame (y points down).
LEVEL_UP = (0.0, -1.0, 0.0)
# Gravity's up at a frame: the accelerometer's readings of this long before it, averaged.
ACCELEROMETER_WINDOW_S = 0.2


@dataclass(frozen=True)
class RawFrame:
    """One frame as a camera (or a file of one) gives it."""

    t: float                                   # seconds, the source's clock
    color: NDArray[np.uint8]                   # RGB, H×W×3
    depth: NDArray[np.uint16]                  # raw units, H×W, 0 = none
    up_camera: NDArray[np.float64] | None = None   # gravity's up in the camera, if measured
    gyro_yaw: float | None = None              # heading change since the last frame (rad)
    truth: NDArray[np.float64] | None = None   # T_mocap_camera, where the source has one
    received_s: float | None = None            # time.perf_counter() when it arrived


@dataclass
class CameraStart:
    """How the first frame was placed (for the report)."""

    up_from: str          # "accelerometer", "floor" or "level camera (assumed)"
    height_m: float
    height_from: str      # "given", "floor" or "default"


@dataclass
class CameraFrames:
    """Raw frames in, session frames out (see the module's docstring)."""

    intrinsics: PinholeLike
    depth_units_per_m: float
    poses: PoseMode
    detector: Detector
    tracking: TrackingConfig
    camera_height_m: float | None       # None: the floor's distance, else default_height_m
    default_height_m: float
    # False: without a given height the default is used, not the floor's distance (a first
    # frame at a desk sees the desk top as its lowest plane).
    fit_floor_height: bool = True
    worker_rate_hz: float | None = None     # None: detect inline, every frame
    worker_nice: int = 0                    # the worker thread's priority below the loop's
    pin_cores: bool = False                 # the loop and the worker each on its own cores
    gyro_yaw_sigma_rad: float = 0.0
    trajectory: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    truth: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    start: CameraStart | None = None
    frames: int = 0

    def __post_init__(self) -> None:
        self.tracker = CameraTracker(self.intrinsics, self.depth_units_per_m, self.tracking)
        self.worker = None
        # The cores the loop's thread runs on while it reads this source (run_session pins
        # it); None: wherever the system puts it.
        self.loop_cores: frozenset[int] | None = None
        self._loop_pin: ThreadPin | None = None
        if self.worker_rate_hz is not None:
            # A model's first run packs its weights (XNNPACK) and takes several times a
            # frame's; done before the stream starts, it delays nothing live.
            self.detector.detect(np.zeros((int(self.intrinsics.height),
                                           int(self.intrinsics.width), 3), np.uint8))
            split = core_split() if self.pin_cores else None
            self.loop_cores = split.loop if split is not None else None
            if split is not None:
                # The thread opening the source is the loop's: on its cores from now until
                # the source closes, and so are the threads the source starts next (the
                # paced reader, librealsense's callbacks), off the detector's core.
                self._loop_pin = pin_this_thread(split.loop)
            try:
                self.worker = DetectionWorker(self.detector, self.worker_rate_hz,
                                              self.worker_nice,
                                              split.detector if split is not None else None)
            except BaseException:
                self.close()
                raise
        self._T_world_mocap: NDArray[np.float64] | None = None
        self._t0: float | None = None

    @property
    def odometry_failures(self) -> int:
        return self.tracker.failures

    def frame(self, raw: RawFrame) -> SessionFrame:
        width, height = int(self.intrinsics.width), int(self.intrinsics.height)
        if raw.color.shape[:2] != raw.depth.shape[:2]:
            raise SourceError(f"frame at t={raw.t:.3f} s: colour {raw.color.shape[1]}×"
                              f"{raw.color.shape[0]} and depth {raw.depth.shape[1]}×"
                              f"{raw.depth.shape[0]} differ in size")
        if raw.depth.shape[:2] != (height, width):
            raise SourceError(f"frame at t={raw.t:.3f} s: {raw.depth.shape[1]}×"
                              f"{raw.depth.shape[0]} pixels, the intrinsics are for "
                              f"{width}×{height}")
        self._t0 = raw.t if self._t0 is None else self._t0
        depth = raw.depth.astype(np.float32) / np.float32(self.depth_units_per_m)
        pose = self._pose(raw, depth)
        t = raw.t - self._t0
        self.trajectory.append((raw.t, pose.copy()))
        if raw.truth is not None:
            self.truth.append((raw.t, raw.truth))
        bgr = np.ascontiguousarray(raw.color[:, :, ::-1])   # the detectors take BGR
        detections: list[Detection] = []
        earlier: tuple[EarlierDetections, ...] = ()
        if self.worker is None:
            detections = self.detector.detect(bgr)
        else:   # this frame's detections come with a later one
            self.worker.submit(DetectionJob(self.frames, t, bgr, (depth, pose.copy())))
            earlier = tuple(
                EarlierDetections(self.frames - done.job.index, done.job.context[0],
                                  self.intrinsics, done.job.context[1], done.detections,
                                  done.job.t)
                for done in self.worker.results())
        self.frames += 1
        return SessionFrame(t, depth, self.intrinsics, pose, detections,
                            gyro_yaw=raw.gyro_yaw, gyro_yaw_sigma_rad=self.gyro_yaw_sigma_rad,
                            earlier=earlier, received_s=raw.received_s,
                            detector_ran=self.worker is None or bool(earlier))

    def _pose(self, raw: RawFrame, depth: NDArray[np.float32]) -> NDArray[np.float64]:
        if self.poses is PoseMode.GROUNDTRUTH:
            if raw.truth is None:
                raise SourceError(f"frame at t={raw.t:.3f} s has no ground-truth pose "
                                  "(--poses groundtruth needs one for every frame)")
            if self._T_world_mocap is None:
                # The world: the first camera's floor position and heading (the mocap's z is
                # vertical, so it stays up, and its height is the camera's).
                self._T_world_mocap = invert_transform(pose2_to_transform(
                    *planar_pose(raw.truth)))
                self.start = CameraStart("ground truth", float(raw.truth[2, 3]),
                                         "ground truth")
            return np.asarray(self._T_world_mocap @ raw.truth, dtype=np.float64)
        if self.tracker.pose is None:
            self.tracker.start(self._first_pose(raw, depth))
        return self.tracker.step(raw.color, raw.depth, raw.up_camera)

    def _first_pose(self, raw: RawFrame, depth: NDArray[np.float32]) -> NDArray[np.float64]:
        up: tuple[float, float, float] = LEVEL_UP
        up_from = "level camera (assumed)"
        if raw.up_camera is not None:
            up = (float(raw.up_camera[0]), float(raw.up_camera[1]), float(raw.up_camera[2]))
            up_from = "accelerometer"
        floor = None
        if raw.up_camera is None or (self.camera_height_m is None and self.fit_floor_height):
            floor = estimate_floor(depth, self.intrinsics, up_hint=up)
        if raw.up_camera is None and floor is not None:
            up, up_from = floor.normal, "floor"
        if self.camera_height_m is not None:
            height, height_from = self.camera_height_m, "given"
        elif floor is not None and self.fit_floor_height:
            height, height_from = floor.height_m, "floor"
        else:
            height, height_from = self.default_height_m, "default"
        if up_from.startswith("level"):
            log.warning("no accelerometer and no floor in the first frame: the camera is "
                        "taken to be level")
        self.start = CameraStart(up_from, float(height), height_from)
        log.info("first frame: up from the %s, camera %.2f m up (%s)", up_from, height,
                 height_from)
        return level_pose(np.asarray(up), height)

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()
        if self._loop_pin is not None:
            self._loop_pin.release()
            self._loop_pin = None

    @property
    def detections_done(self) -> int:
        return self.frames if self.worker is None else self.worker.stats.detected
