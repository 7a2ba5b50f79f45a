"""The sources behind the registry on real data: a TUM RGB-D folder (the real handheld scan
of an office with a chair and a seated person) and a recording, and their clear errors."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from seatcane.config import load_config
from seatcane.run import run_session
from seatcane.session import SessionState
from seatcane.sources import SourceError, open_source
from seatcane.sources.recording import RecordingError
from seatcane.speech import TextSpeaker
from slam.landmarks.planar import planar_pose
from tests.conftest import shared_data
from tests.seatcane.tum_folders import tum_subset

FRAMES = 30   # a second of the 30 Hz scan
SESSION_FRAMES = 140


def test_a_tum_folder_gives_levelled_frames_with_real_detections() -> None:
    source = open_source(f"tum:{shared_data('rgbd/tum_fr1_rpy_tail')}", load_config())
    frames = [source.frame() for _ in range(FRAMES)]
    assert all(frame is not None for frame in frames)
    first = frames[0]
    assert first is not None
    # The world of DESIGN.md: the first camera on its origin, facing along x, z up (levelled
    # by the accelerometer), held 1.4 m up (the hand-held default: the first frame's lowest
    # plane is the desk).
    x, y, yaw = planar_pose(first.T_world_camera)
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-9) and yaw == pytest.approx(0.0, abs=1e-9)
    assert first.T_world_camera[2, 3] == pytest.approx(1.4)
    stamps = [frame.t for frame in frames if frame is not None]
    # 30 Hz, less the colour frames the association list pairs with no depth frame.
    gaps = np.diff(stamps)
    assert stamps[0] == 0.0 and gaps.min() > 0.025 and gaps.max() < 0.075
    # Metric depth, and YOLOX-Nano on the real colour frames sees the chair and the person.
    valid = first.depth[first.depth > 0]
    assert first.depth.dtype == np.float32 and 0.4 < float(np.median(valid)) < 4
    # (The segmenter stage drops 20 of the chair's 33 boxes in this second, all but one under
    # 0.4: boxes it does not confirm, or sees the monitor over; 13 are kept.)
    seen = Counter(d.cls for frame in frames if frame is not None for d in frame.detections)
    assert seen["chair"] >= FRAMES // 3 and seen["person"] >= FRAMES // 2, seen
    assert source.intrinsics.width == 640 and source.intrinsics.fx == pytest.approx(517.3)


def test_the_session_runs_on_the_tum_folder_until_its_frames_end(tmp_path: Path) -> None:
    """A source that ends ends the run (the session is still scanning after its 4.7 s). The
    scan's first 140 frames: all 274 took 90 s of the suite and add nothing here."""
    config = load_config(overrides={"session": {"speech": False}})
    folder = tum_subset(tmp_path / "tum", SESSION_FRAMES)
    source = open_source(f"tum:{folder}", config)
    session = run_session(config, source, source_name="tum", speaker=TextSpeaker())
    assert len(session.log.frame_ms) == len(source.frames) == SESSION_FRAMES
    assert session.state is SessionState.SCANNING
    mapped = Counter(lm.cls for lm in session.slam.live_landmarks() if lm.observations >= 20)
    assert mapped["chair"] >= 1 and mapped["person"] >= 1, mapped
    # About 100° of turn, ≈ 1 m of camera path: the map's camera stays near its start.
    x, y, _ = session.pose()
    assert math.hypot(x, y) < 1.5


def test_sources_that_cannot_open_say_why(tmp_path: Path) -> None:
    config = load_config()
    with pytest.raises(RecordingError, match="tum: needs the folder"):
        open_source("tum", config)
    with pytest.raises(RecordingError, match="no such folder"):
        open_source(f"tum:{tmp_path / 'nowhere'}", config)
    with pytest.raises(RecordingError, match="recording: needs the folder"):
        open_source("recording", config)
    with pytest.raises(RecordingError, match="not a seatcane recording"):
        open_source(f"recording:{tmp_path}", config)
    with pytest.raises(SourceError, match="unknown source"):
        open_source("webcam:0", config)
