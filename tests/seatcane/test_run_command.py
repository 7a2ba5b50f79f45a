"""``seatcane run --source …`` on real frames (a cut of the TUM scan, a .db3 made of it, the
simulator) and every bad input a user can give it: exit 2, a message naming the file and
what is wrong, and no run.json left to pass for a finished report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from seatcane.cli import app
from tests.seatcane.tum_folders import tum_subset

runner = CliRunner()
FRAMES = 10
INTRINSICS = "517.3,516.5,318.6,255.3"
REPORT = ("run.json", "landmarks.json", "map.pgm", "map.yaml", "map.png", "trajectory.tum",
          "config.yaml")


@pytest.fixture(scope="module")
def small_tum(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tum_subset(tmp_path_factory.mktemp("tum") / "tail", FRAMES)


def test_a_tum_folder_gives_the_whole_report(small_tum: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(app, ["run", "--source", f"tum:{small_tum}", "--intrinsics",
                                 INTRINSICS, "--out", str(out), "--no-speech"])
    assert result.exit_code == 0, result.output
    for name in REPORT:
        assert (out / name).is_file(), name
    report = json.loads((out / "run.json").read_text())
    source = report["source"]
    assert source["kind"] == "tum" and source["frames_used"] == FRAMES
    assert source["frames_dropped"] == 0 and source["poses"] == "odometry"
    assert source["first_frame"]["up_from"] == "accelerometer"
    # The recording ended while scanning: the choice was made from the map then, and the
    # report says the walk did not happen.
    assert report["walked"] is False and report["concluded_at_t"] is not None
    assert "cannot walk" in report["note"] and report["explanation"]
    truth = report["ground_truth"]
    assert truth["frames"] == FRAMES and 0 < truth["ate_m"] < 0.05
    assert 0 < truth["open3d_full_resolution_ate_m"] < 0.1
    landmarks = json.loads((out / "landmarks.json").read_text())["landmarks"]
    assert {"person"} <= {lm["class"] for lm in landmarks}
    assert all(len(lm["covariance"]) == 2 and lm["observations"] >= 1 for lm in landmarks)
    rows = [line.split() for line in (out / "trajectory.tum").read_text().splitlines()]
    assert len(rows) == FRAMES and all(len(row) == 8 for row in rows)
    assert "map.yaml" in result.output and "ATE" in result.output


def test_ground_truth_poses_and_a_db3_of_the_same_frames_run_too(small_tum: Path,
                                                                  tmp_path: Path) -> None:
    out = tmp_path / "truth"
    result = runner.invoke(app, ["run", "--source", f"tum:{small_tum}", "--poses",
                                 "groundtruth", "--out", str(out), "--no-speech",
                                 "--no-baseline"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "run.json").read_text())
    assert report["source"]["poses"] == "groundtruth"
    assert report["ground_truth"]["ate_m"] == 0.0
    assert "open3d_full_resolution_ate_m" not in report["ground_truth"]
    recording = tmp_path / "tail.db3"
    result = runner.invoke(app, ["tum-to-db3", str(small_tum), str(recording), "--intrinsics",
                                 INTRINSICS])
    assert result.exit_code == 0 and f"({FRAMES} frames)" in result.output, result.output
    result = runner.invoke(app, ["tum-to-db3", str(small_tum), str(recording), "--frames", "0"])
    assert result.exit_code == 2 and "--frames must be at least 1" in result.output
    out = tmp_path / "bag"
    result = runner.invoke(app, ["run", "--source", f"bag:{recording}", "--camera-height",
                                 "1.4", "--out", str(out), "--no-speech"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "run.json").read_text())
    assert report["source"]["kind"] == "bag" and report["ground_truth"] is None
    assert report["source"]["first_frame"]["height_from"] == "given"


def _fails(arguments: list[str], out: Path, *expected: str, started: bool = True) -> None:
    """Exit 2 with ``expected`` said. A run that started removed the folder's older report
    (it is not this run's); one refused for its arguments never touched the folder."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "run.json").write_text("{}")   # an older run's report
    result = runner.invoke(app, [*arguments, "--out", str(out), "--no-speech"])
    assert result.exit_code == 2, result.output
    for text in expected:
        assert text in result.output, result.output
    assert (out / "run.json").exists() is not started
    assert not (out / "run.json.partial").exists()


def test_bad_inputs_exit_2_naming_the_file_and_leave_no_report(small_tum: Path,
                                                               tmp_path: Path) -> None:
    out = tmp_path / "out"
    photos = tmp_path / "photos"
    photos.mkdir()
    _fails(["run", "--source", f"tum:{photos}"], out, "rgb.txt: missing")
    _fails(["run", "--source", f"tum:{tmp_path / 'absent'}"], out, "no such folder")
    _fails(["run", "--source", f"tum:{small_tum}", "--intrinsics", "517.3,516.5"], out,
           "four numbers fx fy cx cy", started=False)
    _fails(["run", "--source", f"tum:{small_tum}", "--intrinsics", str(tmp_path / "k.txt")],
           out, "no such intrinsics file", started=False)
    _fails(["run", "--source", f"tum:{small_tum}", "--poses", "imu"], out,
           "--poses must be odometry or groundtruth", started=False)
    _fails(["run", "--source", f"tum:{small_tum}", "--record", str(tmp_path / "x.db3")], out,
           "--record FILE records a RealSense", started=False)
    _fails(["run", "--source", "nowhere:x"], out, "unknown source 'nowhere'", started=False)
    _fails(["run", "--source", f"tum:{small_tum}", "--camera-height", "0"], out,
           "camera_height_m", started=False)
    import shutil

    import cv2
    import numpy as np

    halved = tmp_path / "halved"
    shutil.copytree(small_tum, halved)
    depth = sorted((halved / "depth").iterdir())[4]
    cv2.imwrite(str(depth), np.zeros((240, 320), np.uint16))   # fails mid-run, at frame 5
    _fails(["run", "--source", f"tum:{halved}", "--intrinsics", INTRINSICS], out,
           f"{depth.name}: depth 320×240 and colour")
    broken = tmp_path / "broken.db3"
    broken.write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    _fails(["run", "--source", f"bag:{broken}"], out, "broken.db3")
    _fails(["run", "--source", "bag"], out, "bag: needs the file")


def test_a_folder_without_ground_truth_runs_on_odometry_and_refuses_groundtruth(
        small_tum: Path, tmp_path: Path) -> None:
    import shutil

    folder = tmp_path / "no_truth"
    shutil.copytree(small_tum, folder)
    (folder / "groundtruth.txt").unlink()
    (folder / "intrinsics.txt").write_text("517.3 516.5 318.6 255.3\n")
    _fails(["run", "--source", f"tum:{folder}", "--poses", "groundtruth"], tmp_path / "o",
           "groundtruth.txt: missing")
    out = tmp_path / "odometry"
    result = runner.invoke(app, ["run", "--source", f"tum:{folder}", "--out", str(out),
                                 "--no-speech"])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "run.json").read_text())["ground_truth"] is None


