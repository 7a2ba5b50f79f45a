"""A RealSense D4xx on the cane, live or played back from a recording (pyrealsense2, the
``realsense`` extra): ``realsense[:SERIAL]`` and ``bag:FILE``.

Live: colour and depth at 848×480, 30 Hz, the accelerometer and gyro; ``record_file``
(``seatcane run --source realsense --record FILE``) wraps the camera in librealsense's
recorder, which writes the streams to a ``.db3`` as they come. A recording (``.db3``,
rosbag2 — what librealsense 2.59 records — or a legacy ROS1 ``.bag``) is opened by
librealsense's own playback (``context.load_device``): at the recorded rate with
``--realtime``, else every frame in turn. After the device is opened both are the same code:
each sensor's frames go by callback into one queue (librealsense's syncer, and the pipeline
built on it, lost a recording's first frame — always, or three runs in four), depth and
colour are paired by stamp within half a frame, depth is mapped into the colour camera
(``align_depth_to_color``; not at all when it is registered already) and each frame is used
once. The accelerometer levels the first frame and then the tilt (``sources.camera``); the
gyro's rate about the vertical, integrated between frames, enters the factor graph as
heading factors (librealsense dropped the T265's pose stream in 2.54.1: there is no
tracking camera).

Without a camera here, the tests cover the clear errors and play back ``.db3`` files made
from the real TUM frames (``seatcane.sources.bag_writer``).
"""

from __future__ import annotations

import contextlib
import datetime
import logging
import math
import queue
import threading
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
from seatcane_common.pinhole import Intrinsics, PinholeLike
from slam.errors import SlamError
from slam.odometry.tracker import level_pose

log = logging.getLogger(__name__)

# A playback that delivers nothing for this long has ended (or its file is broken); before
# its first frame it may take longer (the file opened and indexed, on a loaded machine).
PLAYBACK_WAIT_MS = 2000
PLAYBACK_FIRST_WAIT_MS = 10000
# A playback that is not in real time holds each frame until the motion readings up to its
# moment are in (each sensor has its own thread, and a frame read before its readings is a
# frame read differently), but no longer than this: a recording's motion may end early.
PLAYBACK_MOTION_WAIT_S = 2.0
PLAYBACK_MOTION_QUIET_S = 0.05
LIVE_WAIT_MS = 5000
# The first frame waits this long at most for a reading of gravity to level it by.
GRAVITY_WAIT_S = 1.0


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


# Frames waiting between librealsense's callbacks and the loop: a playback that is not in
# real time waits while the queue is full (it reads as fast as the loop takes frames).
QUEUE_FRAMES = 16


def align_depth_to_color(depth: NDArray[np.uint16], depth_scale_m: float,
                         depth_k: PinholeLike, color_k: PinholeLike,
                         rotation: NDArray[np.float64], translation_m: NDArray[np.float64]
                         ) -> NDArray[np.uint16]:
    """Depth (raw units of ``depth_scale_m`` metres) in the colour camera's pixels: each
    depth pixel deprojected, moved by the depth → colour extrinsics (``rotation`` 3×3,
    ``translation_m``), projected; where several land on one colour pixel the nearest wins;
    colour pixels that none lands on are 0 (lens distortion is not modelled)."""
    rows, cols = np.nonzero(depth)
    z = depth[rows, cols].astype(np.float64) * depth_scale_m
    points = np.column_stack([(cols - depth_k.ppx) / depth_k.fx * z,
                              (rows - depth_k.ppy) / depth_k.fy * z, z])
    moved = points @ np.asarray(rotation, dtype=np.float64).T + np.asarray(translation_m)
    moved = moved[moved[:, 2] > 0]
    u = np.rint(color_k.fx * moved[:, 0] / moved[:, 2] + color_k.ppx).astype(np.int64)
    v = np.rint(color_k.fy * moved[:, 1] / moved[:, 2] + color_k.ppy).astype(np.int64)
    width, height = int(color_k.width), int(color_k.height)
    inside = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    empty = np.iinfo(np.uint16).max
    out = np.full(width * height, empty, dtype=np.uint16)
    raw = np.clip(np.rint(moved[inside, 2] / depth_scale_m), 1, empty - 1).astype(np.uint16)
    np.minimum.at(out, v[inside] * width + u[inside], raw)
    out[out == empty] = 0
    return out.reshape(height, width)


