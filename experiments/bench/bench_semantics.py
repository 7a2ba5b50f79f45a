"""Benchmark: projecting 10 detections of an 848×480 frame (budget ≤ 2 ms), the OpenCV
backend's inference per image on this CPU, detector + segmenter + projection on a real
640×480 RGB-D frame, and the rate the detection worker reaches beside the simulated session
loop — all on one core.

    .venv/bin/python -m experiments.bench.bench_semantics [--repeats N]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from pathlib import Path

import cv2
import numpy as np

from experiments.bench.pinning import pin_to_one_core
from seatcane_common.pinhole import Intrinsics, PinholeLike, deproject
from semantics.backends import SimulatedBackend
from semantics.detector import Detection
from semantics.opencv_backend import OpenCvYoloxDetector
from semantics.projection import project_all
from sim.camera import SimCamera
from sim.detector import SimulatedDetector
from sim.kinematics import CaneMount
from sim.scene import VenueScene
from sim.venues import load_venue

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "detector"
JOINMAP = DATA.parent / "rgbd" / "slambook_joinmap"


def _percentiles(times: list[float]) -> str:
    return f"median {np.median(times):.1f} ms, p95 {np.percentile(times, 95):.1f} ms"


def bench_real_frame(repeats: int) -> None:
    """YOLOX-Nano, the segmenter (full and half width) and the projection on joinmap's
    frame 5 (640×480, real Kinect depth), the floor fitted to the frame."""
    from semantics.backends import make_detector, make_segmenter
    from semantics.config import SegmenterSettings
    from semantics.floor import estimate_floor
    from semantics.masks import segmenter_class_ids, segmenter_masks

    image = np.asarray(cv2.imread(str(JOINMAP / "color" / "5.png")), dtype=np.uint8)
    depth = np.asarray(cv2.imread(str(JOINMAP / "depth" / "5.pgm"), cv2.IMREAD_UNCHANGED),
                       dtype=np.float32) / 1000.0
    intrinsics = Intrinsics(640, 480, 518.0, 519.0, 325.5, 253.5)
    detector = make_detector()
    for label, settings in (("full-width", SegmenterSettings(width="full")),
                            ("half-width", SegmenterSettings(width="half"))):
        segmenter = make_segmenter(settings)
        class_ids = segmenter_class_ids(segmenter.labels, settings)
        detect, segment, place = [], [], []
        masked: list[Detection] = []
        for _ in range(repeats + 1):   # the first, warming up, not counted
            start = time.perf_counter()
            boxes = detector.detect(image)
            middle = time.perf_counter()
            masked, _ = segmenter_masks(boxes, segmenter.segment(image), class_ids, settings)
            after = time.perf_counter()
            project_all(masked, depth, intrinsics, floor=estimate_floor(depth, intrinsics))
            end = time.perf_counter()
            detect.append((middle - start) * 1e3)
            segment.append((after - middle) * 1e3)
            place.append((end - after) * 1e3)
        detect, segment, place = detect[1:], segment[1:], place[1:]
        total = list(np.array(detect) + np.array(segment) + np.array(place))
        print(f"real 640×480 frame (joinmap 5), {label} segmenter: detector "
              f"{_percentiles(detect)}; segmenter + masks {_percentiles(segment)}; floor fit "
              f"+ projection of {len(masked)} detections {_percentiles(place)}; together "
              f"{_percentiles(total)}")


def bench_worker_beside_session(seconds_cap: float, cores: list[int]) -> None:
    """The simulated session's loop on the main thread (one core), the detection worker
    (YOLOX + the segmenter, on real TUM frames) beside it on the other core — DESIGN.md's
    budgets leave the detector out of the loop's core: the worker's rate, and the loop's
    frame time against the loop alone in the same run."""
    from seatcane.config import load_config
    from seatcane.runners.sim_session import run_simulated_session
    from seatcane.sources.tum import load_tum_folder
    from semantics.backends import make_detector
    from semantics.config import SegmenterSettings
    from semantics.worker import DetectionJob, DetectionWorker

    frames = [frame.read()[0][:, :, ::-1].copy()
              for frame in load_tum_folder(DATA.parent / "rgbd" / "tum_fr1_rpy_tail"
                                           ).frames[:30]]
    config = load_config(None).updated(venue="room1")

    def session_frame_times(worker: DetectionWorker | None) -> list[float]:
        stamps: list[float] = []

        def tick(_: object) -> None:
            stamps.append(time.perf_counter())
            if worker is not None:   # the camera's frame handed to the worker, as live
                worker.submit(DetectionJob(len(stamps), 0.0, frames[len(stamps) % 30]))
            if stamps[-1] - stamps[0] > seconds_cap:
                raise _EnoughFramesError

        with contextlib.suppress(_EnoughFramesError):
            run_simulated_session(config, progress=tick)
        return list(np.diff(stamps) * 1e3)

    worker_settings = config.semantics.worker
    alone = session_frame_times(None)
    print(f"session loop alone (room1, simulated camera rendered in the loop): frame "
          f"{_percentiles(alone)}")
    for label in ("full", "half"):
        detector = make_detector(segmenter=SegmenterSettings(width=label))
        if worker_settings.opencv_threads is not None:   # as the live source sets it
            cv2.setNumThreads(worker_settings.opencv_threads)
        if len(cores) >= 2:   # the worker's thread is made on the second core, the loop
            os.sched_setaffinity(0, {cores[1]})   # stays on the first
        worker = DetectionWorker(detector, max_rate_hz=None)
        if len(cores) >= 2:
            os.sched_setaffinity(0, {cores[0]})
        with worker:
            beside = session_frame_times(worker)
            rate = worker.stats.rate_hz()
            per_detection = worker.stats.busy_s / max(worker.stats.detected, 1) * 1e3
        print(f"  with the worker ({label}-width segmenter, its own core) beside it: frame "
              f"{_percentiles(beside)}, ratio {np.median(beside) / np.median(alone):.2f}; "
              f"the worker reached {rate:.1f} detections/s ({per_detection:.0f} ms each)")


class _EnoughFramesError(Exception):
    """Stops the session once the benchmark has seen enough frames."""


def _median_projection(detection: Detection, depth: np.ndarray, intrinsics: PinholeLike
                       ) -> np.ndarray | None:
    """The baseline: the median depth of all the mask's valid pixels, at the mask's centroid."""
    rows, cols = np.nonzero(detection.region(depth.shape[:2]))
    z = depth[rows, cols]
    valid = np.isfinite(z) & (z > 0)
    if not valid.any():
        return None
    points = deproject(intrinsics, cols[valid], rows[valid], z[valid])
    return np.median(points, axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--session-seconds", type=float, default=20.0)
    args = parser.parse_args()
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    pin_to_one_core()
    venue = load_venue("cafe:size=8,seed=1")
    camera = SimCamera(VenueScene(venue), rng=np.random.default_rng(0))
    pose = camera.scene.venue.start
    image = camera.render(CaneMount().camera_pose((pose.x, pose.y + 1.0, pose.yaw)))
    detections = SimulatedBackend(SimulatedDetector(venue, rng=np.random.default_rng(1))
                                  ).detect(image)
    while len(detections) < 10:
        detections += detections[: 10 - len(detections)]
    detections = detections[:10]
    # Interleaved with a baseline in the same run (the straightforward projection: every mask
    # pixel's depth, their median, deprojected), so a noisy machine shows in both.
    times, baseline = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        project_all(detections, image.depth, image.intrinsics)
        times.append((time.perf_counter() - start) * 1e3)
        start = time.perf_counter()
        for detection in detections:
            _median_projection(detection, image.depth, image.intrinsics)
        baseline.append((time.perf_counter() - start) * 1e3)
    print(f"projection, 10 detections on 848×480: median {np.median(times):.2f} ms, p95 "
          f"{np.percentile(times, 95):.2f} ms (budget 2 ms); whole-mask median baseline "
          f"{np.median(baseline):.2f} ms, ratio {np.median(times) / np.median(baseline):.2f}")
    detector = OpenCvYoloxDetector(DATA / "yolox_nano.onnx", DATA / "coco80.names")
    for path in sorted((DATA / "images").iterdir()):
        photo = np.asarray(cv2.imread(str(path)), dtype=np.uint8)
        detector.detect(photo)
        times = []
        for _ in range(max(5, args.repeats // 5)):
            start = time.perf_counter()
            detector.detect(photo)
            times.append((time.perf_counter() - start) * 1e3)
        print(f"YOLOX-Nano via cv2.dnn, {path.name} {photo.shape[1]}×{photo.shape[0]}: median "
              f"{np.median(times):.1f} ms, p95 {np.percentile(times, 95):.1f} ms")

    bench_real_frame(max(5, args.repeats // 5))
    bench_worker_beside_session(args.session_seconds, cores)


if __name__ == "__main__":
    main()
