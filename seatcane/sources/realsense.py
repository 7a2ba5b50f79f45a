"""A RealSense D4xx on the cane, live or played back from a recording (pyrealsense2, the
``realsense`` extra): ``realsense[:SERIAL]`` and ``bag:FILE``.

Live: colour and depth at 848×480, 30 Hz, the accelerometer and gyro; ``record_file``
(``seatcane run --source realsense --record FILE``) has librealsense record the streams to a
``.db3`` as they come. A recording (``.db3``, rosbag2 — what librealsense 2.59 records — or a
legacy ROS1 ``.bag``) is played through librealsense's own playback
(``enable_device_from_file``): at the recorded rate with ``--realtime``, else every frame in
turn. After the device is opened both are the same code: depth aligned to colour, pairs
whose colour and depth stamps are more than half a frame apart skipped (a playback's syncer
hands out a depth frame with the colour before it first), each depth frame used once. The
accelerometer levels the first frame and then the tilt (``sources.camera``); the gyro's rate
about the vertical, integrated between frames, enters the factor graph as heading factors
(librealsense dropped the T265's pose stream in 2.54.1: there is no tracking camera).

Without a camera here, the tests cover the clear errors and play back ``.db3`` files made
from the real TUM frames (``seatcane.sources.bag_writer``).
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seatcane.config import PoseMode, SeatcaneConfig
from seatcane.session.state import SessionFrame, SessionOutput
from seatcane.sources import SourceError
from seatcane.sources.camera import ACCELEROMETER_WINDOW_S, CameraFrames, CameraStart, RawFrame
from seatcane_common.pinhole import Intrinsics
from slam.errors import SlamError
from slam.odometry.tracker import level_pose

log = logging.getLogger(__name__)

# A playback that delivers nothing for this long has ended (or its file is broken).
PLAYBACK_WAIT_MS = 2000
LIVE_WAIT_MS = 5000


class CameraError(SourceError):
    """No camera to stream from (package missing, nothing connected, stream failed)."""


def levelling_pose(accel_camera: NDArray[np.floating], height_m: float) -> NDArray[np.float64]:
    """``T_world_camera`` of the first frame from the accelerometer at rest (optical frame:
    x right, y down, z forward; at rest it reads the specific force, which points up)."""
    reading = np.asarray(accel_camera, dtype=np.float64)
    norm = float(np.linalg.norm(reading))
    if not math.isfinite(norm) or norm < 1.0:
        raise CameraError(f"the accelerometer reads {reading.tolist()}: not at rest under "
                          "gravity")
    try:
        return level_pose(reading, height_m)
    except SlamError as exc:
        raise CameraError(str(exc)) from None


def _registered(depth: Any, color: Any) -> bool:
    """Depth already in the colour camera's pixels: the same intrinsics, no extrinsic."""
    a, b = depth.get_intrinsics(), color.get_intrinsics()
    same = (a.width, a.height) == (b.width, b.height) and all(
        abs(getattr(a, name) - getattr(b, name)) < 1e-6 for name in ("fx", "fy", "ppx", "ppy"))
    try:
        extrinsics = depth.get_extrinsics_to(color)
    except RuntimeError:
        return False
    return same and np.allclose(extrinsics.rotation, np.eye(3).ravel(), atol=1e-9) \
        and np.allclose(extrinsics.translation, 0.0, atol=1e-9)


def _import_realsense() -> Any:
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found, import-untyped, unused-ignore]
    except ImportError:
        raise CameraError("pyrealsense2 is not installed: pip install 'seatcane[realsense]'") \
            from None
    return rs


