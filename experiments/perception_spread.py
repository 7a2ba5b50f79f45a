"""How far one object's observations spread over real frames, before (the box, its dominant
depth, no floor removed, no segmenter) and now: the figures of the real-perception issue.

    .venv/bin/python -m experiments.perception_spread [--tum-stride N]

joinmap runs the ``seatcane detect --depth`` command itself (the floor fitted to each frame);
the TUM tail runs the same library call with each frame's floor from its motion-capture pose
(the command has no pose input). Each detection's camera-frame position is put in the world
with the data set's poses; now, observations within 0.6 m of an object's anchor (as in
``tests/semantics/test_real_frames.py``, which says how the anchors were found) are that
object's; before, the same detections (the same boxes, frame by frame) are, wherever they
landed. An object's spread is the largest distance of its observations from their median.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from seatcane.config import load_config
from seatcane.detect_images import DetectOptions, detect_images
from seatcane.sources.tum import load_tum_folder
from seatcane_common.planes import FloorPlane
from semantics.masks import box_iou

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "rgbd"
JOINMAP_OBJECTS = {"armchair": ("chair", (-2.6, 4.15)),
                   "head-of-table chair": ("chair", (-1.48, 3.8))}
TUM_OBJECTS = {"empty office chair": ("chair", (-1.45, -0.3)),
               "seated person": ("person", (-0.85, 0.66))}
BEFORE_YAML = "semantics:\n  projection:\n    box_surface: mode\n  segmenter:\n    kind: none\n"


Box = tuple[float, float, float, float]
Seen = list[tuple[int, str, Box, np.ndarray]]   # frame, class, box, floor xy


def _spread(points: list[np.ndarray]) -> tuple[int, float, float]:
    if not points:
        return 0, float("nan"), float("nan")
    chosen = np.array(points)
    distances = np.linalg.norm(chosen - np.median(chosen, axis=0), axis=1)
    return len(chosen), float(distances.max()), float(np.percentile(distances, 90))


def spreads(now: Seen, before: Seen, objects: dict[str, tuple[str, tuple[float, float]]]
            ) -> dict[str, tuple[tuple[int, float, float], tuple[int, float, float]]]:
    """Each object's spread before and now, over the same detections."""
    table = {}
    for name, (cls, anchor) in objects.items():
        mine = [(frame, box, xy) for frame, c, box, xy in now
                if c == cls and np.hypot(*(xy - anchor)) < 0.6]
        then = [xy for frame, c, box, xy in before if c == cls and any(
            f == frame and box_iou(box, b) > 0.9 for f, b, _ in mine)]
        table[name] = (_spread(then), _spread([xy for _, _, xy in mine]))
    return table


def joinmap(before: bool, work: Path) -> Seen:
    folder = DATA / "slambook_joinmap"
    out = work / "joinmap.json"
    args = [sys.executable, "-m", "seatcane.cli", "detect",
            *[str(folder / "color" / f"{i}.png") for i in range(1, 6)],
            *[a for i in range(1, 6) for a in ("--depth", str(folder / "depth" / f"{i}.pgm"))],
            "--depth-scale", "1000", "--intrinsics", "518,519,325.5,253.5", "--json", str(out)]
    if before:
        config = work / "before.yaml"
        config.write_text(BEFORE_YAML)
        args += ["--config", str(config), "--no-floor"]
    subprocess.run(args, check=True, capture_output=True)
    poses = [list(map(float, line.split()))
             for line in (folder / "pose.txt").read_text().splitlines() if line.strip()]
    seen: Seen = []
    for index, (frame, pose) in enumerate(zip(json.loads(out.read_text()), poses,
                                              strict=True)):
        rotation = Rotation.from_quat(pose[3:]).as_matrix()
        for row in frame["detections"]:
            if "position_m" in row:
                point = rotation @ np.array(row["position_m"]) + pose[:3]
                seen.append((index, row["class"], tuple(row["box"]), point[[0, 2]]))  # y down
    return seen


def tum(before: bool, stride: int) -> Seen:
    frames = load_tum_folder(DATA / "tum_fr1_rpy_tail").frames[::stride]
    config = load_config(None)
    semantics = config.semantics
    segmenter, projection = semantics.segmenter, semantics.projection
    if before:
        segmenter = segmenter.updated(kind="none")
        projection = projection.updated(box_surface="mode")
    options = DetectOptions(detector=semantics.detector, segmenter=segmenter,
                            projection=projection, roles=semantics.roles,
                            floor_fit=semantics.floor_fit, depth_scale=5000.0,
                            intrinsics=(517.3, 516.5, 318.6, 255.3))
    floors: list[FloorPlane | None] = [
        None if before else FloorPlane.from_pose(f.T_world_camera)
        for f in frames if f.T_world_camera is not None]
    results = detect_images([f.rgb for f in frames], [f.depth for f in frames], options,
                            floors=floors)
    seen: Seen = []
    for index, (frame, result) in enumerate(zip(frames, results, strict=True)):
        pose = frame.T_world_camera
        assert pose is not None
        for row in result["detections"]:
            if "position_m" in row:
                point = pose[:3, :3] @ np.array(row["position_m"]) + pose[:3, 3]
                seen.append((index, row["class"], tuple(row["box"]), point[:2]))
    return seen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tum-stride", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as work:
        table = {**{f"joinmap {k}": v for k, v in spreads(
                    joinmap(False, Path(work)), joinmap(True, Path(work)),
                    JOINMAP_OBJECTS).items()},
                 **{f"TUM tail {k}": v for k, v in spreads(
                    tum(False, args.tum_stride), tum(True, args.tum_stride),
                    TUM_OBJECTS).items()}}
    print("object: observations, spread (largest distance from their median; p90) — before "
          "(box, dominant depth, no floor, no segmenter) → now")
    for name, ((n0, max0, p0), (n1, max1, p1)) in table.items():
        print(f"  {name:<30} before {n0:>3}: {max0:.2f} m (p90 {p0:.2f})   now {n1:>3}: "
              f"{max1:.2f} m (p90 {p1:.2f})")

if __name__ == "__main__":
    main()
