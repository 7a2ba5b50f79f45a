"""Speech: espeak-ng off the control loop, and text when it is missing or switched off."""

from __future__ import annotations

import logging
import stat
from pathlib import Path

import pytest

from seatcane import speech
from seatcane.speech import EspeakSpeaker, TextSpeaker, make_speaker


def _fake_espeak(tmp_path: Path) -> tuple[Path, Path]:
    """An espeak-ng stand-in that takes half a second per sentence and logs its arguments
    (the hardware edge: no audio device here)."""
    heard = tmp_path / "heard.txt"
    script = tmp_path / "espeak-ng"
    script.write_text(f"#!/bin/sh\nsleep 0.5\necho \"$@\" >> {heard}\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script, heard


def test_saying_does_not_wait_for_the_audio(tmp_path: Path) -> None:
    script, heard = _fake_espeak(tmp_path)
    speaker = EspeakSpeaker(str(script))
    speaker.say("Chair found about 3 meters away in the 2 o'clock direction")
    speaker.say("You have reached the seat.")
    # say() returned while the first sentence is still being spoken.
    assert not heard.exists()
    speaker.close()
    lines = heard.read_text().splitlines()
    assert len(lines) == 2 and lines[0].endswith("2 o'clock direction")
    assert "-v en" in lines[0]


def test_without_espeak_the_sentences_are_text_and_a_warning_says_why(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setattr(speech.shutil, "which", lambda name: None)
    with caplog.at_level(logging.WARNING, logger="seatcane.speech"):
        speaker = make_speaker(True)
    assert isinstance(speaker, TextSpeaker)
    assert "espeak-ng is not installed" in caplog.text
    speaker.say("Tracking lost.")
    assert speaker.said == ["Tracking lost."]


def test_speech_switched_off_is_text_without_a_warning(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="seatcane.speech"):
        speaker = make_speaker(False)
    assert isinstance(speaker, TextSpeaker) and caplog.text == ""
