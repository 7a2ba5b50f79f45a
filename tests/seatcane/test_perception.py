"""The session's perception: detections of an earlier frame (finished off the loop) are
applied at that frame's pose and depth, and tagged with that frame's index."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane.config import load_config
from seatcane.session.perception import Perception, moved_to
from seatcane.session.state import EarlierDetections, SessionFrame
from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import pose2_to_transform
from semantics.detector import Detection
from slam.landmarks.planar import PlanarFrame, PlanarObservation, observation_id

K = Intrinsics(160, 120, 100.0, 100.0, 80.0, 60.0)


def test_moved_to_re_expresses_an_observation_in_the_later_pose() -> None:
    # Seen 2 m ahead from (0, 0, 0), the object is at (2, 0) in the world; from the later
    # pose, (1, 0) facing +y, it lies 1 m to the right: (0, -1) in that level frame.
    covariance = np.diag([0.04, 0.01])
    seen = PlanarObservation("chair", np.array([2.0, 0.0]), covariance, "seat")
    [moved] = moved_to([seen], (0.0, 0.0, 0.0), (1.0, 0.0, math.pi / 2))
    assert moved.xy == pytest.approx([0.0, -1.0], abs=1e-12)
    # The along-ray variance, once along x, now lies along the later frame's y.
    assert np.diag(moved.covariance) == pytest.approx([0.01, 0.04], abs=1e-12)


def _camera(x: float, yaw: float) -> np.ndarray:
    """A level camera at (x, 0), 1 m up, its optical axis along ``yaw``."""
    optical = np.array([[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0],
                        [0.0, 0.0, 0.0, 1.0]])   # optical (x right, y down, z ahead) → body
    body = pose2_to_transform(x, 0.0, yaw)
    body[2, 3] = 1.0
    return body @ optical


def test_earlier_detections_are_applied_at_their_own_frame(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    config = load_config()
    perception = Perception(config, K)
    fed: list[PlanarFrame] = []
    step = perception.slam.step

    def spy(frame: PlanarFrame) -> None:
        fed.append(frame)
        step(frame)

    monkeypatch.setattr(perception.slam, "step", spy)
    # A chair-sized box 2 m ahead of the first camera (its mask, an instance's).
    depth = np.full((120, 160), 6.0, dtype=np.float32)
    depth[40:80, 60:100] = 2.0
    mask = np.zeros((120, 160), dtype=bool)
    mask[40:80, 60:100] = True
    chair = Detection("chair", 0.9, (60.0, 40.0, 100.0, 80.0), mask)
    first, later = _camera(0.0, 0.0), _camera(1.0, math.pi / 2)
    empty = np.zeros((120, 160), dtype=np.float32)
    perception.step(SessionFrame(0.0, depth, K, first, []), 0, fuse_grid=False)
    perception.step(SessionFrame(0.1, empty, K, later, []), 1, fuse_grid=False)
    perception.step(SessionFrame(0.2, empty, K, later, [], earlier=(
        EarlierDetections(2, depth, K, first, [chair], 0.0),)), 2, fuse_grid=False)
    [observation] = fed[2].observations
    assert observation.observation_id == observation_id(0, 0)   # frame 0's, not frame 2's
    # A flat face square to the camera, above the floor, is a chair's back rest seen from
    # behind: the back rest's middle lies half its thickness behind the face
    # (``projection.back_rest_thickness_m``), the centre 0.2 m behind that
    # (``projection.back_to_centre_m``), 2.225 m ahead of the first camera; from the later
    # pose, (1, 0) facing +y, that is 1.225 m to the right, level with it (2 cm: a lattice
    # sample's worth).
    assert observation.xy[0] == pytest.approx(0.0, abs=0.02)
    assert observation.xy[1] == pytest.approx(-1.225, abs=0.02)


def test_the_grid_is_fused_at_the_landmark_maps_pose_not_the_odometrys(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """When the landmark map has corrected the odometry (here: 0.5 m and 10° of drift), the
    depth goes into the grid at the corrected pose, where the landmarks and the user's pose
    are; the camera's height and tilt stay the odometry's."""
    from seatcane_common.grid import CellState
    from slam.landmarks.planar import planar_pose

    perception = Perception(load_config(), K)
    odometry = _camera(0.0, 0.0)
    corrected = (0.5, 0.0, math.radians(10.0))
    depth = np.full((120, 160), 2.0, dtype=np.float32)   # a wall 2 m ahead, every pixel
    perception.step(SessionFrame(0.0, np.zeros_like(depth), K, odometry, []), 0,
                    fuse_grid=False)
    monkeypatch.setattr(perception, "pose", lambda: corrected)
    frame = SessionFrame(0.1, depth, K, odometry, [])
    moved = perception.map_camera(frame)
    assert planar_pose(moved) == pytest.approx(corrected, abs=1e-9)
    assert moved[2, 3] == pytest.approx(odometry[2, 3], abs=1e-12)
    assert moved[2, :3] == pytest.approx(odometry[2, :3], abs=1e-12)
    perception.fuse(frame)
    grid = perception.grid()
    # The wall's middle: 2 m along the corrected heading from the corrected position, not
    # 2 m along x from the odometry's (0.5 m and 0.35 m away: 10 and 7 cells of 5 cm).
    c, s = math.cos(corrected[2]), math.sin(corrected[2])
    there = np.array([[0.5 + 2.0 * c, 2.0 * s]])
    assert grid.near(there, 0.1).any() and (grid.states[grid.near(there, 0.1)]
                                            == CellState.OCCUPIED).any()
    assert not (grid.states[grid.near(np.array([[2.0, 0.0]]), 0.1)] == CellState.OCCUPIED).any()
