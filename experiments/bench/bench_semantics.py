"""Benchmark: projecting 10 detections of an 848×480 frame (budget ≤ 2 ms), and the OpenCV
backend's inference per image on this CPU.

    .venv/bin/python experiments/bench/bench_semantics.py [--repeats N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from experiments.bench.pinning import pin_to_one_core
from seatcane_common.pinhole import PinholeLike, deproject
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
    args = parser.parse_args()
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


if __name__ == "__main__":
    main()
