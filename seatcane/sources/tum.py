"""A TUM RGB-D folder as a frame source: ``rgb.txt``, ``depth.txt`` and ``groundtruth.txt``.

Colour and depth images are paired by the nearest time stamp within 20 ms (the benchmark's
own association rule); the ground-truth pose (motion capture, the camera's optical frame in
the mocap world) is interpolated at the colour stamp — linear in position, spherical in
rotation. TUM depth PNGs store 5000 units per metre. A folder may hold a subset of the
frames its lists name (a trimmed copy): listed frames whose files are missing are skipped
and counted; a folder with none, or with a malformed list, is a clear error.

As a source (``tum:DIR``) the camera's pose is the motion capture's, moved so that the
first frame's camera stands at the world's origin facing along x (DESIGN.md's world; the
mocap's z is vertical, so it stays up), and the detections are the configured detector's on
the colour image. The folder does not say which camera took it: the intrinsics are the
configuration's (``tum``, freiburg1's by default).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from seatcane.config import SeatcaneConfig
from seatcane.session.state import SessionFrame, SessionOutput
from seatcane.sources.recording import RecordingError
from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import invert_transform, pose2_to_transform
from semantics.detector import Detector
from slam.landmarks.planar import planar_pose

log = logging.getLogger(__name__)

TUM_DEPTH_UNITS_PER_M = 5000.0
MAX_PAIR_DIFFERENCE_S = 0.02


@dataclass(frozen=True)
class TumFrame:
    t: float
    rgb: Path
    depth: Path
    T_world_camera: NDArray[np.float64] | None   # ground truth, when the mocap covers t

    def read(self) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        """(RGB image, depth in metres with 0 where there is none)."""
        bgr = cv2.imread(str(self.rgb), cv2.IMREAD_COLOR)
        raw = cv2.imread(str(self.depth), cv2.IMREAD_UNCHANGED)
        if bgr is None:
            raise RecordingError(f"{self.rgb}: not a readable image")
        if raw is None or raw.dtype != np.uint16:
            raise RecordingError(f"{self.depth}: not a 16-bit depth PNG")
        depth = (raw.astype(np.float32) / np.float32(TUM_DEPTH_UNITS_PER_M)).astype(np.float32)
        rgb = np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        return rgb, depth


@dataclass(frozen=True)
class TumFolder:
    path: Path
    frames: list[TumFrame]
    missing: int        # listed pairs whose files are not in the folder


def _stamped(path: Path, columns: int) -> list[tuple[float, list[str]]]:
    if not path.is_file():
        raise RecordingError(f"{path}: missing (a TUM folder has rgb.txt, depth.txt and "
                             "groundtruth.txt)")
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


def load_tum_folder(path: Path | str) -> TumFolder:
    folder = Path(path)
    if not folder.is_dir():
        raise RecordingError(f"{folder}: no such folder")
    rgb = _stamped(folder / "rgb.txt", 2)
    depth = _stamped(folder / "depth.txt", 2)
    truth = _stamped(folder / "groundtruth.txt", 8)
    try:
        truth_rows = np.array([[t, *map(float, values)] for t, values in truth])
    except ValueError as exc:
        raise RecordingError(f"{folder / 'groundtruth.txt'}: {exc}") from None
    depth_stamps = np.array([t for t, _ in depth])
    slerp = Slerp(truth_rows[:, 0], Rotation.from_quat(truth_rows[:, 4:8])) \
        if len(truth_rows) >= 2 else None
    frames: list[TumFrame] = []
    missing = 0
    for stamp, (name,) in rgb:
        if len(depth_stamps) == 0:
            break
        nearest = int(np.argmin(np.abs(depth_stamps - stamp)))
        if abs(depth_stamps[nearest] - stamp) > MAX_PAIR_DIFFERENCE_S:
            continue
        rgb_file, depth_file = folder / name, folder / depth[nearest][1][0]
        if not (rgb_file.is_file() and depth_file.is_file()):
            missing += 1
            continue
        pose = None
        if slerp is not None and truth_rows[0, 0] <= stamp <= truth_rows[-1, 0]:
            pose = np.eye(4)
            pose[:3, :3] = slerp([stamp]).as_matrix()[0]
            pose[:3, 3] = [np.interp(stamp, truth_rows[:, 0], truth_rows[:, k])
                           for k in (1, 2, 3)]
        frames.append(TumFrame(stamp, rgb_file, depth_file, pose))
    if not frames:
        raise RecordingError(f"{folder}: no colour frame has a depth frame within "
                             f"{MAX_PAIR_DIFFERENCE_S * 1e3:.0f} ms and both files present")
    if missing:
        log.warning("%s: %d listed frames are not in the folder (a trimmed copy?)", folder,
                    missing)
    return TumFolder(folder, frames, missing)


class TumSource:
    """The frames of a TUM folder that have a ground-truth pose, in order."""

    def __init__(self, folder: Path | str, config: SeatcaneConfig,
                 detector: Detector | None = None) -> None:
        from semantics.backends import make_detector

        loaded = load_tum_folder(folder)
        self.frames = [f for f in loaded.frames if f.T_world_camera is not None]
        if not self.frames:
            raise RecordingError(f"{loaded.path}: no frame lies within the motion capture")
        k = config.tum
        self.intrinsics = Intrinsics(k.width, k.height, k.fx, k.fy, k.ppx, k.ppy)
        self.detector = detector if detector is not None else \
            make_detector(config.semantics.detector, segmenter=config.semantics.segmenter)
        first = self.frames[0].T_world_camera
        assert first is not None
        # The world: the first camera's floor position and heading (its optical axis).
        self.T_world_mocap = invert_transform(pose2_to_transform(*planar_pose(first)))
        self._next = 0

    def frame(self) -> SessionFrame | None:
        if self._next >= len(self.frames):
            return None
        tum = self.frames[self._next]
        self._next += 1
        rgb, depth = tum.read()
        if rgb.shape[:2] != (self.intrinsics.height, self.intrinsics.width):
            raise RecordingError(f"{tum.rgb}: {rgb.shape[1]}×{rgb.shape[0]} pixels, the "
                                 f"intrinsics (tum in the configuration) are for "
                                 f"{self.intrinsics.width}×{self.intrinsics.height}")
        assert tum.T_world_camera is not None
        detections = self.detector.detect(np.ascontiguousarray(rgb[:, :, ::-1]))  # BGR
        return SessionFrame(tum.t - self.frames[0].t, depth, self.intrinsics,
                            self.T_world_mocap @ tum.T_world_camera, detections)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        """Nothing to release: each image is read when its frame is."""


def open_tum(argument: str | None, config: SeatcaneConfig) -> TumSource:
    """``tum:DIR``."""
    if argument is None:
        raise RecordingError("tum: needs the folder, e.g. tum:../shared/data/rgbd/tum_fr1_rpy")
    return TumSource(argument, config)