def test_realtime_plays_at_the_recordings_rate_and_reports_the_loops_figures(
        small_tum: Path, tmp_path: Path) -> None:
    import os

    cores = os.sched_getaffinity(0)
    out = tmp_path / "realtime"
    result = runner.invoke(app, ["run", "--source", f"tum:{small_tum}", "--intrinsics",
                                 INTRINSICS, "--realtime", "--out", str(out), "--no-speech",
                                 "--no-baseline"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "run.json").read_text())
    figures = report["realtime"]
    assert report["source"]["realtime"] is True
    assert figures["frames_processed"] + figures["frames_dropped"] == FRAMES
    assert figures["frames_processed"] == report["source"]["frames_used"]
    for key in ("frames_per_s", "detections_per_s", "latency_p50_ms", "latency_p99_ms",
                "worst_stall_ms"):
        assert figures[key] is not None and figures[key] >= 0, key
    # The frames came at 30 Hz (less the list's gaps): not faster than the recording.
    assert figures["frames_per_s"] <= 31
    assert "realtime:" in result.output
    config = (out / "config.yaml").read_text()
    assert "realtime: true" in config
    assert os.sched_getaffinity(0) == cores    # the loop's pin is undone with the source


def test_a_realtime_source_gives_the_loop_a_core_of_its_own_until_it_closes(
        small_tum: Path) -> None:
    import os

    from seatcane.config import load_config
    from seatcane.run_source import RunOptions, configured
    from seatcane.sources.tum import open_tum
    from seatcane_common.affinity import core_split

    cores = os.sched_getaffinity(0)
    split = core_split()   # None on a one-core machine: then nothing is pinned
    settings = configured(load_config(), f"tum:{small_tum}",
                          RunOptions(out=Path("."), realtime=True, intrinsics=(
                              517.3, 516.5, 318.6, 255.3)))
    source = open_tum(str(small_tum), settings)
    try:
        assert source.loop_cores == (split.loop if split is not None else None)
        assert os.sched_getaffinity(0) == (split.loop if split is not None else cores)
        worker = source.camera.worker
        assert worker is not None
        assert worker.cores == (split.detector if split is not None else None)
    finally:
        source.close()
    assert os.sched_getaffinity(0) == cores
    unpinned = settings.model_copy(update={"semantics": settings.semantics.model_copy(
        update={"worker": settings.semantics.worker.model_copy(update={"pin_cores": False})})})
    source = open_tum(str(small_tum), unpinned)
    try:
        assert source.loop_cores is None and os.sched_getaffinity(0) == cores
    finally:
        source.close()


def test_record_is_for_a_camera_and_a_db3(tmp_path: Path) -> None:
    from seatcane.config import load_config
    from seatcane.run_source import RunOptions, configured
    from seatcane.sources import SourceError

    settings = configured(load_config(), "realsense",
                          RunOptions(out=tmp_path, record=tmp_path / "cafe.db3"))
    assert settings.source.record_file == str(tmp_path / "cafe.db3")
    assert settings.source.realtime is True     # a live camera waits for nobody
    with pytest.raises(SourceError, match=r"records to \.db3"):
        configured(load_config(), "realsense", RunOptions(out=tmp_path,
                                                          record=tmp_path / "cafe.bag"))