def _import_realsense() -> Any:
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found, import-untyped, unused-ignore]
    except ImportError:
        raise CameraError("pyrealsense2 is not installed: pip install 'seatcane[realsense]'") \
            from None
    return rs


class _Frames:
    """Every sensor's frames, by callback: video into one queue (with the time each
    arrived), motion readings into another (small and many: they never push video out)."""

    def __init__(self, rs: Any, sensors: list[tuple[Any, list[Any]]], real_time: bool,
                 playback: Any = None) -> None:
        self._motion_kinds = (rs.stream.accel, rs.stream.gyro)
        self.queue: queue.Queue[tuple[Any, float]] = queue.Queue(maxsize=QUEUE_FRAMES)
        self.motion: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self.real_time = real_time
        self.closed = threading.Event()
        self._lock = threading.Lock()
        self.dropped = 0          # video frames a live camera's queue let go
        self.sensors = sensors
        # A playback's first timestamp per stream, until the stream has gone past it: what
        # the seek to the file's start hands over a second time (an item read before the
        # pause took hold) is not taken twice. Only then: a recording's own repeated or
        # backward stamps (a D435i's IMU has them) are the recording's, kept.
        self._first_ms: dict[tuple[Any, int], float] | None = None if playback is None else {}
        started: list[Any] = []
        try:
            for sensor, profiles in sensors:
                sensor.open(profiles)
                started.append(sensor)
            if playback is not None:
                # A playback reads its file from the first sensor's start and hands a sensor
                # not started yet nothing: the readings of the moments before the last
                # sensor's start were lost, as many as the starts' timing made (0 to all
                # 250 accelerometer readings before the TUM scan's first frame, which then
                # levelled by other readings: a chair 0.5 m off). Paused while the sensors
                # start, read again from the file's start, it hands every sensor all.
                playback.pause()
            for sensor, _ in sensors:
                sensor.start(self._arrived)
            if playback is not None:
                playback.seek(datetime.timedelta(0))
                playback.resume()
        except BaseException:   # nobody else holds the sensors to stop them
            self.sensors = [(sensor, []) for sensor in started]
            self.close()
            raise

    def _arrived(self, frame: Any) -> None:
        profile = frame.get_profile()
        kind = profile.stream_type()
        if self._first_ms is not None:
            # Each stream has its one dispatching thread: no lock for its own entry.
            stream = (kind, profile.stream_index())
            first = self._first_ms.get(stream)
            stamp_ms = frame.get_timestamp()
            if first is None:
                self._first_ms[stream] = stamp_ms
            elif first != -math.inf:
                if stamp_ms <= first:
                    return
                self._first_ms[stream] = -math.inf   # past its start: no more checks
        if kind in self._motion_kinds:
            # Read out now, not kept: a playback waits for its frames' memory to come back.
            data = frame.as_motion_frame().get_motion_data()
            self.motion.put((kind, frame.get_timestamp() / 1e3,
                             np.array([data.x, data.y, data.z])))
            return
        frame.keep()   # librealsense reuses a frame's memory once its callback returns
        item = (frame, time.perf_counter())
        if self.real_time:   # a camera waits for nobody: the oldest waiting frame goes
            with self._lock:
                while True:
                    try:
                        self.queue.put_nowait(item)
                        return
                    except queue.Full:
                        with contextlib.suppress(queue.Empty):
                            self.queue.get_nowait()
                            self.dropped += 1   # under the lock already
        while not self.closed.is_set():   # a recording waits for the loop
            try:
                self.queue.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def count_drop(self) -> None:
        with self._lock:
            self.dropped += 1

    def get(self, timeout_s: float) -> tuple[Any, float] | None:
        try:
            return self.queue.get(timeout=timeout_s)
        except queue.Empty:
            return None

    def motion_readings(self) -> list[Any]:
        readings = []
        while True:
            try:
                readings.append(self.motion.get_nowait())
            except queue.Empty:
                return readings

    def close(self) -> None:
        self.closed.set()
        for sensor, _ in self.sensors:
            for step in (sensor.stop, sensor.close):
                # A sensor already stopped (a playback at its end) says so by raising.
                with contextlib.suppress(RuntimeError):
                    step()
        self.sensors = []   # the last references: a recorder finishes its file when freed


