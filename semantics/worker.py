"""Detection off the control loop: the detector (and its segmenter) on a worker thread, at
its own rate.

The loop hands the worker each frame (``submit``, which never waits) and collects what has
finished (``results``); each result carries its own frame — index, time stamp, depth and
whatever the caller attached (the camera's pose then) — so its observations are applied at
the pose of the frame they were seen in, not the frame they arrive with. A frame handed in
while the worker is busy replaces the one waiting, if any: the newest frame is the one worth
detecting, and the loop never queues behind a slow model. The model runs at most at
``max_rate_hz`` (None: as fast as it can).

The inference libraries (OpenCV's DNN, the TFLite runtime) release the GIL while they run,
so the loop keeps its core.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from seatcane_common.affinity import pin_this_thread
from semantics.detector import Detection, Detector
from semantics.errors import SemanticsError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class DetectionJob:
    """One frame for the detector, stamped."""

    index: int
    t: float
    image: NDArray[np.uint8]
    context: Any = None       # the caller's: depth, intrinsics, the camera's pose


@dataclass(frozen=True)
class DetectionResult:
    job: DetectionJob
    detections: list[Detection]
    seconds: float            # the detector's time on it


@dataclass
class WorkerStats:
    submitted: int = 0
    replaced: int = 0          # waiting frames a newer one took the place of
    detected: int = 0
    busy_s: float = 0.0
    started_at: float = field(default_factory=time.perf_counter)

    def rate_hz(self) -> float:
        elapsed = time.perf_counter() - self.started_at
        return self.detected / elapsed if elapsed > 0 else 0.0


class DetectionWorker:
    """A detector on its own thread. Use as a context manager, or call ``close``."""

    def __init__(self, detector: Detector, max_rate_hz: float | None = None,
                 nice: int = 0, cores: frozenset[int] | None = None) -> None:
        if max_rate_hz is not None and max_rate_hz <= 0:
            raise SemanticsError(f"the detection rate must be positive, got {max_rate_hz}")
        self.detector = detector
        self.min_interval_s = 0.0 if max_rate_hz is None else 1.0 / max_rate_hz
        self.nice = nice   # how much lower the thread's priority is than the process's
        self.cores = cores  # the cores the thread runs on (None: wherever the system puts it)
        self.stats = WorkerStats()
        self._pending: DetectionJob | None = None
        self._done: list[DetectionResult] = []
        self._error: BaseException | None = None
        self._closed = False
        self._busy = False
        self._condition = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="detection", daemon=True)
        self._thread.start()

    def submit(self, job: DetectionJob) -> None:
        """Hand a frame over; never waits. A frame still waiting is replaced."""
        with self._condition:
            self._raise_failure()
            if self._closed:
                raise SemanticsError("the detection worker is closed")
            if self._pending is not None:
                self.stats.replaced += 1
            self._pending = job
            self.stats.submitted += 1
            self._condition.notify()

    def results(self) -> list[DetectionResult]:
        """What has finished since the last call, oldest first."""
        with self._condition:
            self._raise_failure()
            done, self._done = self._done, []
            return done

    def drain(self, timeout_s: float = 10.0) -> list[DetectionResult]:
        """Wait until the waiting frame (if any) is done; then :meth:`results`."""
        deadline = time.monotonic() + timeout_s
        with self._condition:
            while (self._pending is not None or self._busy) and self._error is None \
                    and not self._closed and self._thread.is_alive():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise SemanticsError(f"the detector did not finish within {timeout_s} s")
                self._condition.wait(remaining)
        return self.results()

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the worker: a frame still waiting is dropped (counted as replaced), one in
        the detector is finished first (up to ``timeout_s``)."""
        with self._condition:
            self._closed = True
            if self._pending is not None:
                self._pending = None
                self.stats.replaced += 1
            self._condition.notify_all()
        self._thread.join(timeout=timeout_s)

    def __enter__(self) -> DetectionWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _raise_failure(self) -> None:
        if self._error is not None:
            raise SemanticsError(f"the detector failed on its worker: {self._error}") \
                from self._error

    def _run(self) -> None:
        if self.cores is not None:
            pin_this_thread(self.cores)
        if self.nice and hasattr(os, "setpriority") and hasattr(threading, "get_native_id"):
            # This thread only (Linux: a thread's id is a process id to setpriority): the
            # control loop wins the CPU when both want it.
            try:
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(),
                               os.getpriority(os.PRIO_PROCESS, 0) + self.nice)
            except OSError as exc:
                logger.warning("could not lower the detection thread's priority: %s", exc)
        last_start = -float("inf")
        while True:
            with self._condition:
                while self._pending is None and not self._closed:
                    self._condition.wait()
                if self._closed:
                    return
                wait = last_start + self.min_interval_s - time.perf_counter()
                if wait > 0:   # the configured rate: let newer frames replace this one
                    self._condition.wait(wait)
                    continue
                job, self._pending = self._pending, None
                assert job is not None
                self._busy = True
            last_start = time.perf_counter()
            try:
                detections = self.detector.detect(job.image)
            except Exception as exc:   # reported to the loop at its next call
                logger.exception("the detector failed on frame %d", job.index)
                with self._condition:
                    self._error, self._busy = exc, False
                    self._condition.notify_all()
                return
            seconds = time.perf_counter() - last_start
            with self._condition:
                self._done.append(DetectionResult(job, detections, seconds))
                self.stats.detected += 1
                self.stats.busy_s += seconds
                self._busy = False
                self._condition.notify_all()
