"""Chairs and people placed right on real frames: the real detector (YOLOX-Nano) and the
real segmenter (DeepLabV3-MobileNetV2) on real Kinect frames, each observation put in the
world with the data set's own camera poses. The projection, not the poses, decides how far
the observations of one object spread.

How the positions checked here were found: each frame's detections were drawn with their
world positions over the colour image and matched to the objects by eye (the armchair is
the white wing chair, in every joinmap frame; the TUM scan's empty chair is the dark-blue
office chair left of the desk, the person sits behind the desk); the anchors below are
those objects' positions read that way, to ±0.2 m. Observations are gathered within 0.6 m
of an anchor (the objects are more than 0.6 m apart, but for joinmap's dining chairs, which
stand 0.5 m apart along the table, and are not gathered by anchor) and must agree with
their own median, which no anchor enters.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from seatcane.sources.tum import TUM_DEPTH_UNITS_PER_M, load_tum_folder
from seatcane_common.pinhole import Intrinsics
from seatcane_common.planes import FloorPlane
from semantics.backends import make_detector
from semantics.config import SegmenterSettings
from semantics.floor import estimate_floor
from semantics.projection import Observation, project
from tests.conftest import shared_data

SEGMENTER = SegmenterSettings()
JOINMAP_INTRINSICS = Intrinsics(640, 480, 518.0, 519.0, 325.5, 253.5)   # MANIFEST.md
TUM_INTRINSICS = Intrinsics(640, 480, 517.3, 516.5, 318.6, 255.3)
# The joinmap poses' world is the Kinect's: y points down, so the floor plane is x–z.
ARMCHAIR_XZ = (-2.6, 4.15)
# The dining chair at the head of the table, in frames 1–4 (right of the armchair in 2–4).
HEAD_CHAIR_XZ = (-1.48, 3.8)
# The TUM scan's motion-capture world has z up and the floor at z = 0 (the desk top's points
# lie at z = 0.75 ± 0.03 over the scan, the floor's at 0.0).
TUM_CHAIR_XY = (-1.55, -0.3)
TUM_PERSON_XY = (-0.9, 0.67)
# The desk, L-shaped: the footprint of the points 0.70–0.80 m above the floor over the scan
# (every tenth frame's, on a 0.1 m raster), as two rectangles (x range, y range).
TUM_DESK = (((-0.6, 1.0), (-0.1, 0.75)), ((0.25, 1.0), (0.75, 1.5)))


@functools.cache
def _joinmap() -> list[tuple[int, Observation, NDArray[np.float64], NDArray[np.float32]]]:
    """(frame, observation, world position, depth image) of every detection kept."""
    folder = shared_data("rgbd/slambook_joinmap")
    detector = make_detector(segmenter=SEGMENTER)
    poses = [list(map(float, line.split()))
             for line in (folder / "pose.txt").read_text().splitlines() if line.strip()]
    found = []
    for frame in range(1, 6):
        image = cv2.imread(str(folder / "color" / f"{frame}.png"))
        depth = cv2.imread(str(folder / "depth" / f"{frame}.pgm"),
                           cv2.IMREAD_UNCHANGED).astype(np.float32) / 1000.0
        pose = poses[frame - 1]
        rotation = Rotation.from_quat(pose[3:]).as_matrix()
        # No gravity in the poses' world: the floor is fitted to each frame.
        floor = estimate_floor(depth, JOINMAP_INTRINSICS)
        assert floor is not None, f"no floor fitted in joinmap frame {frame}"
        for index, detection in enumerate(detector.detect(np.asarray(image, dtype=np.uint8))):
            seen = project(detection, depth, JOINMAP_INTRINSICS, detection_id=index,
                           floor=floor)
            if isinstance(seen, Observation):
                found.append((frame, seen, rotation @ seen.position + pose[:3], depth))
    return found


def _near(points: list[NDArray[np.float64]], anchor: tuple[float, float]
          ) -> NDArray[np.float64]:
    chosen = np.array([p for p in points if np.hypot(*(p - anchor)) < 0.6])
    return chosen


def _spread(points: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(points - np.median(points, axis=0), axis=1).max())


def test_joinmap_armchair_agrees_over_all_five_frames() -> None:
    chairs = [(frame, world[[0, 2]]) for frame, seen, world, _ in _joinmap()
              if seen.cls == "chair"]
    near = [(frame, xz) for frame, xz in chairs if np.hypot(*(xz - ARMCHAIR_XZ)) < 0.6]
    assert sorted(frame for frame, _ in near) == [1, 2, 3, 4, 5]
    # Before (box, depth mode): 1.4 m over the five frames. 0.25 m: the bound.
    assert _spread(np.array([xz for _, xz in near])) <= 0.25


def test_joinmap_head_chair_agrees_over_the_frames_that_see_it() -> None:
    chairs = [(frame, world[[0, 2]]) for frame, seen, world, _ in _joinmap()
              if seen.cls == "chair"]
    near = [(frame, xz) for frame, xz in chairs if np.hypot(*(xz - HEAD_CHAIR_XZ)) < 0.6]
    assert len({frame for frame, _ in near}) >= 3
    assert _spread(np.array([xz for _, xz in near])) <= 0.25


def test_joinmap_no_chair_lands_behind_the_room() -> None:
    """A chair's centre lies within a chair's depth (0.7 m) of the nearest fifth of its box's
    depths: behind that is the wall the box also holds."""
    for frame, seen, _, depth in _joinmap():
        if seen.cls != "chair":
            continue
        u = JOINMAP_INTRINSICS.fx * seen.position[0] / seen.position[2] + JOINMAP_INTRINSICS.ppx
        v = JOINMAP_INTRINSICS.fy * seen.position[1] / seen.position[2] + JOINMAP_INTRINSICS.ppy
        window = depth[max(int(v) - 40, 0):int(v) + 40, max(int(u) - 40, 0):int(u) + 40]
        near = float(np.percentile(window[window > 0], 20))
        assert seen.position[2] <= near + 0.7, (frame, seen.position)


def test_joinmap_couch_is_not_a_chair() -> None:
    # YOLOX names the couch of frame 5 "chair" and "couch" over one box; the segmenter sees
    # sofa there. Its position (camera frame 5, x 1.6 m right, 3.8–4.0 m ahead):
    there = [seen.cls for frame, seen, _, _ in _joinmap()
             if frame == 5 and seen.position[0] > 1.2]
    assert there == ["couch"]


@functools.cache
def _tum() -> list[tuple[str, NDArray[np.float64]]]:
    folder = load_tum_folder(shared_data("rgbd/tum_fr1_rpy_tail"))
    detector = make_detector(segmenter=SEGMENTER)
    found = []
    # Every third frame (92 of the association list's 274, 10 a second): the test's time,
    # not its result.
    for frame in folder.frames[::3]:
        rgb, raw = frame.read()
        depth = (raw / TUM_DEPTH_UNITS_PER_M).astype(np.float32)
        assert frame.T_world_camera is not None
        floor = FloorPlane.from_pose(frame.T_world_camera)
        for index, detection in enumerate(detector.detect(np.ascontiguousarray(rgb[:, :, ::-1]))):
            seen = project(detection, depth, TUM_INTRINSICS, detection_id=index, floor=floor)
            if isinstance(seen, Observation):
                world = frame.T_world_camera[:3, :3] @ seen.position \
                    + frame.T_world_camera[:3, 3]
                found.append((seen.cls, world))
    return found


def test_tum_empty_chair_agrees_over_the_scan() -> None:
    chairs = _near([world[:2] for cls, world in _tum() if cls == "chair"], TUM_CHAIR_XY)
    assert len(chairs) >= 10
    assert _spread(chairs) <= 0.2


def test_tum_seated_person_is_a_person_at_one_floor_position() -> None:
    people = _near([world[:2] for cls, world in _tum() if cls == "person"], TUM_PERSON_XY)
    assert len(people) >= 30
    assert _spread(people) <= 0.3
    chairs_there = _near([world[:2] for cls, world in _tum() if cls == "chair"], TUM_PERSON_XY)
    assert len(chairs_there) == 0   # the person is never a chair


@pytest.mark.parametrize("role_class", ["chair", "person", "couch"])
def test_tum_nothing_is_mapped_inside_the_desk(role_class: str) -> None:
    # (Before the seat-height limit, the monitor — which YOLOX called a chair in a blurred
    # frame, and the segmenter half called a chair too — was mapped here, 1.14 m up.)
    inside = [world for cls, world in _tum() if cls == role_class and any(
        x0 < world[0] < x1 and y0 < world[1] < y1 for (x0, x1), (y0, y1) in TUM_DESK)]
    assert inside == []
