"""The TUM RGB-D folder reader on the real fr1_rpy frames, and broken folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from seatcane.sources.recording import RecordingError
from seatcane.sources.tum import load_tum_folder
from tests.conftest import shared_data


def test_the_real_frames_pair_up_with_depth_and_motion_capture() -> None:
    folder = load_tum_folder(shared_data("rgbd/tum_fr1_rpy"))
    # The shared copy holds 23 of the sequence's colour frames; the lists name them all.
    assert len(folder.frames) >= 20 and folder.missing > 0
    stamps = [frame.t for frame in folder.frames]
    assert stamps == sorted(stamps)
    rgb, depth = folder.frames[0].read()
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    valid = depth[depth > 0]
    # A desk at arm's length to a few metres (5000 units per metre).
    assert 0.4 < float(np.median(valid)) < 4.0 and float(valid.max()) < 10.0
    pose = folder.frames[0].T_world_camera
    assert pose is not None
    assert np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-9)
    # The mocap starts before the first frame: every frame has a pose, about 1.3 m up.
    assert all(frame.T_world_camera is not None for frame in folder.frames)
    assert 0.5 < pose[2, 3] < 2.5


def _copy(tmp_path: Path) -> Path:
    target = tmp_path / "tum"
    shutil.copytree(shared_data("rgbd/tum_fr1_rpy"), target)
    return target


def test_a_missing_list_is_a_clear_error(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    (folder / "depth.txt").unlink()
    with pytest.raises(RecordingError, match=r"depth\.txt: missing"):
        load_tum_folder(folder)


def test_a_malformed_line_names_the_file_and_line(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    lines = (folder / "groundtruth.txt").read_text().splitlines()
    lines[5] = "1305031226.0 1.0 2.0"
    (folder / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"groundtruth\.txt:6: expected 8 fields"):
        load_tum_folder(folder)


def test_a_folder_without_frames_is_a_clear_error(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    shutil.rmtree(folder / "rgb")
    with pytest.raises(RecordingError, match="no colour frame"):
        load_tum_folder(folder)
    with pytest.raises(RecordingError, match="no such folder"):
        load_tum_folder(tmp_path / "nowhere")
