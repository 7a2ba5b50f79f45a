"""Session recordings: every frame the session saw and every output it gave, on disk.

Format version 1, a folder:

- ``recording.json``: ``{"format": "seatcane-recording", "version": 1, "intrinsics": {width,
  height, fx, fy, ppx, ppy}, "frames": N, "source": ...}``;
- ``config.yaml``: the session's resolved configuration;
- ``frames/000000.npz`` … (one per frame, NumPy ``savez_compressed``): ``t`` (s), ``depth_mm``
  (uint16, millimetres, 0 = none: the D4xx's own unit, so nothing is lost), ``pose`` (4×4
  float64, the odometry's ``T_world_camera``), ``connected`` (the handle), ``touched`` (the
  cane on the goal seat), ``detector_ran`` (whether detections came with the frame; absent
  in older recordings: true), ``gyro`` (heading change since the previous frame and its σ,
  NaN when none), and per detection ``classes``, ``scores``, ``boxes`` (N×4), ``true_ids``
  ("" when unknown), ``masks`` (M×H×W bool: the masks of the detections that have one),
  ``has_mask`` (N bool: which those are, in order) and ``instance`` (N bool: whether each
  mask is an instance's, or a class mask cut by the box, projected as a box is); and the
  detections of earlier frames that a detection worker finished by this one
  (``SessionFrame.earlier``), under the same keys prefixed ``earlier_``, with
  ``earlier_frames_ago``, ``earlier_counts`` (how many detections each earlier frame has)
  and ``earlier_t``: their depth and pose are those of the frame they were seen in, recorded
  ``frames_ago`` frames before. Recordings written before ``has_mask``, ``instance`` and the
  ``earlier_`` keys read as masks for all detections or none, instance masks, and no
  earlier detections;
- ``outputs.jsonl``: one line per frame: state, motors, code, pattern name, sentences.

Replay feeds the frames to a new session built from ``config.yaml`` and compares its outputs
with the recorded ones. Planning must then be bounded by iterations (``navigation.
max_iterations``), not time — recording sets it — or plans would depend on the machine.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seatcane.config import ConfigError, SeatcaneConfig, load_config, write_config
from seatcane.session.state import EarlierDetections, SessionFrame, SessionOutput
from seatcane.sources import SourceError
from seatcane_common.pinhole import Intrinsics, PinholeLike
from semantics.detector import Detection

FORMAT = "seatcane-recording"
RECENT_FRAMES = 30   # a second of frames: more than a detection worker falls behind
VERSION = 1


class RecordingError(SourceError):
    """A recording or dataset folder that cannot be read."""


def output_record(output: SessionOutput) -> dict[str, Any]:
    return {"state": output.state.value,
            "motors": [round(float(output.motors[0]), 6), round(float(output.motors[1]), 6)],
            "code": output.code.name if output.code is not None else None,
            "pattern": output.pattern.name if output.pattern is not None else None,
            "say": list(output.say)}


class RecordingWriter:
    def __init__(self, folder: Path, config: SeatcaneConfig, intrinsics: PinholeLike,
                 source: str) -> None:
        self.folder = Path(folder)
        (self.folder / "frames").mkdir(parents=True, exist_ok=True)
        self.intrinsics = intrinsics
        self.source = source
        self.count = 0
        write_config(config, self.folder / "config.yaml")
        self._outputs = (self.folder / "outputs.jsonl").open("w", encoding="utf-8")

    def write(self, frame: SessionFrame, output: SessionOutput) -> None:
        shape = frame.depth.shape[:2]
        earlier = [d for seen in frame.earlier for d in seen.detections]
        depth = np.where(np.isfinite(frame.depth), frame.depth, 0.0)
        arrays: dict[str, Any] = {
            "t": np.float64(frame.t),
            "depth_mm": np.round(depth * 1000.0).clip(0, 65535).astype(np.uint16),
            "pose": np.asarray(frame.T_world_camera, dtype=np.float64),
            "connected": np.bool_(frame.haptics_connected),
            "touched": np.bool_(frame.goal_touched),
            "detector_ran": np.bool_(frame.detector_ran),
            "gyro": np.array([np.nan if frame.gyro_yaw is None else frame.gyro_yaw,
                              frame.gyro_yaw_sigma_rad]),
            **_packed(frame.detections, shape),
            **_packed(earlier, shape, "earlier_"),
            "earlier_frames_ago": np.array([seen.frames_ago for seen in frame.earlier],
                                           dtype=np.int64),
            "earlier_counts": np.array([len(seen.detections) for seen in frame.earlier],
                                       dtype=np.int64),
            "earlier_t": np.array([seen.t for seen in frame.earlier], dtype=np.float64)}
        np.savez_compressed(self.folder / "frames" / f"{self.count:06d}.npz", **arrays)
        self._outputs.write(json.dumps(output_record(output)) + "\n")
        self.count += 1

    def close(self) -> None:
        self._outputs.close()
        header = {"format": FORMAT, "version": VERSION, "frames": self.count,
                  "source": self.source, "intrinsics": Intrinsics.of(self.intrinsics).to_json()}
        (self.folder / "recording.json").write_text(json.dumps(header, indent=2))


@dataclass
class Recording:
    folder: Path
    config: SeatcaneConfig
    intrinsics: Intrinsics
    frames: int
    outputs: list[dict[str, Any]]
    # The depth and pose of the frames read last, for the detections that later frames
    # carry of them (a worker finishes a few frames behind): not read from disk twice.
    _recent: OrderedDict[int, tuple[NDArray[np.float32], NDArray[np.float64]]] = field(
        default_factory=OrderedDict, repr=False)

    def frame(self, index: int) -> SessionFrame:
        path = self.folder / "frames" / f"{index:06d}.npz"
        try:
            with np.load(path) as data:
                return self._frame(data, index)
        except FileNotFoundError:
            raise RecordingError(f"{path}: missing (the recording has {self.frames} "
                                 "frames)") from None
        except (OSError, KeyError, ValueError) as exc:
            raise RecordingError(f"{path}: not a frame of a seatcane recording ({exc})") \
                from None

    def _frame(self, data: Any, index: int) -> SessionFrame:
        gyro = data["gyro"]
        depth, pose = _depth(data), np.asarray(data["pose"], dtype=np.float64)
        self._recent[index] = (depth, pose)
        while len(self._recent) > RECENT_FRAMES:
            self._recent.popitem(last=False)
        return SessionFrame(float(data["t"]), depth, self.intrinsics, pose, _unpacked(data),
                            bool(data["connected"]), bool(data["touched"]),
                            None if np.isnan(gyro[0]) else float(gyro[0]), float(gyro[1]),
                            earlier=self._earlier(data, index),
                            # Older recordings: a detector ran on every frame they hold.
                            detector_ran=bool(data["detector_ran"])
                            if "detector_ran" in data else True)

    def _earlier(self, data: Any, index: int) -> tuple[EarlierDetections, ...]:
        if "earlier_frames_ago" not in data:
            return ()
        detections = _unpacked(data, "earlier_")
        earlier = []
        start = 0
        for frames_ago, count, t in zip(data["earlier_frames_ago"], data["earlier_counts"],
                                        data["earlier_t"], strict=True):
            seen_at = index - int(frames_ago)
            if not 0 <= seen_at < index:
                raise RecordingError(f"frame {index}: detections of frame {seen_at}, which "
                                     "the recording does not hold before it")
            if seen_at in self._recent:
                depth, pose = self._recent[seen_at]
            else:   # read out of order (a single frame asked for)
                with np.load(self.folder / "frames" / f"{seen_at:06d}.npz") as then:
                    depth, pose = _depth(then), np.asarray(then["pose"], dtype=np.float64)
            earlier.append(EarlierDetections(int(frames_ago), depth, self.intrinsics, pose,
                                             detections[start:start + int(count)], float(t)))
            start += int(count)
        return tuple(earlier)


def _packed(detections: list[Detection], shape: tuple[int, ...], prefix: str = ""
            ) -> dict[str, NDArray[Any]]:
    # The masks of the detections that have one (the segmenter stage leaves some as boxes).
    masked = [d.mask for d in detections if d.mask is not None]
    masks = np.array(masked, dtype=bool) if masked else np.zeros((0, *shape), dtype=bool)
    return {f"{prefix}has_mask": np.array([d.mask is not None for d in detections],
                                          dtype=bool),
            f"{prefix}classes": np.array([d.cls for d in detections], dtype=str),
            f"{prefix}scores": np.array([d.score for d in detections], dtype=np.float64),
            f"{prefix}boxes": np.array([d.box for d in detections],
                                       dtype=np.float64).reshape(-1, 4),
            f"{prefix}masks": masks,
            f"{prefix}true_ids": np.array([d.true_object_id or "" for d in detections],
                                          dtype=str),
            f"{prefix}instance": np.array([d.instance_mask for d in detections], dtype=bool)}


def _unpacked(data: Any, prefix: str = "") -> list[Detection]:
    masks = data[f"{prefix}masks"]
    count = len(data[f"{prefix}classes"])
    instance = data[f"{prefix}instance"] if f"{prefix}instance" in data \
        else np.ones(count, dtype=bool)
    # Older recordings: masks for every detection or for none.
    has_mask = data[f"{prefix}has_mask"] if f"{prefix}has_mask" in data \
        else np.full(count, len(masks) > 0)
    if int(np.count_nonzero(has_mask)) != len(masks):
        raise ValueError(f"{len(masks)} masks for {int(np.count_nonzero(has_mask))} masked "
                         "detections")
    which = np.cumsum(has_mask) - 1
    return [Detection(str(cls), float(score), (float(b[0]), float(b[1]), float(b[2]),
                                               float(b[3])),
                      masks[which[i]] if has_mask[i] else None, str(true_id) or None,
                      bool(instance[i]))
            for i, (cls, score, b, true_id) in enumerate(zip(
                data[f"{prefix}classes"], data[f"{prefix}scores"], data[f"{prefix}boxes"],
                data[f"{prefix}true_ids"], strict=True))]


def _depth(data: Any) -> NDArray[np.float32]:
    return np.asarray(data["depth_mm"], dtype=np.float32) / np.float32(1000.0)


def load_recording(folder: Path | str) -> Recording:
    folder = Path(folder)
    header_path = folder / "recording.json"
    try:
        header = json.loads(header_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RecordingError(f"{header_path}: missing — not a seatcane recording") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise RecordingError(f"{header_path}: unreadable ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise RecordingError(f"{header_path}: not a seatcane recording")
    if header.get("version") != VERSION:
        raise RecordingError(f"{header_path}: format version {header.get('version')}, this "
                             f"seatcane reads version {VERSION}")
    try:
        k = header["intrinsics"]
        intrinsics = Intrinsics(width=int(k["width"]), height=int(k["height"]),
                                fx=float(k["fx"]), fy=float(k["fy"]), ppx=float(k["ppx"]),
                                ppy=float(k["ppy"]))
        frames = int(header["frames"])
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(f"{header_path}: bad header ({exc})") from None
    try:
        config = load_config(folder / "config.yaml")
    except ConfigError as exc:
        raise RecordingError(str(exc)) from None
    outputs_path = folder / "outputs.jsonl"
    try:
        outputs = [json.loads(line) for line in
                   outputs_path.read_text(encoding="utf-8").splitlines() if line]
    except (OSError, json.JSONDecodeError) as exc:
        raise RecordingError(f"{outputs_path}: unreadable ({exc})") from None
    if len(outputs) != frames:
        raise RecordingError(f"{outputs_path}: {len(outputs)} outputs for {frames} frames")
    return Recording(folder, config, intrinsics, frames, outputs)


class RecordingSource:
    """A recording's frames, in order, as a source (``recording:DIR``): what the session saw,
    without the walk that produced it (``apply`` does nothing)."""

    def __init__(self, folder: Path | str) -> None:
        self.recording = load_recording(folder)
        self._next = 0

    @property
    def intrinsics(self) -> Intrinsics:
        return self.recording.intrinsics

    @property
    def config(self) -> SeatcaneConfig:
        """The configuration the recorded session ran with."""
        return self.recording.config

    def frame(self) -> SessionFrame | None:
        if self._next >= self.recording.frames:
            return None
        self._next += 1
        return self.recording.frame(self._next - 1)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        del output, handle_connected

    def close(self) -> None:
        """Nothing to release: every frame file is closed after it is read."""


def open_recording(argument: str | None, config: SeatcaneConfig) -> RecordingSource:
    """``recording:DIR``. The recording's own configuration is what replays it the same."""
    del config
    if argument is None:
        raise RecordingError("recording: needs the folder, e.g. recording:runs/rec1")
    return RecordingSource(argument)
