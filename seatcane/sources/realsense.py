"""The live source: a RealSense D4xx on the cane (pyrealsense2, the ``realsense`` extra).

Colour and depth at 848×480, 30 Hz, depth aligned to colour; the IMU's accelerometer levels
the first frame (the world's z is up, its x the camera's first heading on the floor),
Open3D RGB-D odometry between frames carries the pose on, and the gyro's rate about the
vertical, integrated between frames, enters the factor graph as heading factors beside it
(librealsense dropped the T265's pose stream in 2.54.1, so there is no tracking camera).
Detections come from the configured detector (YOLOX through OpenCV DNN by default).
Untested without a camera here: the tests cover the clear errors (no pyrealsense2, no
camera) and the levelling; the gyro's factor is tested in ``slam``.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seatcane.config import SeatcaneConfig
from seatcane.session.state import EarlierDetections, SessionFrame, SessionOutput
from seatcane.sources import SourceError
from seatcane_common.pinhole import Intrinsics
from semantics.worker import DetectionJob, DetectionWorker
from slam.odometry.rgbd_odometry import RgbdOdometry

log = logging.getLogger(__name__)


class CameraError(SourceError):
    """No camera to stream from (package missing, nothing connected, stream failed)."""


def levelling_pose(accel_camera: NDArray[np.floating], height_m: float) -> NDArray[np.float64]:
    """``T_world_camera`` of the first frame from the accelerometer at rest (optical frame:
    x right, y down, z forward; at rest it reads the specific force, which points up)."""
    up = np.array(accel_camera, dtype=np.float64)   # a copy: the caller's stays as it was
    norm = float(np.linalg.norm(up))
    if not math.isfinite(norm) or norm < 1.0:
        raise CameraError(f"the accelerometer reads {up.tolist()}: not at rest under gravity")
    up /= norm
    forward = np.array([0.0, 0.0, 1.0]) - up[2] * up   # the optical axis on the floor
    if np.linalg.norm(forward) < 1e-3:
        raise CameraError("the camera points straight up or down: no heading to start from")
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    pose = np.eye(4)
    pose[:3, :3] = np.vstack([forward, left, up])   # rows: world axes in camera coordinates
    pose[2, 3] = height_m
    return pose


def _import_realsense() -> Any:
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise CameraError("pyrealsense2 is not installed: pip install 'seatcane[realsense]'") \
            from None
    return rs


class RealSenseSource:
    """Frames from a connected D4xx; ``apply`` does nothing (the user feels the handle)."""

    def __init__(self, config: SeatcaneConfig, serial: str | None = None) -> None:
        from semantics.backends import make_detector

        rs = _import_realsense()
        devices = rs.context().query_devices()
        if len(devices) == 0:
            raise CameraError("no RealSense camera is connected (check the USB 3 cable)")
        self.config = config
        camera = config.realsense
        self._rs = rs
        self.pipeline = rs.pipeline()
        stream = rs.config()
        if serial is not None:
            stream.enable_device(serial)
        stream.enable_stream(rs.stream.depth, camera.width, camera.height, rs.format.z16,
                             camera.fps)
        stream.enable_stream(rs.stream.color, camera.width, camera.height, rs.format.rgb8,
                             camera.fps)
        stream.enable_stream(rs.stream.accel)
        stream.enable_stream(rs.stream.gyro)
        # The detector first: a missing model is reported before the camera starts.
        self.detector = make_detector(config.semantics.detector,
                                      segmenter=config.semantics.segmenter)
        self.worker: DetectionWorker | None = None
        self._frames = 0
        try:
            profile = self.pipeline.start(stream)
        except RuntimeError as exc:
            raise CameraError(f"the camera would not stream: {exc}") from None
        try:
            self.depth_scale = float(
                profile.get_device().first_depth_sensor().get_depth_scale())
            self.align = rs.align(rs.stream.color)
            k = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
            self.intrinsics = Intrinsics.of(k)
            self.odometry = RgbdOdometry(self.intrinsics, depth_scale=1.0 / self.depth_scale,
                                         depth_max_m=camera.odometry_depth_max_m)
        except BaseException:
            self.pipeline.stop()   # nobody else holds the source to close it
            raise
        self._previous: object | None = None
        self._pose: NDArray[np.float64] | None = None
        self._accel: list[NDArray[np.float64]] = []
        self._gyro_t: float | None = None
        self._gyro_yaw = 0.0
        self.t0: float | None = None
        worker = config.semantics.worker
        if worker.enabled:   # last: nothing after it can fail and leave its thread behind
            if worker.opencv_threads is not None:
                # Process-wide: OpenCV's pool on every core would take the loop's core too.
                import cv2

                cv2.setNumThreads(worker.opencv_threads)
            self.worker = DetectionWorker(self.detector, worker.max_rate_hz)

    def frame(self) -> SessionFrame:
        rs = self._rs
        while True:
            try:
                frames = self.align.process(self.pipeline.wait_for_frames())
            except RuntimeError as exc:   # unplugged, or no frame within librealsense's wait
                raise CameraError(f"the camera stopped streaming: {exc}") from None
            accel = frames.first_or_default(rs.stream.accel)
            if accel:
                data = accel.as_motion_frame().get_motion_data()
                self._accel.append(np.array([data.x, data.y, data.z]))
            gyro = frames.first_or_default(rs.stream.gyro)
            if gyro and self._pose is not None:
                data = gyro.as_motion_frame().get_motion_data()
                stamp = gyro.get_timestamp() / 1e3
                if self._gyro_t is not None:
                    # The rate about the world's vertical: the camera-frame rate onto the
                    # world's z axis as seen from the camera (the pose's third row).
                    up = self._pose[2, :3]
                    self._gyro_yaw += float(up @ np.array([data.x, data.y, data.z])) \
                        * (stamp - self._gyro_t)
                self._gyro_t = stamp
            depth_frame, color_frame = frames.get_depth_frame(), frames.get_color_frame()
            if not depth_frame or not color_frame:
                continue
            if self._pose is None and len(self._accel) < self.config.realsense.levelling_samples:
                continue   # hold still: the first pose needs gravity
            break
        t = frames.get_timestamp() / 1e3
        self.t0 = t if self.t0 is None else self.t0
        raw = np.asanyarray(depth_frame.get_data()).copy()
        color = np.asanyarray(color_frame.get_data()).copy()
        current = self.odometry.frame(color, raw)
        if self._pose is None:
            samples = self.config.realsense.levelling_samples
            self._pose = levelling_pose(np.mean(self._accel[-samples:], axis=0),
                                        self.config.cane.mount_height_m)
        elif self._previous is not None:
            motion = self.odometry.motion(self._previous, current)
            if motion is None:
                log.warning("RGB-D odometry lost at t=%.2f s", t - self.t0)
            else:
                self._pose = self._pose @ motion
        self._previous = current
        depth = raw.astype(np.float32) * np.float32(self.depth_scale)
        bgr = color[:, :, ::-1].copy()   # the backend takes BGR
        earlier: tuple[EarlierDetections, ...] = ()
        if self.worker is None:
            detections = self.detector.detect(bgr)
        else:   # the detector on its worker: this frame's detections come with a later one
            detections = []
            self.worker.submit(DetectionJob(self._frames, t - self.t0, bgr,
                                            (depth, self._pose.copy())))
            earlier = tuple(
                EarlierDetections(self._frames - done.job.index, done.job.context[0],
                                  self.intrinsics, done.job.context[1], done.detections,
                                  done.job.t)
                for done in self.worker.results())
        self._frames += 1
        gyro_yaw, self._gyro_yaw = self._gyro_yaw, 0.0
        return SessionFrame(t - self.t0, depth, self.intrinsics, self._pose.copy(), detections,
                            gyro_yaw=gyro_yaw if self._gyro_t is not None else None,
                            gyro_yaw_sigma_rad=math.radians(
                                self.config.realsense.gyro_yaw_sigma_deg),
                            earlier=earlier)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()
        self.pipeline.stop()


def open_realsense(argument: str | None, config: SeatcaneConfig) -> RealSenseSource:
    """``realsense[:SERIAL]``: the camera with that serial number (default: the only one)."""
    return RealSenseSource(config, serial=argument)
