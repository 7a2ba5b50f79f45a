"""RealSense recordings made from other frames: a TUM folder as a ``.db3`` that
``bag:FILE`` plays back through librealsense, as if a D4xx had recorded it.

librealsense's software device stands in for the camera: a depth sensor (z16, its
``depth_units`` the frames' scale), a colour sensor (rgb8) and a motion module (the
accelerometer's own readings in the optical frame, or one reading per frame: gravity's up
times g, as a D4xx reads at rest), every stream with the same intrinsics (the frames are
registered already) and identity extrinsics; ``rs.recorder`` writes what is pushed
(STACK_NOTES.md §7). Pushing waits a moment after the sensors start, or the recorder misses
the first frames.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from seatcane.sources import SourceError
from seatcane.sources.camera import RawFrame
from seatcane.sources.realsense import _import_realsense
from seatcane_common.pinhole import PinholeLike

log = logging.getLogger(__name__)

STANDARD_GRAVITY = 9.80665
RECORDER_SETTLE_S = 0.5
# The accelerometer's readings from this long before the first frame go in (as if the
# recording had begun just before it), not the whole file's: a TUM accelerometer file spans
# its sequence, and a tail's first frame came after 12 s of readings (6,000 of them) that a
# playback then spent seconds handing over before its first video frame.
MOTION_LEAD_S = 0.5


def write_db3(frames: Iterable[RawFrame], intrinsics: PinholeLike, depth_units_m: float,
              path: Path, fps: int = 30,
              accelerometer: NDArray[np.float64] | None = None) -> int:
    """Record ``frames`` to ``path`` (.db3); the number of frames written. The
    accelerometer's readings (rows: stamp s, x, y, z in m/s², the optical frame) go in as
    they were, each before the frame after it; without them, each frame's ``up_camera``
    times g."""
    rs = _import_realsense()
    path = Path(path)
    if path.suffix != ".db3":
        raise SourceError(f"{path}: librealsense records to .db3 (rosbag2)")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    k = rs.intrinsics()
    k.width, k.height = int(intrinsics.width), int(intrinsics.height)
    k.fx, k.fy = float(intrinsics.fx), float(intrinsics.fy)
    k.ppx, k.ppy = float(intrinsics.ppx), float(intrinsics.ppy)
    k.model, k.coeffs = rs.distortion.none, [0.0] * 5
    device = rs.software_device()
    depth_sensor = device.add_sensor("Depth")
    color_sensor = device.add_sensor("Color")
    motion_sensor = device.add_sensor("Motion Module")
    depth_profile = depth_sensor.add_video_stream(_video(rs, rs.stream.depth, rs.format.z16, 2,
                                                         0, k, fps))
    depth_sensor.add_read_only_option(rs.option.depth_units, float(depth_units_m))
    color_profile = color_sensor.add_video_stream(_video(rs, rs.stream.color, rs.format.rgb8,
                                                         3, 1, k, fps))
    accel = rs.motion_stream()
    accel.type, accel.index, accel.uid, accel.fps = rs.stream.accel, 0, 2, fps
    accel.fmt, accel.intrinsics = rs.format.motion_xyz32f, rs.motion_device_intrinsic()
    accel_profile = motion_sensor.add_motion_stream(accel)
    identity = rs.extrinsics()
    identity.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    identity.translation = [0.0, 0.0, 0.0]
    depth_profile.register_extrinsics_to(color_profile, identity)
    recorder = rs.recorder(str(path), device)
    sensors = ((depth_sensor, depth_profile), (color_sensor, color_profile),
               (motion_sensor, accel_profile))
    for sensor, profile in sensors:
        sensor.open(profile)
        sensor.start(lambda frame: None)
    time.sleep(RECORDER_SETTLE_S)
    written = 0
    motion_number = 0
    previous_t: float | None = None

    def push_motion(stamp_s: float, xyz: Iterable[float]) -> None:
        nonlocal motion_number
        reading = rs.software_motion_frame()
        vector = rs.vector()
        vector.x, vector.y, vector.z = (float(v) for v in xyz)
        reading.data, reading.timestamp = vector, stamp_s * 1e3
        reading.frame_number, reading.domain = motion_number, rs.timestamp_domain.hardware_clock
        reading.profile = accel_profile.as_motion_stream_profile()
        motion_sensor.on_motion_frame(reading)
        motion_number += 1

    try:
        for number, frame in enumerate(frames):
            stamp_ms = frame.t * 1e3
            if previous_t is None:
                previous_t = frame.t - MOTION_LEAD_S
            if accelerometer is not None:
                due = (accelerometer[:, 0] > previous_t) & (accelerometer[:, 0] <= frame.t)
                for row in accelerometer[due]:
                    push_motion(float(row[0]), row[1:])
            elif frame.up_camera is not None:
                push_motion(frame.t, np.asarray(frame.up_camera) * STANDARD_GRAVITY)
            previous_t = frame.t
            for sensor, profile, pixels, bpp in (
                    (depth_sensor, depth_profile, frame.depth, 2),
                    (color_sensor, color_profile, frame.color, 3)):
                video = rs.software_video_frame()
                video.pixels = np.ascontiguousarray(pixels)
                video.bpp, video.stride = bpp, int(intrinsics.width) * bpp
                video.timestamp, video.frame_number = stamp_ms, number
                video.domain = rs.timestamp_domain.hardware_clock
                video.profile = profile.as_video_stream_profile()
                sensor.on_video_frame(video)
            written += 1
    finally:
        for sensor, _ in sensors:
            sensor.stop()
            sensor.close()
        del recorder   # the file is complete once the recorder is gone
    log.info("wrote %s: %d frames", path, written)
    return written


def _video(rs: object, kind: object, fmt: object, bpp: int, uid: int, k: object, fps: int
           ) -> object:
    stream = rs.video_stream()  # type: ignore[attr-defined]
    stream.type, stream.index, stream.uid = kind, 0, uid
    stream.width, stream.height = k.width, k.height  # type: ignore[attr-defined]
    stream.fps, stream.bpp, stream.fmt, stream.intrinsics = fps, bpp, fmt, k
    return stream


def tum_to_db3(folder: Path | str, path: Path, intrinsics: tuple[float, float, float, float]
               | None = None, frames: int | None = None) -> int:
    """A TUM folder's frames (and its accelerometer) as a RealSense recording."""
    from seatcane.sources.tum import TUM_DEPTH_UNITS_PER_M, load_tum_folder
    from seatcane_common.pinhole import Intrinsics

    tum = load_tum_folder(folder)
    chosen = tum.frames[:frames]
    rgb, _ = chosen[0].read()
    fx, fy, cx, cy = intrinsics or tum.intrinsics or (517.3, 516.5, 318.6, 255.3)
    camera = Intrinsics(rgb.shape[1], rgb.shape[0], fx, fy, cx, cy)

    def raw_frames() -> Iterable[RawFrame]:
        for frame in chosen:
            color, depth = frame.read()
            yield RawFrame(frame.t, color, depth, tum.up_at(frame.t))

    # The accelerometer's own readings (about 500 a second), as a D4xx records its IMU: the
    # source averages them over the window before each frame, as the folder's reader does.
    return write_db3(raw_frames(), camera, 1.0 / TUM_DEPTH_UNITS_PER_M, path,
                     accelerometer=tum.accelerometer)
