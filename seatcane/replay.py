"""``seatcane replay``: a recording played back through the same session, decision by decision.

The session is rebuilt from the recording's configuration and fed its frames in order; each
output (state, motor intensities, code, pattern, sentences) must equal the recorded one. The
session is deterministic given its frames (seeded planning bounded by iterations), so a
difference means the code changed what it decides — what a regression check wants to know.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seatcane.session import Session
from seatcane.sources.recording import load_recording, output_record


@dataclass
class ReplayResult:
    frames: int
    final_state: str
    differences: list[tuple[int, dict[str, Any], dict[str, Any]]] = field(default_factory=list)

    @property
    def same(self) -> bool:
        return not self.differences


def replay(folder: Path | str, max_differences: int = 10) -> ReplayResult:
    recording = load_recording(folder)
    session = Session(recording.config, recording.intrinsics)
    result = ReplayResult(recording.frames, "")
    for index in range(recording.frames):
        output = output_record(session.step(recording.frame(index)))
        if output != recording.outputs[index] and len(result.differences) < max_differences:
            result.differences.append((index, recording.outputs[index], output))
    result.final_state = session.state.value
    return result