class RealSenseSource:
    """Frames from a D4xx, or from a recording of one; ``apply`` does nothing (the user
    feels the handle)."""

    def __init__(self, config: SeatcaneConfig, serial: str | None = None,
                 file: Path | str | None = None) -> None:
        from semantics.backends import make_detector

        rs = _import_realsense()
        self._rs = rs
        self.config = config
        self.file = None if file is None else Path(file)
        camera = config.realsense
        if self.file is None and len(rs.context().query_devices()) == 0:
            raise CameraError("no RealSense camera is connected (check the USB 3 cable)")
        stream = rs.config()
        if self.file is not None:
            if not self.file.is_file():
                raise SourceError(f"{self.file}: no such recording")
            if self.file.suffix not in (".db3", ".bag"):
                raise SourceError(f"{self.file}: a RealSense recording is a .db3 (rosbag2) or "
                                  "a .bag (ROS1) file")
            stream.enable_device_from_file(str(self.file), repeat_playback=False)
            what = str(self.file)
        else:
            if serial is not None:
                stream.enable_device(serial)
            stream.enable_stream(rs.stream.depth, camera.width, camera.height, rs.format.z16,
                                 camera.fps)
            stream.enable_stream(rs.stream.color, camera.width, camera.height,
                                 rs.format.rgb8, camera.fps)
            stream.enable_stream(rs.stream.accel)
            stream.enable_stream(rs.stream.gyro)
            if config.source.record_file is not None:
                stream.enable_record_to_file(config.source.record_file)
            what = "the camera"
        # The detector first: a missing model is reported before the camera starts.
        self.detector = make_detector(config.semantics.detector,
                                      segmenter=config.semantics.segmenter)
        if config.source.poses is PoseMode.GROUNDTRUTH:
            raise SourceError("a RealSense stream carries no ground truth: use --poses "
                              "odometry")
        self.pipeline = rs.pipeline()
        try:
            profile = self.pipeline.start(stream)
        except RuntimeError as exc:
            raise (CameraError if self.file is None else SourceError)(
                f"{what}: would not stream: {exc}") from None
        try:
            self.playback = None
            if self.file is not None:
                self.playback = profile.get_device().as_playback()
                self.playback.set_real_time(config.source.realtime)
            kinds = {s.stream_type() for s in profile.get_streams()}
            for needed, name in ((rs.stream.depth, "depth"), (rs.stream.color, "colour")):
                if needed not in kinds:
                    raise SourceError(f"{what}: has no {name} stream")
            self.depth_scale = float(
                profile.get_device().first_depth_sensor().get_depth_scale())
            color_stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
            depth_stream = profile.get_stream(rs.stream.depth).as_video_stream_profile()
            k = color_stream.get_intrinsics()
            # Depth registered to colour already (the same intrinsics, no offset: a recording
            # of registered frames) needs no aligning, which would only resample it.
            self.align = None if _registered(depth_stream, color_stream) \
                else rs.align(rs.stream.color)
            self.intrinsics = Intrinsics.of(k)
            worker = config.semantics.worker
            live_rate = worker.max_rate_hz if config.source.realtime and worker.enabled \
                else None
            if live_rate is not None and worker.opencv_threads is not None:
                import cv2  # process-wide: OpenCV's pool would take the loop's core too

                cv2.setNumThreads(worker.opencv_threads)
            self.camera = CameraFrames(
                self.intrinsics, 1.0 / self.depth_scale, PoseMode.ODOMETRY, self.detector,
                config.odometry, config.source.camera_height_m, config.cane.mount_height_m,
                worker_rate_hz=live_rate,
                gyro_yaw_sigma_rad=math.radians(camera.gyro_yaw_sigma_deg))
        except BaseException:
            self.pipeline.stop()   # nobody else holds the source to close it
            raise
        # (stamp s, reading): enough for the levelling at start and the window after.
        self._accel: deque[tuple[float, NDArray[np.float64]]] = deque(
            maxlen=max(camera.levelling_samples, 1000))
        self._gyro_t: float | None = None
        self._gyro_yaw = 0.0
        self._last_depth: int | None = None
        self._period_ms = 1e3 / camera.fps
        self.frames_read = 0
        self.skipped = 0

    @property
    def start(self) -> CameraStart | None:
        return self.camera.start

    @property
    def dropped(self) -> int:
        return self.skipped

    def _motion(self, frames: Any) -> None:
        rs = self._rs
        accel = frames.first_or_default(rs.stream.accel)
        if accel:
            data = accel.as_motion_frame().get_motion_data()
            self._accel.append((accel.get_timestamp() / 1e3,
                                np.array([data.x, data.y, data.z])))
        gyro = frames.first_or_default(rs.stream.gyro)
        pose = self.camera.tracker.pose
        if gyro and pose is not None:
            data = gyro.as_motion_frame().get_motion_data()
            stamp = gyro.get_timestamp() / 1e3
            if self._gyro_t is not None:
                # The rate about the world's vertical: the camera-frame rate onto the world's
                # z axis as seen from the camera (the pose's third row).
                self._gyro_yaw += float(pose[2, :3] @ np.array([data.x, data.y, data.z])) \
                    * (stamp - self._gyro_t)
            self._gyro_t = stamp

    def _up(self, t: float) -> NDArray[np.float64] | None:
        """The accelerometer's mean over the window before ``t`` (a live start waits for
        ``levelling_samples`` readings, the user holding still)."""
        recent = [r for stamp, r in self._accel if t - ACCELEROMETER_WINDOW_S < stamp <= t]
        return np.mean(recent, axis=0) if recent else None

    def _wait(self) -> Any | None:
        try:
            return self.pipeline.wait_for_frames(
                PLAYBACK_WAIT_MS if self.playback is not None else LIVE_WAIT_MS)
        except RuntimeError as exc:   # unplugged, the file's end, or a broken file
            if self.playback is not None:
                if self.frames_read == 0:
                    raise SourceError(f"{self.file}: no frame could be read from it ({exc})") \
                        from None
                return None
            raise CameraError(f"the camera stopped streaming: {exc}") from None

    def frame(self) -> SessionFrame | None:
        depth_frame = color_frame = None
        number = None
        while True:
            frames = self._wait()
            if frames is None:
                return None
            received = time.perf_counter()
            self._motion(frames)
            depth_frame, color_frame = frames.get_depth_frame(), frames.get_color_frame()
            if not depth_frame or not color_frame:
                continue
            number = depth_frame.get_frame_number()
            if number == self._last_depth:
                continue   # a frame the playback's syncer hands out again
            if abs(depth_frame.get_timestamp() - color_frame.get_timestamp()) \
                    > self._period_ms / 2:
                continue   # the colour of another moment
            if self.camera.tracker.pose is None and self.playback is None \
                    and len(self._accel) < self.config.realsense.levelling_samples:
                continue   # hold still: the first pose needs gravity
            break
        self._last_depth = number
        self.frames_read += 1
        t = depth_frame.get_timestamp() / 1e3
        if self.align is not None:
            frames = self.align.process(frames)
            depth_frame, color_frame = frames.get_depth_frame(), frames.get_color_frame()
        raw = np.asanyarray(depth_frame.get_data()).copy()
        color = np.asanyarray(color_frame.get_data()).copy()
        up = self._up(t)
        if up is not None and self.camera.tracker.pose is None:
            levelling_pose(up, 1.0)   # a clear error when the reading is no gravity
        gyro_yaw, self._gyro_yaw = self._gyro_yaw, 0.0
        return self.camera.frame(RawFrame(
            t, color, raw, up, gyro_yaw if self._gyro_t is not None else None,
            received_s=received))

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        self.camera.close()
        self.pipeline.stop()


def open_realsense(argument: str | None, config: SeatcaneConfig) -> RealSenseSource:
    """``realsense[:SERIAL]``: the camera with that serial number (default: the only one)."""
    return RealSenseSource(config, serial=argument)


def open_bag(argument: str | None, config: SeatcaneConfig) -> RealSenseSource:
    """``bag:FILE``: a RealSense recording (.db3 or .bag) played back."""
    if argument is None:
        raise SourceError("bag: needs the file, e.g. bag:runs/cafe.db3")
    return RealSenseSource(config, file=argument)
