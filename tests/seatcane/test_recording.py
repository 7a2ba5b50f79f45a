"""Session recordings: written while the session runs, played back to the same decisions;
broken recordings are clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from seatcane.cli import app
from seatcane.config import load_config
from seatcane.replay import replay
from seatcane.runners.sim_session import run_simulated_session
from seatcane.sources.recording import RecordingError, load_recording
from seatcane.speech import TextSpeaker


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    folder = tmp_path_factory.mktemp("recording")
    # 424×240: a replay's fidelity to its recording does not depend on the image size, and
    # a quarter of the pixels records and replays four times faster.
    config = load_config(overrides={"venue": "room1", "seed": 2,
                                    "sim": {"camera": {"width": 424, "height": 240}}})
    config = config.model_copy(update={"session": config.session.model_copy(
        update={"speech": False})})
    run = run_simulated_session(config, speaker=TextSpeaker(), record_dir=folder)
    return folder, run.report


def test_a_replay_decides_as_the_recorded_session(recorded: tuple[Path, dict[str, object]]
                                                  ) -> None:
    folder, report = recorded
    recording = load_recording(folder)
    assert recording.frames == len(recording.outputs) > 100
    assert recording.config.navigation.max_iterations is not None   # planning by iterations
    result = replay(folder)
    assert result.same, result.differences[:2]
    assert result.final_state == report["final_state"] == "arrived"


def test_the_replay_command(recorded: tuple[Path, dict[str, object]]) -> None:
    folder, _ = recorded
    result = CliRunner().invoke(app, ["replay", str(folder)])
    assert result.exit_code == 0, result.output
    assert "same decisions" in result.output


def test_broken_recordings_are_clear_errors(recorded: tuple[Path, dict[str, object]],
                                            tmp_path: Path) -> None:
    folder, _ = recorded
    with pytest.raises(RecordingError, match="not a seatcane recording"):
        load_recording(tmp_path)
    header = json.loads((folder / "recording.json").read_text())
    future = tmp_path / "future"
    future.mkdir()
    (future / "recording.json").write_text(json.dumps({**header, "version": 99}))
    with pytest.raises(RecordingError, match="format version 99"):
        load_recording(future)
    cut = tmp_path / "cut"
    cut.mkdir()
    for name in ("recording.json", "config.yaml", "outputs.jsonl"):
        (cut / name).write_bytes((folder / name).read_bytes())
    (cut / "frames").mkdir()
    with pytest.raises(RecordingError, match=r"000000\.npz: missing"):
        replay(cut)
    result = CliRunner().invoke(app, ["replay", str(tmp_path / "nowhere")])
    assert result.exit_code == 2 and "not a seatcane recording" in result.output


def test_a_recording_is_a_source_the_loop_runs_to_the_same_decisions(
        recorded: tuple[Path, dict[str, object]]) -> None:
    from seatcane.run import run_session
    from seatcane.sources import open_source
    from seatcane.sources.recording import RecordingSource, output_record

    folder, _ = recorded
    source = open_source(f"recording:{folder}", load_config())
    assert isinstance(source, RecordingSource)
    outputs: list[dict[str, object]] = []
    session = run_session(source.config, source, source_name="recording",
                          speaker=TextSpeaker(),
                          observers=[lambda s, f, out: outputs.append(output_record(out))])
    assert outputs == source.recording.outputs
    assert source.frame() is None and session.state.value == "arrived"


def test_detections_finished_off_the_loop_are_recorded_with_their_frame(
        tmp_path: Path) -> None:
    """A live frame carries no detections of its own and those of earlier frames (the
    detection worker's); the recording keeps them and which frame they were seen in, and
    gives them back with that frame's depth and pose, and their masks' kind."""
    import numpy as np

    from seatcane.session.state import EarlierDetections, SessionFrame, SessionOutput, SessionState
    from seatcane.sources.recording import RecordingWriter
    from seatcane_common.pinhole import Intrinsics
    from semantics.detector import Detection

    intrinsics = Intrinsics(8, 6, 5.0, 5.0, 4.0, 3.0)

    def pose(x: float) -> np.ndarray:
        matrix = np.eye(4)
        matrix[0, 3] = x
        return matrix

    def depth(value: float) -> np.ndarray:
        return np.full((6, 8), value, dtype=np.float32)

    mask = np.zeros((6, 8), dtype=bool)
    mask[1:4, 2:5] = True
    chair = Detection("chair", 0.8, (2.0, 1.0, 5.0, 4.0), mask, instance_mask=False)
    person = Detection("person", 0.6, (0.0, 0.0, 3.0, 6.0))
    frames = [SessionFrame(0.0, depth(1.0), intrinsics, pose(0.0), [], detector_ran=False),
              SessionFrame(0.1, depth(2.0), intrinsics, pose(0.5), [], detector_ran=False),
              SessionFrame(0.2, depth(3.0), intrinsics, pose(1.0), [], earlier=(
                  EarlierDetections(2, depth(1.0), intrinsics, pose(0.0), [chair], 0.0),
                  EarlierDetections(1, depth(2.0), intrinsics, pose(0.5), [person], 0.1)))]
    writer = RecordingWriter(tmp_path, load_config(), intrinsics, "test")
    for frame in frames:
        writer.write(frame, SessionOutput(SessionState.SCANNING, (0.0, 0.0)))
    writer.close()
    recording = load_recording(tmp_path)
    assert recording.frame(0).earlier == ()
    # Which frames had detections with them (no news of who left, without).
    assert [recording.frame(k).detector_ran for k in range(3)] == [False, False, True]
    [first, second] = recording.frame(2).earlier
    assert (first.frames_ago, second.frames_ago) == (2, 1)
    assert float(first.depth[0, 0]) == 1.0 and first.T_world_camera[0, 3] == 0.0
    assert float(second.depth[0, 0]) == 2.0 and second.T_world_camera[0, 3] == 0.5
    [again] = first.detections
    assert again.cls == "chair" and not again.instance_mask and again.mask is not None
    assert np.array_equal(again.mask, mask)
    assert second.detections[0].cls == "person" and second.detections[0].mask is None
