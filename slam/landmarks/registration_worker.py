"""Keyframe registrations off the frame loop.

A registration costs a few hundred milliseconds here, most of it Open3D's FPFH features —
which hold the GIL the whole time (measured: a 360 ms ``compute_fpfh_feature`` on a worker
thread left the main thread without the interpreter for 358 ms), so a thread would stall the
loop as much as running it inline. The registrations run in a child process instead
(``RegistrationWorkerMode.PROCESS``): the parent sends each keyframe cloud once, then
requests (two keyframes, the estimate's guess, a seed) down a pipe, and a reader thread
collects the answers. The child is a plain ``python -m`` subprocess, not ``multiprocessing``:
a Dask worker is a daemonic process, and those may not have ``multiprocessing`` children.

``RegistrationWorkerMode.INLINE`` registers on the caller's thread, at the request: the same
answers (the child runs the same seeded code), for profiling and where no child may start.
"""

from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
import threading
import time
import traceback
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from typing import IO, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from slam.errors import SlamError
from slam.landmarks.config import PlaceRecognitionConfig, RegistrationWorkerMode
from slam.landmarks.planar import Pose2
from slam.landmarks.registration import (
    PreparedCloud,
    Registration,
    SearchWindow,
    prepare,
    register,
)

log = logging.getLogger(__name__)


class RegistrationWorkerError(SlamError):
    """The registration worker failed or exited."""


@dataclass(frozen=True)
class RegistrationRequest:
    id: int
    old: int          # keyframe indices
    new: int
    guess: Pose2      # the new keyframe in the old one's frame, by the estimate
    seed: int
    window: SearchWindow | None = None   # how far from the guess it may be (the drift)


class PreparedClouds:
    """Keyframe clouds by index, and a small cache of them prepared (normals and features,
    computed once however many registrations a keyframe takes part in: a revisit registers
    the same few keyframes again and again)."""

    def __init__(self, config: PlaceRecognitionConfig) -> None:
        self.config = config
        self.clouds: dict[int, NDArray[np.float32]] = {}
        self._prepared: OrderedDict[int, PreparedCloud] = OrderedDict()

    def prepared(self, keyframe: int) -> PreparedCloud:
        if keyframe in self._prepared:
            self._prepared.move_to_end(keyframe)
            return self._prepared[keyframe]
        ready = prepare(self.clouds[keyframe], self.config.voxel_m, self.config.min_points)
        self._prepared[keyframe] = ready
        if len(self._prepared) > self.config.cache_keyframes:
            self._prepared.popitem(last=False)
        return ready

    def register(self, request: RegistrationRequest) -> Registration | None:
        return register(self.prepared(request.old), self.prepared(request.new), request.guess,
                        self.config, seed=request.seed, window=request.window)


class RegistrationWorker(Protocol):
    def submit(self, request: RegistrationRequest,
               clouds: dict[int, NDArray[np.float32]]) -> None:
        """Start a registration (``clouds`` holds the request's two keyframes' clouds)."""

    def result(self, request_id: int) -> Registration | None:
        """The registration (None when the clouds do not match), waiting for it."""

    def start(self) -> None:
        """Get ready (a child process takes a second to import its libraries)."""

    def close(self) -> None: ...


class InlineRegistrationWorker:
    """Registers at the request, on the caller's thread."""

    def __init__(self, config: PlaceRecognitionConfig) -> None:
        self._clouds = PreparedClouds(config)
        self._results: dict[int, Registration | None] = {}

    def start(self) -> None:
        pass

    def submit(self, request: RegistrationRequest,
               clouds: dict[int, NDArray[np.float32]]) -> None:
        self._clouds.clouds.update(clouds)
        self._results[request.id] = self._clouds.register(request)

    def result(self, request_id: int) -> Registration | None:
        if request_id not in self._results:
            raise RegistrationWorkerError(f"no registration request {request_id}")
        return self._results.pop(request_id)

    def close(self) -> None:
        self._results.clear()


