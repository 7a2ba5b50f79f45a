"""A TUM RGB-D folder as a frame source (``tum:DIR``).

The folder holds ``rgb.txt`` and ``depth.txt`` (stamp and file per line), optionally an
association list (``associations.txt``, ``associate.txt``, ``rgbd_assoc.txt`` or
``subset_associations.txt``: ``stamp rgb-file stamp depth-file`` per line, what the
benchmark's ``associate.py`` writes), ``groundtruth.txt`` (motion capture: ``stamp tx ty tz
qx qy qz qw``, the colour camera's optical frame in the mocap world), ``accelerometer.txt``
(``stamp ax ay az``, the Kinect's) and ``intrinsics.txt`` (one line ``fx fy cx cy`` in
pixels; the folder's camera). Where an association list is present it pairs the frames;
otherwise colour and depth are paired by the nearest stamp within 20 ms (the benchmark's
rule). Every file a list names must be there: a trimmed copy of a sequence carries its own
association list of the frames it kept. Depth PNGs store 5000 units per metre.

Poses are the odometry's, levelled by the accelerometer (``PoseMode.ODOMETRY``), or the
motion capture's interpolated at each colour stamp — linear in position, spherical in
rotation — moved so the first frame's camera stands at the world's origin facing along x
(``GROUNDTRUTH``; only the frames the capture covers). Detections are the configured
detector's on the colour image.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from seatcane.config import PoseMode, SeatcaneConfig
from seatcane.session.state import SessionFrame, SessionOutput
from seatcane.sources.camera import ACCELEROMETER_WINDOW_S, CameraFrames, CameraStart, RawFrame
from seatcane.sources.recording import RecordingError
from seatcane_common.pinhole import Intrinsics
from semantics.detector import Detector

log = logging.getLogger(__name__)

TUM_DEPTH_UNITS_PER_M = 5000.0
MAX_PAIR_DIFFERENCE_S = 0.02
ASSOCIATION_LISTS = ("associations.txt", "associate.txt", "rgbd_assoc.txt",
                     "subset_associations.txt")
INTRINSICS_FILE = "intrinsics.txt"
# The Kinect's accelerometer as TUM logs it, against the colour camera's optical frame (x
# right, y down, z forward): x and y reversed. Checked on fr1_rpy against the motion capture:
# the readings of the last 0.2 s averaged lie a median 6.6° (at most 15°) from the true up —
# hand motion, the sensor's quantisation, the window's lag; the tracker's filter averages
# them down over frames.
ACCELEROMETER_TO_OPTICAL = np.array([-1.0, -1.0, 1.0])


@dataclass(frozen=True)
class TumFrame:
    t: float
    rgb: Path
    depth: Path
    T_world_camera: NDArray[np.float64] | None   # ground truth, when the mocap covers t

    def read(self) -> tuple[NDArray[np.uint8], NDArray[np.uint16]]:
        """(RGB image, raw depth: 5000 units per metre, 0 where there is none)."""
        bgr = cv2.imread(str(self.rgb), cv2.IMREAD_COLOR)
        raw = cv2.imread(str(self.depth), cv2.IMREAD_UNCHANGED)
        if bgr is None:
            raise RecordingError(f"{self.rgb}: not a readable image")
        if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
            raise RecordingError(f"{self.depth}: not a 16-bit depth PNG")
        if raw.shape != bgr.shape[:2]:
            raise RecordingError(f"{self.depth}: depth {raw.shape[1]}×{raw.shape[0]} and "
                                 f"colour {self.rgb.name} {bgr.shape[1]}×{bgr.shape[0]} differ "
                                 "in size")
        rgb = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        return rgb, np.asarray(raw, dtype=np.uint16)


@dataclass(frozen=True)
class TumFolder:
    path: Path
    frames: list[TumFrame]
    accelerometer: NDArray[np.float64] | None    # stamp, up in the optical frame (rows)
    intrinsics: tuple[float, float, float, float] | None
    has_truth: bool

    def up_at(self, t: float) -> NDArray[np.float64] | None:
        """Gravity's up in the camera at ``t``: the readings of the last
        ``ACCELEROMETER_WINDOW_S`` averaged, as a live camera has them."""
        if self.accelerometer is None:
            return None
        stamps = self.accelerometer[:, 0]
        lo, hi = np.searchsorted(stamps, [t - ACCELEROMETER_WINDOW_S, t], side="right")
        if hi <= lo:
            return None
        up = self.accelerometer[lo:hi, 1:].mean(axis=0)
        norm = float(np.linalg.norm(up))
        return up / norm if norm > 1e-6 else None


def _stamped(path: Path, columns: int) -> list[tuple[float, list[str]]]:
    if not path.is_file():
        raise RecordingError(f"{path}: missing (a TUM folder has rgb.txt and depth.txt, "
                             "or an association list)")
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = text.split()
        if len(fields) != columns:
            raise RecordingError(f"{path}:{number}: expected {columns} fields, got "
                                 f"{len(fields)}: {text!r}")
        try:
            stamp = float(fields[0])
        except ValueError:
            raise RecordingError(f"{path}:{number}: bad time stamp {fields[0]!r}") from None
        rows.append((stamp, fields[1:]))
    return rows


def _numbers(path: Path, rows: list[tuple[float, list[str]]]) -> NDArray[np.float64]:
    try:
        return np.array([[t, *map(float, values)] for t, values in rows], dtype=np.float64)
    except ValueError as exc:
        raise RecordingError(f"{path}: {exc}") from None


def parse_intrinsics(text: str, where: str) -> tuple[float, float, float, float]:
    """``fx fy cx cy`` (spaces or commas), all finite and the focal lengths positive."""
    fields = text.replace(",", " ").split()
    try:
        values = [float(v) for v in fields]
    except ValueError:
        values = []
    if len(values) != 4 or not all(np.isfinite(values)) or values[0] <= 0 or values[1] <= 0:
        raise RecordingError(f"{where}: intrinsics must be four numbers fx fy cx cy (focal "
                             f"lengths positive), got {text.strip()!r}")
    return (values[0], values[1], values[2], values[3])


def read_intrinsics_file(path: Path) -> tuple[float, float, float, float]:
    """An ``intrinsics.txt``: one line ``fx fy cx cy``; ``#`` starts a comment."""
    try:
        lines = [line.split("#", 1)[0].strip()
                 for line in path.read_text(encoding="utf-8").splitlines()]
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{path}: cannot read the intrinsics: {exc}") from None
    lines = [line for line in lines if line]
    if len(lines) != 1:
        raise RecordingError(f"{path}: intrinsics must be one line fx fy cx cy, got "
                             f"{len(lines)} lines")
    return parse_intrinsics(lines[0], str(path))


