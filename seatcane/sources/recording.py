"""Session recordings: every frame the session saw and every output it gave, on disk.

Format version 1, a folder:

- ``recording.json``: ``{"format": "seatcane-recording", "version": 1, "intrinsics": {width,
  height, fx, fy, ppx, ppy}, "frames": N, "source": ...}``;
- ``config.yaml``: the session's resolved configuration;
- ``frames/000000.npz`` … (one per frame, NumPy ``savez_compressed``): ``t`` (s), ``depth_mm``
  (uint16, millimetres, 0 = none: the D4xx's own unit, so nothing is lost), ``pose`` (4×4
  float64, the odometry's ``T_world_camera``), ``connected`` (the handle), ``touched`` (the
  cane on the goal seat), ``gyro`` (heading change since the previous frame and its σ, NaN
  when none), and per detection
  ``classes``, ``scores``, ``boxes`` (N×4), ``masks`` (N×H×W bool, empty when the backend
  gives none), ``true_ids`` ("" when unknown);
- ``outputs.jsonl``: one line per frame: state, motors, code, pattern name, sentences.

Replay feeds the frames to a new session built from ``config.yaml`` and compares its outputs
with the recorded ones. Planning must then be bounded by iterations (``navigation.
max_iterations``), not time — recording sets it — or plans would depend on the machine.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seatcane.config import ConfigError, SeatcaneConfig, load_config, write_config
from seatcane.session.state import SessionFrame, SessionOutput
from seatcane.sources import SourceError
from seatcane_common.pinhole import Intrinsics, PinholeLike
from semantics.detector import Detection

FORMAT = "seatcane-recording"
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
        detections = frame.detections
        shape = frame.depth.shape[:2]
        # Masks when the backend gave one for every detection (the usual case), else none.
        with_masks = detections and all(d.mask is not None for d in detections)
        masks = np.array([d.mask for d in detections], dtype=bool) if with_masks \
            else np.zeros((0, *shape), dtype=bool)
        depth = np.where(np.isfinite(frame.depth), frame.depth, 0.0)
        np.savez_compressed(
            self.folder / "frames" / f"{self.count:06d}.npz",
            t=np.float64(frame.t),
            depth_mm=np.round(depth * 1000.0).clip(0, 65535).astype(np.uint16),
            pose=np.asarray(frame.T_world_camera, dtype=np.float64),
            connected=np.bool_(frame.haptics_connected),
            touched=np.bool_(frame.goal_touched),
            gyro=np.array([np.nan if frame.gyro_yaw is None else frame.gyro_yaw,
                           frame.gyro_yaw_sigma_rad]),
            classes=np.array([d.cls for d in detections], dtype=str),
            scores=np.array([d.score for d in detections], dtype=np.float64),
            boxes=np.array([d.box for d in detections], dtype=np.float64).reshape(-1, 4),
            masks=masks,
            true_ids=np.array([d.true_object_id or "" for d in detections], dtype=str))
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

    def frame(self, index: int) -> SessionFrame:
        path = self.folder / "frames" / f"{index:06d}.npz"
        try:
            with np.load(path) as data:
                return self._frame(data)
        except FileNotFoundError:
            raise RecordingError(f"{path}: missing (the recording has {self.frames} "
                                 "frames)") from None
        except (OSError, KeyError, ValueError) as exc:
            raise RecordingError(f"{path}: not a frame of a seatcane recording ({exc})") \
                from None

    def _frame(self, data: Any) -> SessionFrame:
        masks = data["masks"]
        detections = [
            Detection(str(cls), float(score), (float(b[0]), float(b[1]), float(b[2]),
                                               float(b[3])),
                      masks[i] if len(masks) else None, str(true_id) or None)
            for i, (cls, score, b, true_id) in enumerate(zip(
                data["classes"], data["scores"], data["boxes"], data["true_ids"],
                strict=True))]
        gyro = data["gyro"]
        return SessionFrame(float(data["t"]),
                            data["depth_mm"].astype(np.float32) / np.float32(1000.0),
                            self.intrinsics, np.asarray(data["pose"], dtype=np.float64),
                            detections, bool(data["connected"]), bool(data["touched"]),
                            None if np.isnan(gyro[0]) else float(gyro[0]), float(gyro[1]))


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
