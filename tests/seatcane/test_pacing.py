"""A recording played at its rate (``sources.pacing``): a slow loop gets the newest frame and
the ones it missed are counted as dropped, never queued; the reader's error reaches the
loop."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest

from seatcane.sources.camera import RawFrame
from seatcane.sources.pacing import PacedFrames

RATE_HZ = 100.0
# A loop that does nothing but take frames keeps up with 10 Hz even on a loaded 2-core CI
# machine (a 10 ms period did not: a 10 ms stall there dropped a frame).
KEPT_UP_RATE_HZ = 10.0


def _frames(count: int, rate_hz: float = RATE_HZ) -> Iterator[RawFrame]:
    for k in range(count):
        yield RawFrame(1000.0 + k / rate_hz, np.zeros((2, 2, 3), np.uint8),
                       np.full((2, 2), k, np.uint16))


def test_a_loop_that_keeps_up_gets_every_frame_in_order() -> None:
    paced = PacedFrames(lambda: _frames(10, KEPT_UP_RATE_HZ))
    got = []
    while (frame := paced.next()) is not None:
        got.append(int(frame.depth[0, 0]))
        assert frame.received_s is not None
    paced.close()
    assert got == list(range(10)) and paced.dropped == 0 and paced.delivered == 10


def test_a_slow_loop_gets_the_newest_frame_and_drops_are_counted() -> None:
    paced = PacedFrames(lambda: _frames(60))
    got = []
    begin = time.perf_counter()
    while (frame := paced.next()) is not None:
        got.append(int(frame.depth[0, 0]))
        time.sleep(3.0 / RATE_HZ)   # a loop three frame periods long
    paced.close()
    elapsed = time.perf_counter() - begin
    # Played at its rate, not at the loop's: 0.6 s of frames take about 0.6 s, not 1.8 s.
    assert elapsed < 1.2, elapsed
    assert got == sorted(got) and got[-1] == 59
    assert paced.dropped == 60 - len(got) and paced.dropped >= 25


def test_the_readers_error_is_raised_on_the_loop() -> None:
    def broken() -> Iterator[RawFrame]:
        yield from _frames(2)
        raise OSError("frame 3: unreadable")

    paced = PacedFrames(broken)
    with pytest.raises(OSError, match="frame 3: unreadable"):
        while paced.next() is not None:
            pass
    paced.close()