def intrinsics_option(value: str) -> tuple[float, float, float, float]:
    """``--intrinsics``: a file (:func:`read_intrinsics_file`) or ``fx,fy,cx,cy``."""
    if "," in value:
        return parse_intrinsics(value, "--intrinsics")
    path = Path(value)
    if not path.is_file():
        raise RecordingError(f"{value}: no such intrinsics file (or give fx,fy,cx,cy)")
    return read_intrinsics_file(path)


def _missing(pairs: list[tuple[float, Path, Path]]) -> list[Path]:
    return [p for _, rgb_file, depth_file in pairs for p in (rgb_file, depth_file)
            if not p.is_file()]


def _pairs(folder: Path) -> list[tuple[float, Path, Path]]:
    """(stamp, colour file, depth file) for every listed pair: from the first association
    list whose files are all there, else from rgb.txt and depth.txt; a list naming files
    that are not there is an error."""
    lists = [folder / name for name in ASSOCIATION_LISTS if (folder / name).is_file()]
    tried: list[tuple[Path, list[Path]]] = []
    for listed in lists:
        pairs = [(t, folder / rgb, folder / depth)
                 for t, (rgb, _, depth) in _stamped(listed, 4)]
        absent = _missing(pairs)
        if not absent:
            return pairs
        tried.append((listed, absent))
    if not tried:
        listed = folder / "rgb.txt"
        rgb = _stamped(listed, 2)
        depth = _stamped(folder / "depth.txt", 2)
        depth_stamps = np.array([t for t, _ in depth])
        pairs = []
        for stamp, (name,) in rgb:
            if len(depth_stamps) == 0:
                break
            nearest = int(np.argmin(np.abs(depth_stamps - stamp)))
            if abs(depth_stamps[nearest] - stamp) <= MAX_PAIR_DIFFERENCE_S:
                pairs.append((stamp, folder / name, folder / depth[nearest][1][0]))
        absent = _missing(pairs)
        if not absent:
            return pairs
        tried.append((listed, absent))
    listed, absent = tried[0]
    raise RecordingError(f"{listed}: names {len(absent)} files that are not in the folder, "
                         f"the first {absent[0]} (a trimmed copy needs an association list "
                         "of the frames it kept)")


