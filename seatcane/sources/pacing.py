"""A recording played as a live camera plays: frames arrive at their recorded rate whether
the loop is ready or not.

A reader thread (the camera's USB thread, in effect) reads each frame and hands it over when
its time comes; the slot holds one frame, so a frame the loop has not taken by the time the
next one arrives is dropped, as a camera's driver drops it. The loop never queues behind
itself: it always gets the newest frame, and ``dropped`` says how many it missed.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace

from seatcane.sources.camera import RawFrame

log = logging.getLogger(__name__)


class PacedFrames:
    """Frames from ``read`` (an iterator over a recording, in time order), at their rate."""

    def __init__(self, read: Callable[[], Iterator[RawFrame]], speed: float = 1.0) -> None:
        self._read = read
        self._speed = speed
        self._slot: RawFrame | None = None
        self._ended = False
        self._error: BaseException | None = None
        self._closed = False
        self.delivered = 0
        self.dropped = 0
        self._condition = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)
        self._thread.start()

    def next(self) -> RawFrame | None:
        """The newest frame (waiting for one if none has arrived), or None at the end."""
        with self._condition:
            while self._slot is None and not self._ended and self._error is None:
                self._condition.wait()
            if self._error is not None:
                raise self._error
            frame, self._slot = self._slot, None
            return frame

    def close(self) -> None:
        with self._condition:
            self._closed = True
            self._condition.notify_all()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        try:
            start_wall: float | None = None
            start_t = 0.0
            for frame in self._read():
                if start_wall is None:
                    start_wall, start_t = time.perf_counter(), frame.t
                due = start_wall + (frame.t - start_t) / self._speed
                with self._condition:
                    # Wait for the frame's time (or the close); the loop may take frames
                    # meanwhile.
                    while not self._closed:
                        remaining = due - time.perf_counter()
                        if remaining <= 0:
                            break
                        self._condition.wait(remaining)
                    if self._closed:
                        return
                    if self._slot is not None:
                        self.dropped += 1
                    self._slot = replace(frame, received_s=time.perf_counter())
                    self.delivered += 1
                    self._condition.notify_all()
        except BaseException as exc:   # the loop re-raises it on its thread
            with self._condition:
                self._error = exc
                self._condition.notify_all()
            return
        with self._condition:
            self._ended = True
            self._condition.notify_all()
