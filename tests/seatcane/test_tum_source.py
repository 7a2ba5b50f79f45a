"""The TUM RGB-D folder reader on the real fr1_rpy frames, and broken folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from seatcane.sources.recording import RecordingError
from seatcane.sources.tum import (
    TUM_DEPTH_UNITS_PER_M,
    intrinsics_option,
    load_tum_folder,
    read_intrinsics_file,
)
from tests.conftest import shared_data
from tests.seatcane.tum_folders import tum_subset


def test_the_real_frames_pair_up_with_depth_and_motion_capture() -> None:
    folder = load_tum_folder(shared_data("rgbd/tum_fr1_rpy"))
    # The shared copy holds 23 of the sequence's colour frames, listed by its association
    # file (rgb.txt names them all, most of them absent).
    assert len(folder.frames) == 23
    stamps = [frame.t for frame in folder.frames]
    assert stamps == sorted(stamps)
    rgb, raw = folder.frames[0].read()
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8 and raw.dtype == np.uint16
    depth = raw / TUM_DEPTH_UNITS_PER_M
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
    for name in ("subset_associations.txt", "rgbd_assoc.txt", "depth.txt"):
        (folder / name).unlink()
    with pytest.raises(RecordingError, match=r"depth\.txt: missing"):
        load_tum_folder(folder)


def test_a_malformed_line_names_the_file_and_line(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    lines = (folder / "groundtruth.txt").read_text().splitlines()
    lines[5] = "1305031226.0 1.0 2.0"
    (folder / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=r"groundtruth\.txt:6: expected 8 fields"):
        load_tum_folder(folder)


def test_a_folder_that_is_not_a_tum_folder_says_so(tmp_path: Path) -> None:
    (tmp_path / "photos").mkdir()
    (tmp_path / "photos" / "a.png").write_bytes(b"")
    with pytest.raises(RecordingError, match=r"rgb\.txt: missing"):
        load_tum_folder(tmp_path / "photos")
    with pytest.raises(RecordingError, match="no such folder"):
        load_tum_folder(tmp_path / "nowhere")


def test_listed_files_that_are_missing_are_named(tmp_path: Path) -> None:
    folder = tum_subset(tmp_path / "tum", 6)
    lost = sorted((folder / "depth").iterdir())[2]
    lost.unlink()
    with pytest.raises(RecordingError, match=rf"rgbd_assoc\.txt: names 1 files .*{lost.name}"):
        load_tum_folder(folder)
    (folder / "rgbd_assoc.txt").unlink()   # paired by rgb.txt and depth.txt: the same rule
    with pytest.raises(RecordingError, match=rf"rgb\.txt: names 1 files .*{lost.name}"):
        load_tum_folder(folder)


def test_colour_and_depth_of_different_sizes_name_the_file(tmp_path: Path) -> None:
    import cv2

    folder = tum_subset(tmp_path / "tum", 3)
    depth = sorted((folder / "depth").iterdir())[1]
    cv2.imwrite(str(depth), np.zeros((240, 320), np.uint16))
    frames = load_tum_folder(folder).frames
    with pytest.raises(RecordingError, match=rf"{depth.name}: depth 320×240 and colour"):
        frames[1].read()


def test_the_accelerometer_gives_the_up_the_motion_capture_sees() -> None:
    folder = load_tum_folder(shared_data("rgbd/tum_fr1_rpy_tail"))
    errors = []
    for frame in folder.frames[::10]:
        up = folder.up_at(frame.t)
        assert up is not None and frame.T_world_camera is not None
        true_up = frame.T_world_camera[:3, :3].T @ [0.0, 0.0, 1.0]
        errors.append(np.degrees(np.arccos(np.clip(up @ true_up, -1, 1))))
    # TUM's Kinect axes against the optical frame (x, y reversed), the last 0.2 s averaged:
    # a median 6.6° off, 15° at most (hand motion, quantisation, the window's lag); a wrong
    # mapping would be tens of degrees off.
    assert np.median(errors) < 9 and max(errors) < 20, errors


def test_intrinsics_come_from_a_file_or_the_option_and_bad_ones_are_named(tmp_path: Path
                                                                           ) -> None:
    good = tmp_path / "intrinsics.txt"
    good.write_text("# fr1\n517.3 516.5 318.6 255.3\n")
    assert read_intrinsics_file(good) == (517.3, 516.5, 318.6, 255.3)
    assert intrinsics_option(str(good)) == (517.3, 516.5, 318.6, 255.3)
    assert intrinsics_option("517.3,516.5,318.6,255.3") == (517.3, 516.5, 318.6, 255.3)
    for text in ("517.3,516.5,318.6", "a,b,c,d", "0,516.5,318.6,255.3", "nan,1,2,3"):
        with pytest.raises(RecordingError, match="four numbers fx fy cx cy"):
            intrinsics_option(text)
    bad = tmp_path / "bad.txt"
    bad.write_text("517.3 516.5\n318.6 255.3\n")
    with pytest.raises(RecordingError, match=r"bad\.txt: intrinsics must be one line"):
        intrinsics_option(str(bad))
    with pytest.raises(RecordingError, match="no such intrinsics file"):
        intrinsics_option(str(tmp_path / "none.txt"))
    folder = tum_subset(tmp_path / "tum", 2)
    (folder / "intrinsics.txt").write_text("520.9 521.0 325.1 249.7\n")
    assert load_tum_folder(folder).intrinsics == (520.9, 521.0, 325.1, 249.7)
