"""Keyframe registrations off the frame loop: the worker process, its errors, the fixed
latency at which place recognition takes its answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slam.landmarks import registration_worker
from slam.landmarks.config import PlaceRecognitionConfig, RegistrationWorkerMode
from slam.landmarks.planar import PlanarFrame
from slam.landmarks.registration_worker import (
    ProcessRegistrationWorker,
    RegistrationRequest,
    RegistrationWorkerError,
)
from tests.slam.test_place_recognition import _cloud, _drifted_revisit


def _views() -> tuple[np.ndarray, np.ndarray]:
    old, _ = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, _ = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    return old, new


def test_the_worker_process_answers_as_the_inline_registration_does() -> None:
    old, new = _views()
    config = PlaceRecognitionConfig()
    request = RegistrationRequest(0, 0, 10, (0.3, 0.2, 0.1), seed=10)
    worker = ProcessRegistrationWorker(config)
    try:
        worker.submit(request, {0: old, 10: new})
        answer = worker.result(0)
    finally:
        worker.close()
    inline = registration_worker.InlineRegistrationWorker(config)
    inline.submit(request, {0: old, 10: new})
    expected = inline.result(0)
    assert answer is not None and expected is not None
    # Open3D's ICP sums in parallel, so the last bits may vary (1e-9, as in one process).
    assert np.allclose([*answer.delta, answer.fitness], [*expected.delta, expected.fitness],
                       rtol=0, atol=1e-9)


def test_registrations_do_not_run_in_the_frame_loops_process(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """With the worker process, the loop's process never registers: here it cannot (its
    ``register`` raises), and the match still enters the graph."""
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a registration ran in the frame loop's process")

    monkeypatch.setattr(registration_worker, "register", refuse)
    config = PlaceRecognitionConfig(min_age_keyframes=10, min_consistent_matches=1)
    places, stats = _drifted_revisit(config)
    try:
        places.recognise()
        assert places.drain() and stats.place_matches == 1
    finally:
        places.close()
    assert stats.place_registrations >= 1


def test_an_answer_is_taken_exactly_the_latency_later() -> None:
    """Asked at keyframe 10 (t = 10 s), the answer enters at the first keyframe 2 s later in
    the walk's time (t = 13 s: the frame at 11 s makes no keyframe), not before — whenever
    the worker finished (inline: at once) — so a walk gives one map on any machine."""
    config = PlaceRecognitionConfig(min_age_keyframes=10, min_consistent_matches=1,
                                    worker=RegistrationWorkerMode.INLINE, result_latency_s=2.0)
    places, stats = _drifted_revisit(config)
    entered = [places.recognise()]
    for t in (11.0, 13.0, 15.0):   # standing still: a keyframe every interval_s (2 s)
        if places.chain.advance(PlanarFrame(t, (4.5, 0.0, math.pi / 2 + 0.15), [])):
            entered.append(places.recognise())
    assert places.chain.times[-2:] == [13.0, 15.0]
    assert entered == [False, True, False] and stats.place_matches == 1


def test_no_keyframe_asks_while_as_many_registrations_as_allowed_are_open() -> None:
    config = PlaceRecognitionConfig(min_age_keyframes=10, min_consistent_matches=1,
                                    worker=RegistrationWorkerMode.INLINE,
                                    place_candidates=3, max_open_registrations=1)
    places, stats = _drifted_revisit(config)
    places.recognise()
    assert stats.place_registrations == 1


def test_a_worker_that_dies_is_a_clear_error() -> None:
    old, new = _views()
    worker = ProcessRegistrationWorker(PlaceRecognitionConfig())
    try:
        worker.start()
        assert worker._process is not None
        worker._process.kill()
        worker._process.wait()
        with pytest.raises(RegistrationWorkerError, match="exited with status -9"):
            worker.submit(RegistrationRequest(0, 0, 10, (0.0, 0.0, 0.0), 10), {0: old, 10: new})
            worker.result(0)
    finally:
        worker.close()


def test_a_registration_that_fails_in_the_worker_names_its_error() -> None:
    """A cloud that is not N×3 points fails in the child; the parent raises it, with the
    child's traceback."""
    old, _ = _views()
    worker = ProcessRegistrationWorker(PlaceRecognitionConfig())
    try:
        worker.submit(RegistrationRequest(0, 0, 10, (0.0, 0.0, 0.0), 10),
                      {0: old, 10: np.zeros((100, 2), dtype=np.float32)})
        with pytest.raises(RegistrationWorkerError,
                           match=r"(?s)registration 0 failed.*Traceback.*RuntimeError"):
            worker.result(0)
    finally:
        worker.close()