def _pick(rs: Any, sensors: list[Any], kind: Any, formats: tuple[Any, ...],
          size: tuple[int, int, int] | None) -> tuple[Any, Any] | None:
    """The sensor and profile of a stream: ``kind`` in one of ``formats``, at ``size``
    (width, height, fps) when given."""
    for sensor in sensors:
        for profile in sensor.get_stream_profiles():
            if profile.stream_type() != kind or profile.format() not in formats:
                continue
            if size is not None and profile.is_video_stream_profile():
                video = profile.as_video_stream_profile()
                if (video.width(), video.height(), profile.fps()) != size:
                    continue
            return sensor, profile
    return None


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
        if config.source.poses is PoseMode.GROUNDTRUTH:
            raise SourceError("a RealSense stream carries no ground truth: use --poses "
                              "odometry")
        self.playback = None
        if self.file is not None:
            if not self.file.is_file():
                raise SourceError(f"{self.file}: no such recording")
            if self.file.suffix not in (".db3", ".bag"):
                raise SourceError(f"{self.file}: a RealSense recording is a .db3 (rosbag2) or "
                                  "a .bag (ROS1) file")
            what = str(self.file)
            try:
                device = rs.context().load_device(str(self.file))
                self.playback = device.as_playback()
                self.playback.set_real_time(config.source.realtime)
            except RuntimeError as exc:
                raise SourceError(f"{what}: not a readable recording: {exc}") from None
            size = None
        else:
            what = "the camera"
            devices = list(rs.context().query_devices())
            if not devices:
                raise CameraError("no RealSense camera is connected (check the USB 3 cable)")
            if serial is not None:
                devices = [d for d in devices
                           if d.get_info(rs.camera_info.serial_number) == serial]
                if not devices:
                    raise CameraError(f"no RealSense camera with serial number {serial}")
            device = devices[0]
            if config.source.record_file is not None:
                target = Path(config.source.record_file)
                try:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.unlink(missing_ok=True)
                    device = rs.recorder(str(target), device)
                except (OSError, RuntimeError) as exc:
                    raise CameraError(f"{target}: cannot record there: {exc}") from None
            size = (camera.width, camera.height, camera.fps)
        try:
            sensors = list(device.query_sensors())
        except RuntimeError as exc:
            raise SourceError(f"{what}: has no sensors to read: {exc}") from None
        depth = _pick(rs, sensors, rs.stream.depth, (rs.format.z16,), size)
        color = _pick(rs, sensors, rs.stream.color, (rs.format.rgb8, rs.format.bgr8), size)
        if depth is None:
            raise SourceError(f"{what}: has no depth stream (z16"
                              + ("" if size is None else f" at {size[0]}×{size[1]}, {size[2]} Hz")
                              + ")")
        if color is None:
            raise SourceError(f"{what}: has no colour stream (rgb8 or bgr8"
                              + ("" if size is None else f" at {size[0]}×{size[1]}, {size[2]} Hz")
                              + ")")
        motion = [m for m in (_pick(rs, sensors, rs.stream.accel, (rs.format.motion_xyz32f,),
                                    None),
                              _pick(rs, sensors, rs.stream.gyro, (rs.format.motion_xyz32f,),
                                    None)) if m is not None]
        depth_profile = depth[1].as_video_stream_profile()
        color_profile = color[1].as_video_stream_profile()
        self.bgr = color[1].format() == rs.format.bgr8
        self.depth_scale = float(depth[0].as_depth_sensor().get_depth_scale())
        if not math.isfinite(self.depth_scale) or self.depth_scale <= 0:
            raise SourceError(f"{what}: a depth scale of {self.depth_scale}")
        self.intrinsics = Intrinsics.of(color_profile.get_intrinsics())
        self._depth_k = Intrinsics.of(depth_profile.get_intrinsics())
        try:
            extrinsics = depth_profile.get_extrinsics_to(color_profile)
            # librealsense's rotation is column-major.
            self._rotation = np.asarray(extrinsics.rotation, dtype=np.float64).reshape(3, 3).T
            self._translation = np.asarray(extrinsics.translation, dtype=np.float64)
        except RuntimeError:
            self._rotation, self._translation = np.eye(3), np.zeros(3)
        # Depth registered to colour already (the same intrinsics, no offset: a recording of
        # registered frames) is used as it is: mapping it would only resample it.
        self.registered = self._depth_k == self.intrinsics and np.allclose(
            self._rotation, np.eye(3), atol=1e-9) and np.allclose(self._translation, 0.0,
                                                                    atol=1e-9)
        # The detector before the streams start: a missing model is reported first.
        self.detector = make_detector(config.semantics.detector,
                                      segmenter=config.semantics.segmenter)
        worker = config.semantics.worker
        live_rate = worker.max_rate_hz if config.source.realtime and worker.enabled else None
        if live_rate is not None and worker.opencv_threads is not None:
            import cv2  # process-wide: OpenCV's pool would take the loop's core too

            cv2.setNumThreads(worker.opencv_threads)
        # The D4xx's own odometry range (its depth error passes 8 cm beyond 4 m).
        tracking = config.odometry.updated(depth_max_m=camera.odometry_depth_max_m)
        self.camera = CameraFrames(
            self.intrinsics, 1.0 / self.depth_scale, PoseMode.ODOMETRY, self.detector,
            tracking, config.source.camera_height_m, config.cane.mount_height_m,
            worker_rate_hz=live_rate, worker_nice=worker.nice, pin_cores=worker.pin_cores,
            gyro_yaw_sigma_rad=math.radians(camera.gyro_yaw_sigma_deg))
        by_sensor: dict[int, tuple[Any, list[Any]]] = {}
        for sensor, profile in [depth, color, *motion]:
            by_sensor.setdefault(id(sensor), (sensor, []))[1].append(profile)
        try:
            self.frames = _Frames(rs, list(by_sensor.values()), config.source.realtime,
                                  self.playback)
        except RuntimeError as exc:
            self.camera.close()
            raise (CameraError if self.file is None else SourceError)(
                f"{what}: would not stream: {exc}") from None
        except BaseException:
            self.camera.close()   # the worker stopped and the loop's cores given back
            raise
        self._what = what
        self._device: Any = device   # a recorder's, freed on close
        self._accel: deque[tuple[float, NDArray[np.float64]]] = deque(
            maxlen=max(camera.levelling_samples, 4000))
        self._gyro_t: float | None = None
        self._gyro_yaw = 0.0
        self._depth_frame: Any = None
        self._color_frame: Any = None
        self._has_accel = any(m[1].stream_type() == rs.stream.accel for m in motion)
        self._gyro: deque[tuple[float, NDArray[np.float64]]] = deque(maxlen=20000)
        self._period_ms = 1e3 / camera.fps
        self.frames_read = 0
        # The newest reading of each motion stream: each has its own thread, so a frame's
        # readings are all in once every stream has one after it.
        self._motion_newest_s = {profile.stream_type(): -math.inf for _, profile in motion}
        # Whether to hold frames for their motion readings (see PLAYBACK_MOTION_WAIT_S).
        self._await_readings = bool(motion) and self.playback is not None \
            and not config.source.realtime

    @property
    def start(self) -> CameraStart | None:
        return self.camera.start

    @property
    def loop_cores(self) -> frozenset[int] | None:
        """The cores the loop reading this source runs on (``run_session`` pins it)."""
        return self.camera.loop_cores

    @property
    def dropped(self) -> int:
        return self.frames.dropped

    def _motion(self, kind: Any, stamp: float, reading: NDArray[np.float64]) -> None:
        self._motion_newest_s[kind] = max(self._motion_newest_s.get(kind, -math.inf), stamp)
        if kind == self._rs.stream.accel:
            self._accel.append((stamp, reading))
        else:
            self._gyro.append((stamp, reading))

    def _gyro_until(self, t: float) -> float | None:
        """The heading change from the gyro's readings up to ``t`` since the last frame's
        (a playback may deliver readings ahead of the frames)."""
        pose = self.camera.tracker.pose
        while self._gyro and self._gyro[0][0] <= t:
            stamp, reading = self._gyro.popleft()
            if pose is not None and self._gyro_t is not None:
                # The rate about the world's vertical: the camera-frame rate onto the world's
                # z axis as seen from the camera (the pose's third row).
                self._gyro_yaw += float(pose[2, :3] @ reading) * (stamp - self._gyro_t)
            self._gyro_t = stamp
        if self._gyro_t is None or pose is None:
            return None
        yaw, self._gyro_yaw = self._gyro_yaw, 0.0
        return yaw

    def _up(self, t: float, after_s: float = 0.0) -> NDArray[np.float64] | None:
        """The accelerometer's mean over the window before ``t`` (and ``after_s`` after:
        the first frame takes a reading just after it too, a playback's first motion frame
        being lost now and then)."""
        recent = []
        for stamp, reading in reversed(self._accel):   # in time order: newest first
            if stamp <= t - ACCELEROMETER_WINDOW_S:
                break
            if stamp <= t + after_s:
                recent.append(reading)
        return np.mean(recent, axis=0) if recent else None

    def _ended(self) -> bool:
        return self.playback is not None and \
            self.playback.current_status() == self._rs.playback_status.stopped

    def _drain_motion(self) -> None:
        for kind, stamp, reading in self.frames.motion_readings():
            self._motion(kind, stamp, reading)

    def _next_pair(self) -> tuple[Any, Any, float]:
        """The next depth and colour frames of one moment, and when the later arrived."""
        rs = self._rs
        waited = 0.0
        while True:
            item = self.frames.get(0.1)
            if item is None:
                waited += 100.0
                if self._ended() and self.frames.queue.empty():
                    raise EOFError
                limit = LIVE_WAIT_MS if self.playback is None else \
                    PLAYBACK_FIRST_WAIT_MS if self.frames_read == 0 else PLAYBACK_WAIT_MS
                if waited >= limit:
                    if self.playback is not None:
                        if self.frames_read == 0:
                            raise SourceError(f"{self._what}: no frame could be read from it")
                        raise EOFError
                    raise CameraError(f"the camera stopped streaming: no frame for "
                                      f"{limit / 1e3:.0f} s")
                continue
            waited = 0.0
            frame, arrived = item
            if frame.get_profile().stream_type() == rs.stream.depth:
                self._depth_frame = (frame, arrived)
            else:
                self._color_frame = (frame, arrived)
            if self._depth_frame is None or self._color_frame is None:
                continue
            (depth, depth_at), (color, color_at) = self._depth_frame, self._color_frame
            gap = depth.get_timestamp() - color.get_timestamp()
            if abs(gap) > self._period_ms / 2:   # of different moments: the older goes
                if gap > 0:
                    self._color_frame = None
                else:
                    self._depth_frame = None
                continue
            self._depth_frame = self._color_frame = None
            return depth, color, max(depth_at, color_at)

    def _pair(self) -> tuple[Any, Any, float]:
        """The next pair; live, the newest one waiting (the older ones are dropped, as a
        camera drops what nobody took)."""
        pair = self._next_pair()
        while self.playback is None and not self.frames.queue.empty():
            try:
                pair = self._next_pair()
            except (EOFError, CameraError):
                break
            self.frames.count_drop()
        self._drain_motion()
        return pair

    def _await_gravity(self, t: float) -> None:
        """Wait until an accelerometer reading of the window about ``t`` is in (each
        sensor has its own thread: the motion frames of a moment may come after its video
        frames)."""
        deadline = time.perf_counter() + GRAVITY_WAIT_S
        while self._up(t, ACCELEROMETER_WINDOW_S) is None and time.perf_counter() < deadline:
            self._drain_motion()
            if self._up(t, ACCELEROMETER_WINDOW_S) is not None or self._ended():
                return
            time.sleep(0.01)

    def _await_motion(self, t: float) -> None:
        """Hold a playback's frame at ``t`` until every motion stream has a reading after it
        (so all before it are in) or, once the file has been read to its end, until the
        motion threads have handed over what they still held; a recording whose readings
        stop short is waited for once."""
        deadline = time.perf_counter() + PLAYBACK_MOTION_WAIT_S
        quiet_since: float | None = None
        while True:
            before = tuple(self._motion_newest_s.values())
            self._drain_motion()
            if min(self._motion_newest_s.values()) > t:
                return
            now = time.perf_counter()
            if self._ended():
                # The reader is done, the motion thread may not be: it is once it has been
                # quiet for a while (its callbacks take microseconds each).
                if quiet_since is None or tuple(self._motion_newest_s.values()) != before:
                    quiet_since = now
                elif now - quiet_since >= PLAYBACK_MOTION_QUIET_S:
                    return
            if now >= deadline:
                log.warning("%s: no motion reading after %.3f s: frames play on without "
                            "waiting for them", self._what, t)
                self._await_readings = False
                return
            time.sleep(0.002)

    def frame(self) -> SessionFrame | None:
        while True:
            try:
                depth_frame, color_frame, received = self._pair()
            except EOFError:
                return None
            if self._await_readings:
                # Up to the frame only: the reader runs a 16-frame queue ahead (0.12 s at
                # 90 Hz), and readings after the first frame are only a fall-back
                # (_await_gravity waits for those).
                self._await_motion(depth_frame.get_timestamp() / 1e3)
            if self._has_accel and self.camera.tracker.pose is None:
                self._await_gravity(depth_frame.get_timestamp() / 1e3)
            if self._has_accel and self.camera.tracker.pose is None \
                    and self.playback is None \
                    and len(self._accel) < self.config.realsense.levelling_samples:
                continue   # hold still: the first pose needs gravity (a D435 has no IMU)
            break
        self.frames_read += 1
        t = depth_frame.get_timestamp() / 1e3
        raw = np.asanyarray(depth_frame.get_data()).copy()
        if not self.registered:
            raw = align_depth_to_color(raw, self.depth_scale, self._depth_k, self.intrinsics,
                                       self._rotation, self._translation)
        color = np.asanyarray(color_frame.get_data()).copy()
        if self.bgr:
            color = np.ascontiguousarray(color[:, :, ::-1])
        first = self.camera.tracker.pose is None
        # The window before the frame, as the folder reader and a live camera have it; the
        # first frame falls back on readings just after it when none came before (a
        # playback's first motion frame is lost now and then). Readings after a moving
        # camera's frame are of another tilt: the TUM rpy scan's first levelling 0.2 s late
        # put a chair 26 cm off the folder's.
        up = self._up(t)
        if up is None and first:
            up = self._up(t, ACCELEROMETER_WINDOW_S)
        if up is not None and first:
            levelling_pose(up, 1.0)   # a clear error when the reading is no gravity
        return self.camera.frame(RawFrame(t, color, raw, up, self._gyro_until(t),
                                          received_s=received))

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        self.frames.close()
        self.camera.close()
        # A recorder writes the last of its file when it is freed: nothing may hold it.
        self._device = None


def open_realsense(argument: str | None, config: SeatcaneConfig) -> RealSenseSource:
    """``realsense[:SERIAL]``: the camera with that serial number (default: the only one)."""
    return RealSenseSource(config, serial=argument)


def open_bag(argument: str | None, config: SeatcaneConfig) -> RealSenseSource:
    """``bag:FILE``: a RealSense recording (.db3 or .bag) played back."""
    if argument is None:
        raise SourceError("bag: needs the file, e.g. bag:runs/cafe.db3")
    return RealSenseSource(config, file=argument)