class ProcessRegistrationWorker:
    """Registers in a child process (started on the first request, or by ``start``)."""

    def __init__(self, config: PlaceRecognitionConfig) -> None:
        self.config = config
        self._process: subprocess.Popen[bytes] | None = None
        self._sent: set[int] = set()          # keyframes whose cloud the child has
        self._results: dict[int, Registration | None] = {}
        self._failures: dict[int, str] = {}
        self._exited = False
        self._condition = threading.Condition()
        self._reader: threading.Thread | None = None
        self._finalizer: weakref.finalize | None = None

    def start(self) -> None:
        if self._process is not None:
            return
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        self._process = subprocess.Popen(
            [sys.executable, "-m", "slam.landmarks.registration_worker",
             str(self.config.worker_nice)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        assert self._process.stdin is not None and self._process.stdout is not None
        pickle.dump(self.config.model_dump(mode="json"), self._process.stdin)
        self._reader = threading.Thread(target=self._read, args=(self._process.stdout,),
                                        name="registration-results", daemon=True)
        self._reader.start()
        self._finalizer = weakref.finalize(self, _stop, self._process)
        log.debug("registration worker started (pid %d)", self._process.pid)

    def submit(self, request: RegistrationRequest,
               clouds: dict[int, NDArray[np.float32]]) -> None:
        self.start()
        assert self._process is not None and self._process.stdin is not None
        try:
            for keyframe in (request.old, request.new):
                if keyframe not in self._sent:
                    pickle.dump(("cloud", keyframe, clouds[keyframe]), self._process.stdin)
                    self._sent.add(keyframe)
            pickle.dump(("register", request), self._process.stdin)
            self._process.stdin.flush()
        except (BrokenPipeError, OSError) as error:
            raise self._exit_error() from error

    def result(self, request_id: int) -> Registration | None:
        with self._condition:
            while request_id not in self._results and request_id not in self._failures \
                    and not self._exited:
                self._condition.wait()
            if request_id in self._failures:
                raise RegistrationWorkerError(
                    f"registration {request_id} failed in the worker:\n"
                    f"{self._failures.pop(request_id)}")
            if request_id in self._results:
                return self._results.pop(request_id)
            raise self._exit_error()

    def close(self) -> None:
        """End the child (a later request starts a new one)."""
        if self._finalizer is not None:
            self._finalizer()
        if self._reader is not None:
            self._reader.join(timeout=5.0)
        self._process, self._reader, self._finalizer = None, None, None
        self._sent.clear()
        self._results.clear()
        self._failures.clear()
        self._exited = False

    def _exit_error(self) -> RegistrationWorkerError:
        process = self._process
        status = process.poll() if process is not None else None
        return RegistrationWorkerError(
            f"the registration worker (pid {process.pid if process else '?'}) exited with "
            f"status {status}: place recognition cannot go on (its stderr says why)")

    def _read(self, stream: IO[bytes]) -> None:
        try:
            while True:
                kind, request_id, payload = pickle.load(stream)
                with self._condition:
                    if kind == "done":
                        self._results[request_id] = payload
                    else:
                        self._failures[request_id] = payload
                    self._condition.notify_all()
        except (EOFError, OSError, pickle.UnpicklingError):
            pass
        with self._condition:
            self._exited = True
            self._condition.notify_all()


def _stop(process: subprocess.Popen[bytes]) -> None:
    """End the child: its input closed, it finishes what it has and exits."""
    try:
        if process.stdin is not None:
            process.stdin.close()
        process.wait(timeout=10.0)
    except (OSError, subprocess.TimeoutExpired):
        process.kill()
        process.wait()


def make_worker(config: PlaceRecognitionConfig) -> RegistrationWorker:
    if config.worker is RegistrationWorkerMode.PROCESS:
        return ProcessRegistrationWorker(config)
    return InlineRegistrationWorker(config)


# --- the child --------------------------------------------------------------------------------

def serve(requests: IO[bytes], answers: IO[bytes]) -> None:
    """Answer registration requests until the input ends."""
    config = PlaceRecognitionConfig.model_validate(pickle.load(requests))
    clouds = PreparedClouds(config)
    while True:
        try:
            message: Any = pickle.load(requests)
        except EOFError:
            return
        if message[0] == "cloud":
            clouds.clouds[message[1]] = message[2]
            continue
        request: RegistrationRequest = message[1]
        started = time.perf_counter()
        try:
            answer: tuple[str, int, Any] = ("done", request.id, clouds.register(request))
        except Exception:   # the parent raises it, with the traceback
            answer = ("failed", request.id, traceback.format_exc())
        log.debug("registration %d → %d: %.0f ms", request.old, request.new,
                  1e3 * (time.perf_counter() - started))
        pickle.dump(answer, answers)
        answers.flush()


def main() -> None:
    # The protocol owns the real standard output; anything a library prints goes to stderr.
    answers = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    if len(sys.argv) > 1 and hasattr(os, "nice"):
        os.nice(int(sys.argv[1]))
    serve(sys.stdin.buffer, answers)


if __name__ == "__main__":
    main()
