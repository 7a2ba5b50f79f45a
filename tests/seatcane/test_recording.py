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
