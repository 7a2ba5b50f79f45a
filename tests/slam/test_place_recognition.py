"""Keyframe place recognition: registering levelled keyframe clouds with Open3D."""

from __future__ import annotations

import math

import numpy as np

from seatcane_common.transforms import between_pose2
from sim.camera import SimCamera
from sim.config import CameraConfig
from sim.geometry import VenueScene
from sim.kinematics import CaneMount
from sim.venues import load_venue
from slam.backend_config import LoopClosureConfig
from slam.depth_cloud import camera_frame_points
from slam.place_recognition import level_cloud, register
from slam.planar import planar_pose


def _cloud(venue_name: str, user: tuple[float, float, float], seed: int
           ) -> tuple[np.ndarray, tuple[float, float, float]]:
    venue = load_venue(venue_name)
    camera = SimCamera(VenueScene(venue), CameraConfig(render_color=False),
                       np.random.default_rng(seed))
    pose = CaneMount().camera_pose(user)
    image = camera.render(pose)
    planar = planar_pose(pose)
    points = camera_frame_points(image.depth, image.intrinsics, stride=4)
    return level_cloud(points, pose, planar[2], LoopClosureConfig().voxel_m), planar


def test_two_views_of_one_place_register_to_their_true_motion() -> None:
    old, old_pose = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, new_pose = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    truth = between_pose2(old_pose, new_pose)
    # The estimate's guess is off by what a drifting odometry would have: 0.3 m and 5°.
    guess = (truth[0] + 0.3, truth[1] - 0.2, truth[2] + math.radians(5))
    match = register(old, new, guess, LoopClosureConfig())
    assert match is not None
    # Depth noise at 2–4 m and a 5 cm voxel: a few centimetres and under a degree.
    assert math.hypot(match.delta[0] - truth[0], match.delta[1] - truth[1]) < 0.05
    assert abs(match.delta[2] - truth[2]) < math.radians(1.0)


def test_two_different_places_do_not_match() -> None:
    room, _ = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    elsewhere, _ = _cloud("cafe:size=8,seed=2", (2.0, 2.0, 0.3), seed=3)
    assert register(room, elsewhere, (0.0, 0.0, 0.0), LoopClosureConfig()) is None
