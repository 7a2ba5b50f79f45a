"""Speaking the overview and the failure messages offline, without blocking the loop.

espeak-ng runs in a worker thread that takes sentences from a queue, so the control loop
only enqueues. Where espeak-ng is missing (or speech is off), sentences are shown as text
and a warning says once why nothing is heard.
"""

from __future__ import annotations

import logging
import queue
import shutil
import subprocess
import threading
from typing import Protocol

log = logging.getLogger(__name__)

ESPEAK = "espeak-ng"
# A sentence longer than this in seconds is cut short (espeak-ng hung on a broken device).
SPEAK_TIMEOUT_S = 20.0


class Speaker(Protocol):
    def say(self, sentence: str) -> None: ...

    def close(self) -> None: ...


class TextSpeaker:
    """Sentences as text: for a terminal without audio, or speech switched off."""

    def __init__(self, why: str | None = None) -> None:
        self.said: list[str] = []
        if why:
            log.warning("speech off: %s; messages are shown as text", why)

    def say(self, sentence: str) -> None:
        self.said.append(sentence)
        log.info("say: %s", sentence)

    def close(self) -> None:
        return None


class EspeakSpeaker:
    """espeak-ng in a worker thread; ``say`` never waits for the audio."""

    def __init__(self, executable: str, voice: str = "en", words_per_minute: int = 160) -> None:
        self.executable = executable
        self.voice = voice
        self.words_per_minute = words_per_minute
        self.said: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._thread = threading.Thread(target=self._work, name="speech", daemon=True)
        self._thread.start()

    def say(self, sentence: str) -> None:
        self.said.append(sentence)
        log.info("say: %s", sentence)
        self._queue.put(sentence)

    def close(self) -> None:
        self._queue.put(None)
        self._thread.join(timeout=SPEAK_TIMEOUT_S)

    def _work(self) -> None:
        while (sentence := self._queue.get()) is not None:
            try:
                subprocess.run([self.executable, "-v", self.voice, "-s",
                                str(self.words_per_minute), "--", sentence],
                               check=False, capture_output=True, timeout=SPEAK_TIMEOUT_S)
            except (OSError, subprocess.TimeoutExpired) as exc:
                log.warning("espeak-ng failed (%s): %s", exc, sentence)


def make_speaker(enabled: bool) -> Speaker:
    if not enabled:
        return TextSpeaker()
    executable = shutil.which(ESPEAK)
    if executable is None:
        return TextSpeaker(f"{ESPEAK} is not installed (apt install espeak-ng)")
    return EspeakSpeaker(executable)