def load_tum_folder(path: Path | str) -> TumFolder:
    folder = Path(path)
    if not folder.is_dir():
        raise RecordingError(f"{folder}: no such folder")
    pairs = _pairs(folder)
    truth_path = folder / "groundtruth.txt"
    truth_rows = _numbers(truth_path, _stamped(truth_path, 8)) if truth_path.is_file() \
        else np.zeros((0, 8))
    slerp = Slerp(truth_rows[:, 0], Rotation.from_quat(truth_rows[:, 4:8])) \
        if len(truth_rows) >= 2 else None
    frames: list[TumFrame] = []
    for stamp, rgb_file, depth_file in pairs:
        pose = None
        if slerp is not None and truth_rows[0, 0] <= stamp <= truth_rows[-1, 0]:
            pose = np.eye(4)
            pose[:3, :3] = slerp([stamp]).as_matrix()[0]
            pose[:3, 3] = [np.interp(stamp, truth_rows[:, 0], truth_rows[:, k])
                           for k in (1, 2, 3)]
        frames.append(TumFrame(stamp, rgb_file, depth_file, pose))
    if not frames:
        raise RecordingError(f"{folder}: no colour frame has a depth frame within "
                             f"{MAX_PAIR_DIFFERENCE_S * 1e3:.0f} ms")
    frames.sort(key=lambda frame: frame.t)
    accel_path = folder / "accelerometer.txt"
    accelerometer = None
    if accel_path.is_file():
        rows = _numbers(accel_path, _stamped(accel_path, 4))
        if len(rows):
            rows = rows[np.argsort(rows[:, 0])]
            accelerometer = np.column_stack([rows[:, 0], rows[:, 1:] * ACCELEROMETER_TO_OPTICAL])
    intrinsics_path = folder / INTRINSICS_FILE
    intrinsics = read_intrinsics_file(intrinsics_path) if intrinsics_path.is_file() else None
    return TumFolder(folder, frames, accelerometer, intrinsics, slerp is not None)


