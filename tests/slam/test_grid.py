"""The occupancy grid from depth: accuracy against ground truth on the paper's rooms, tilt,
drop-offs, clamped log-odds, rebuilds, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane_common.cane import CaneGeometry
from seatcane_common.grid import CellState
from seatcane_common.transforms import R_BODY_OPTICAL, make_transform, rot_y, rot_z
from sim.camera import SimCamera
from sim.config import CameraConfig
from sim.kinematics import ScanMotion
from sim.scene import VenueScene
from sim.venues import Venue, load_venue, parse_venue
from slam.grid.config import FloorMode, GridConfig
from slam.grid.floor import FloorEstimator
from slam.grid.mapping import GridMapper
from tests.slam.walks import grid_scan

# The acceptance of the grid issue, measured by slam.eval.grid_metrics (seen region = cells the grid
# knows inside the venue; IoU with one cell of tolerance, the quantisation of both maps).
MIN_IOU = 0.8
MIN_FREE_PRECISION = 0.99


@pytest.mark.parametrize(("venue", "seed"), [("room1", 0), ("room2", 0), ("room2", 1),
                                             ("room3", 0)])
def test_rooms_with_ground_truth_poses(venue: str, seed: int) -> None:
    run = grid_scan(load_venue(venue), seed)
    assert run.metrics["occupied_iou"] >= MIN_IOU, run.metrics
    assert run.metrics["free_precision"] >= MIN_FREE_PRECISION, run.metrics
    assert run.metrics["seen_fraction"] > 0.6, run.metrics  # a scan in place sees most of it
    assert abs(run.mapper.floor.height) < 0.01  # RANSAC finds the floor at z = 0


@pytest.mark.parametrize(("pitch", "roll"), [(10.0, 0.0), (45.0, 0.0), (25.0, 15.0),
                                             (35.0, -15.0), (10.0, -15.0), (45.0, 15.0)])
def test_tilt_proof(pitch: float, roll: float) -> None:
    run = grid_scan(load_venue("room2"), 2, cane=CaneGeometry(pitch_deg=pitch, roll_deg=roll))
    assert run.metrics["occupied_iou"] >= MIN_IOU, run.metrics
    assert run.metrics["free_precision"] >= MIN_FREE_PRECISION, run.metrics


STEP_DOWN = """
walls: [[0, 0], [4, 0], [4, 5], [0, 5]]
objects: [{id: c1, class: chair, pose: [3.2, 4.3, -1.57]}]
drops: [{id: stairs, polygon: [[0.8, 2.6], [2.6, 2.6], [2.6, 3.6], [0.8, 3.6]], depth: 0.18}]
start: {pose: [2.0, 1.0, 1.57]}
"""


def test_a_step_down_shows_up_as_occupied() -> None:
    venue = parse_venue(STEP_DOWN)
    run = grid_scan(venue, 0)
    grid = run.mapper.gridmap()
    # Cells inside the sunken area, in the world frame (the start pose at the origin).
    x, y, yaw = run.world_in_venue
    inside = [(px, py) for px in np.linspace(0.9, 2.5, 9) for py in np.linspace(2.7, 3.5, 5)]
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[c * (px - x) + s * (py - y), -s * (px - x) + c * (py - y)]
                      for px, py in inside])
    states = grid.state_at(local)
    seen = states != CellState.UNKNOWN
    assert seen.mean() > 0.5
    assert (states[seen] == CellState.OCCUPIED).mean() > 0.9
    assert run.metrics["free_precision"] >= MIN_FREE_PRECISION


def _box_room(objects: str = "[]") -> Venue:
    return parse_venue("walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\n"
                       f"objects: {objects}\nstart: {{pose: [1, 3, 0]}}\n")


def _pose(x: float, y: float, z: float, yaw: float = 0.0, pitch: float = 0.3) -> np.ndarray:
    return make_transform(rot_z(yaw) @ rot_y(pitch) @ R_BODY_OPTICAL, np.array([x, y, z]))


def test_a_person_who_leaves_is_cleared_from_the_map() -> None:
    with_person = _box_room("[{id: p1, class: person, pose: [3, 3, 3.14]}]")
    without = _box_room()
    config = CameraConfig(render_color=False)
    camera_a = SimCamera(VenueScene(with_person), config, np.random.default_rng(0))
    camera_b = SimCamera(VenueScene(without), config, np.random.default_rng(1))
    mapper = GridMapper(camera_a.intrinsics)
    pose = _pose(1.0, 3.0, 0.85)
    spot = np.array([[2.87, 3.0]])  # the person's front, the face the camera sees
    for _ in range(20):
        mapper.step(camera_a.render(pose).depth, pose)
    assert mapper.gridmap().state_at(spot)[0] == CellState.OCCUPIED
    for _ in range(20):  # clamped at +3.5, so 20 frames of free floor outvote it
        mapper.step(camera_b.render(pose).depth, pose)
    assert mapper.gridmap().state_at(spot)[0] == CellState.FREE


def test_bad_input_is_skipped_counted_and_never_fused() -> None:
    camera = SimCamera(VenueScene(_box_room()), CameraConfig(render_color=False),
                       np.random.default_rng(0))
    mapper = GridMapper(camera.intrinsics)
    pose = _pose(1.0, 3.0, 0.85)
    depth = camera.render(pose).depth
    mapper.step(depth, pose)
    before = mapper.grid.log_odds.copy()
    nan_pose = pose.copy()
    nan_pose[0, 3] = np.nan
    assert not mapper.step(depth, nan_pose).fused
    skewed = pose.copy()
    skewed[:3, :3] *= 2.0  # not a rotation
    assert not mapper.step(depth, skewed).fused
    assert not mapper.step(np.full_like(depth, np.nan), pose).fused
    assert not mapper.step(np.zeros_like(depth), pose).fused
    assert not mapper.step(-np.ones_like(depth), pose).fused
    assert not mapper.step(depth[:100], pose).fused
    np.testing.assert_array_equal(mapper.grid.log_odds, before)  # nothing fused
    skipped = mapper.input_stats.frames_skipped
    assert skipped == {"pose": 2, "no valid depth": 3, "shape": 1}
    # Pixels that are NaN, infinite or negative in an otherwise good frame are dropped.
    dirty = depth.copy()
    dirty[:10] = np.nan
    dirty[10:20] = np.inf
    dirty[20:30] = -1.0
    assert mapper.step(dirty, pose).fused
    invalid = mapper.input_stats.pixels_invalid
    # The all-NaN frame's pixels are counted too: 407040 of them, then 10 rows of 848.
    assert invalid["nan"] == 407040 + 8480 and invalid["inf"] == 8480
    assert invalid["negative"] == 407040 + 8480
    assert np.isfinite(mapper.grid.log_odds).all()


def test_floor_is_estimated_or_given() -> None:
    camera = SimCamera(VenueScene(_box_room()), CameraConfig(render_color=False),
                       np.random.default_rng(0))
    pose = _pose(1.0, 3.0, 0.85)
    shifted = pose.copy()
    shifted[2, 3] += 0.12  # the world's z = 0 is 12 cm below this floor
    estimated = GridMapper(camera.intrinsics, GridConfig(floor_height_m=0.0))
    for _ in range(5):
        estimated.step(camera.render(pose).depth, shifted)
    assert estimated.floor.height == pytest.approx(0.12, abs=0.01)
    given = GridMapper(camera.intrinsics, GridConfig(floor_mode=FloorMode.GIVEN,
                                                     floor_height_m=0.12))
    given.step(camera.render(pose).depth, shifted)
    assert given.floor.height == 0.12
    # Either way the floor is free, not a sheet of obstacles 12 cm high.
    for mapper in (estimated, given):
        assert mapper.gridmap().state_at(np.array([[2.5, 3.0]]))[0] == CellState.FREE


def _mapper_with_keyframes(venue: str = "room3") -> tuple[GridMapper, list[np.ndarray]]:
    room = load_venue(venue)
    camera = SimCamera(VenueScene(room), CameraConfig(render_color=False),
                       np.random.default_rng(4))
    scan = ScanMotion(room.start.pose)
    mapper = GridMapper(camera.intrinsics)
    poses = []
    for key, t in enumerate(np.linspace(0.0, scan.duration, 24)):
        pose = scan.camera_pose(float(t))
        mapper.step(camera.render(pose).depth, pose, keyframe=key)
        poses.append(pose)
    return mapper, poses


def test_rebuild_after_moving_poses_equals_fusing_from_scratch() -> None:
    mapper, poses = _mapper_with_keyframes()
    moved = {}
    for key in (3, 4, 5):
        pose = poses[key].copy()
        pose[:2, 3] += (0.15, -0.1)
        pose[:3, :3] = rot_z(0.05) @ pose[:3, :3]
        moved[key] = pose
    assert mapper.rebuild(moved) == {3, 4, 5}
    incremental = mapper.gridmap()
    mapper.rebuild(incremental=False)
    scratch = mapper.gridmap()
    lo = np.maximum(incremental.origin, scratch.origin)
    hi = np.minimum(incremental.bounds()[2:], scratch.bounds()[2:])
    xs = np.arange(lo[0] + 0.025, hi[0], 0.05)
    ys = np.arange(lo[1] + 0.025, hi[1], 0.05)
    points = np.array([(x, y) for x in xs for y in ys])
    np.testing.assert_array_equal(incremental.state_at(points), scratch.state_at(points))
    assert mapper.rebuild({}) == set()


def test_rebuild_follows_a_shifted_trajectory() -> None:
    mapper, poses = _mapper_with_keyframes("room2")
    before = mapper.gridmap()
    shift = {key: pose.copy() for key, pose in enumerate(poses)}
    for pose in shift.values():
        pose[0, 3] += 1.0  # every keyframe 1 m further along x: the map moves with them
    mapper.rebuild(shift)
    after = mapper.gridmap()
    probe = np.array([[2.0, 3.3], [1.0, 2.0]])  # chair c2, and open floor
    along_x = np.array([1.0, 0.0])
    np.testing.assert_array_equal(after.state_at(probe + along_x), before.state_at(probe))


def test_keyframes_are_compact() -> None:
    mapper, _ = _mapper_with_keyframes()
    sizes = [k.nbytes for k in mapper.keyframes.values()]
    assert max(sizes) < 200_000  # int16 mm, voxel-downsampled: ≤ 200 kB a keyframe


def test_inflation_and_distance() -> None:
    from seatcane_common.grid import GridMap

    states = np.zeros((20, 20), dtype=np.int8)
    states[10, 10] = CellState.OCCUPIED
    grid = GridMap(states, 0.05, (0.0, 0.0))
    distance = grid.distance_to_obstacle()
    assert distance[10, 10] == 0 and distance[10, 13] == pytest.approx(0.15)
    inflated = grid.inflated(0.12)
    assert inflated.states[10, 12] == CellState.OCCUPIED  # 0.10 m away
    assert inflated.states[10, 13] == CellState.FREE       # 0.15 m away
    unknown = states.copy()
    unknown[0, :] = CellState.UNKNOWN
    assert GridMap(unknown, 0.05, (0, 0)).inflated(0.06).states[1, 5] == CellState.OCCUPIED
    assert GridMap(unknown, 0.05, (0, 0)).inflated(
        0.06, unknown_is_obstacle=False).states[1, 5] == CellState.FREE


def _plane_points(height: float, centre: tuple[float, float], half_width: float,
                  rng: np.random.Generator, count: int = 2000) -> np.ndarray:
    """A level patch of points at ``height`` (1 cm of depth noise), as a frame would see it."""
    xy = np.asarray(centre) + rng.uniform(-half_width, half_width, size=(count, 2))
    z = height + rng.normal(0.0, 0.01, size=(count, 1))
    return np.hstack([xy, z]).astype(np.float32)


def test_the_floor_does_not_climb_onto_what_stands_on_it() -> None:
    """The real TUM desk scan: the floor is seen for a few frames, then only a low shelf, seats
    and the desk; each was accepted as the floor in turn and the floor climbed to the desk
    (0.63 m), making the desk free and the real floor a drop-off."""
    rng = np.random.default_rng(3)
    floor = FloorEstimator(GridConfig())
    camera = np.array([0.0, 0.0])
    for _ in range(3):
        floor.update(_plane_points(0.0, (1.5, 0.0), 0.8, rng), camera)
    assert floor.height == pytest.approx(0.0, abs=0.01)
    for step in (0.12, 0.2, 0.3, 0.42, 0.55, 0.64):  # each within the band of the last
        for _ in range(10):
            floor.update(_plane_points(step, (1.2, 0.0), 0.4, rng), camera)
            assert floor.frame_plane is None   # the frame is measured from the level floor
    assert floor.height == pytest.approx(0.0, abs=0.01)
    # Drift is followed: a floor 3 cm higher (the odometry's height drifting) is accepted.
    for _ in range(30):
        floor.update(_plane_points(0.03, (1.5, 0.0), 0.8, rng), camera)
    assert floor.height == pytest.approx(0.03, abs=0.01)
    assert floor.frame_plane is not None


def test_a_lower_floor_replaces_a_platform_seen_first() -> None:
    rng = np.random.default_rng(4)
    floor = FloorEstimator(GridConfig())
    camera = np.array([0.0, 0.0])
    floor.update(_plane_points(0.15, (1.0, 0.0), 0.5, rng), camera)  # a low stage, first
    assert floor.height == pytest.approx(0.15, abs=0.01)
    for _ in range(30):
        floor.update(_plane_points(-0.05, (2.0, 0.0), 1.0, rng), camera)
    assert floor.height == pytest.approx(-0.05, abs=0.01)


def test_far_floor_may_read_higher_by_the_pose_tilt() -> None:
    """A degree or two of the pose's tilt lifts the floor 3 m off by 5–10 cm: still the floor.
    The same rise a metre off is something standing on it."""
    rng = np.random.default_rng(5)
    camera = np.array([0.0, 0.0])
    far = FloorEstimator(GridConfig())
    near = FloorEstimator(GridConfig())
    for estimator in (far, near):
        estimator.update(_plane_points(0.0, (1.0, 0.0), 0.5, rng), camera)
    far.update(_plane_points(0.12, (3.5, 0.0), 0.5, rng), camera)
    near.update(_plane_points(0.12, (1.0, 0.0), 0.3, rng), camera)
    assert far.frame_plane is not None and far.height > 0.0
    assert near.frame_plane is None and near.height == pytest.approx(0.0, abs=0.01)


def test_a_rebuild_keeps_each_keyframes_own_floor_plane() -> None:
    """The pose tilted 3° (gravity's error): the far floor reads 0.2 m high, so heights are
    taken above the frame's own floor plane. A rebuild after a loop closure re-fuses the
    kept keyframe scans: it must use their planes too, moved with them, or the far floor
    comes back as a wall of obstacles."""
    camera = SimCamera(VenueScene(_box_room()), CameraConfig(render_color=False),
                       np.random.default_rng(7))
    mapper = GridMapper(camera.intrinsics)
    for key, yaw in enumerate((-0.3, 0.0, 0.3)):
        true_pose = _pose(1.0, 3.0, 0.85, yaw=yaw, pitch=0.35)
        centre = make_transform(np.eye(3), true_pose[:3, 3])
        tilt = centre @ make_transform(rot_y(math.radians(3.0)), np.zeros(3)) \
            @ np.linalg.inv(centre)
        mapper.step(camera.render(true_pose).depth, tilt @ true_pose, keyframe=key)
    far_floor = np.array([[4.2, 3.0], [4.6, 3.0], [4.4, 2.8]])   # 3.2–3.6 m ahead
    assert (mapper.gridmap().state_at(far_floor) == CellState.FREE).all()
    mapper.rebuild(incremental=False)
    assert (mapper.gridmap().state_at(far_floor) == CellState.FREE).all()
    # Moved (a loop closure's correction: 1 m along x), the planes move with the scans.
    shifted = {key: keyframe.T_world_camera.copy() for key, keyframe in mapper.keyframes.items()}
    for pose in shifted.values():
        pose[0, 3] += 1.0
    mapper.rebuild(shifted)
    assert (mapper.gridmap().state_at(far_floor + np.array([1.0, 0.0])) == CellState.FREE).all()