class TumSource:
    """The frames of a TUM folder, in order (or at their rate, ``source.realtime``)."""

    def __init__(self, folder: Path | str, config: SeatcaneConfig,
                 detector: Detector | None = None) -> None:
        from semantics.backends import make_detector

        self.folder = load_tum_folder(folder)
        source = config.source
        self.poses = source.poses
        frames = self.folder.frames
        if self.poses is PoseMode.GROUNDTRUTH:
            if not self.folder.has_truth:
                raise RecordingError(f"{self.folder.path / 'groundtruth.txt'}: missing "
                                     "(--poses groundtruth needs the motion capture)")
            frames = [f for f in frames if f.T_world_camera is not None]
            if not frames:
                raise RecordingError(f"{self.folder.path}: no frame lies within the motion "
                                     "capture")
        self.frames = frames
        width, height = self._size(frames[0])
        fx, fy, cx, cy = source.intrinsics or self.folder.intrinsics or (
            config.tum.fx, config.tum.fy, config.tum.ppx, config.tum.ppy)
        if source.intrinsics is None and self.folder.intrinsics is None:
            log.warning("%s: no intrinsics.txt and no --intrinsics: using the tum section's "
                        "(freiburg1's by default)", self.folder.path)
        self.intrinsics = Intrinsics(width, height, fx, fy, cx, cy)
        self.detector = detector if detector is not None else \
            make_detector(config.semantics.detector, segmenter=config.semantics.segmenter)
        worker = config.semantics.worker
        self.camera = CameraFrames(
            self.intrinsics, TUM_DEPTH_UNITS_PER_M, self.poses, self.detector,
            # A desk top is the lowest plane of many a first frame here: the height is given
            # (--camera-height) or the hand-held default, not fitted.
            config.odometry, source.camera_height_m, config.tum.camera_height_m,
            fit_floor_height=False,
            worker_rate_hz=worker.max_rate_hz if source.realtime else None,
            worker_nice=worker.nice, pin_cores=worker.pin_cores)
        self.paced = None
        if source.realtime:
            from seatcane.sources.pacing import PacedFrames

            if worker.opencv_threads is not None:
                cv2.setNumThreads(worker.opencv_threads)
            try:
                self.paced = PacedFrames(self._camera_frames(source.realtime_preload_mb))
            except BaseException:   # a frame that would not read: the worker goes too
                self.camera.close()
                raise
        self._iterator = self._raw_frames()

    @staticmethod
    def _size(frame: TumFrame) -> tuple[int, int]:
        image = cv2.imread(str(frame.rgb), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise RecordingError(f"{frame.rgb}: not a readable image")
        return int(image.shape[1]), int(image.shape[0])

    @property
    def start(self) -> CameraStart | None:
        return self.camera.start

    @property
    def loop_cores(self) -> frozenset[int] | None:
        """The cores the loop reading this source runs on (``run_session`` pins it)."""
        return self.camera.loop_cores

    @property
    def dropped(self) -> int:
        return 0 if self.paced is None else self.paced.dropped

    def _camera_frames(self, preload_mb: float) -> Callable[[], Iterator[RawFrame]]:
        """What the paced reader plays. A camera hands over frames it has not had to
        decode: PNG decoding (about 10 ms a frame pair here, a third of a core at 30 Hz) is
        the folder's cost, not the cane's, and beside the loop and the detector on two cores
        it doubled the loop's frame time. So the frames are decoded before the clock starts
        when they fit in ``preload_mb``; a longer folder is decoded as it plays (logged)."""
        width, height = int(self.intrinsics.width), int(self.intrinsics.height)
        size_mb = len(self.frames) * width * height * 5 / 1e6   # RGB + 16-bit depth
        if size_mb > preload_mb:
            log.warning("%s: %.0f MB of frames, more than source.realtime_preload_mb (%.0f): "
                        "decoded as they play, beside the loop", self.folder.path, size_mb,
                        preload_mb)
            return self._raw_frames
        frames = list(self._raw_frames())
        return lambda: iter(frames)

    def _raw_frames(self) -> Iterator[RawFrame]:
        for tum in self.frames:
            rgb, raw = tum.read()
            yield RawFrame(tum.t, rgb, raw, self.folder.up_at(tum.t), None, tum.T_world_camera)

    def baseline_trajectory(self, stamps: list[float]
                            ) -> tuple[list[float], list[NDArray[np.float64]]]:
        """Open3D's RGB-D odometry alone, full resolution, its defaults, frame to frame over
        the frames at ``stamps`` (for the report's comparison; ~0.3 s a frame)."""
        from slam.odometry.rgbd_odometry import RgbdOdometry, chained

        wanted = set(stamps)
        frames = [f for f in self.frames if f.t in wanted]
        odometry = RgbdOdometry(self.intrinsics, depth_scale=TUM_DEPTH_UNITS_PER_M)
        return [f.t for f in frames], chained(odometry, (f.read() for f in frames))

    def frame(self) -> SessionFrame | None:
        raw = self.paced.next() if self.paced is not None else next(self._iterator, None)
        return None if raw is None else self.camera.frame(raw)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        try:
            if self.paced is not None:
                self.paced.close()
        finally:
            self.camera.close()   # the worker stopped and the loop's cores given back


def open_tum(argument: str | None, config: SeatcaneConfig) -> TumSource:
    """``tum:DIR``."""
    if argument is None:
        raise RecordingError("tum: needs the folder, e.g. tum:../shared/data/rgbd/tum_fr1_rpy")
    return TumSource(argument, config)
