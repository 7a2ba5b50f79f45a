"""Keyframe place recognition: registering levelled keyframe clouds with Open3D."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seatcane_common.transforms import between_pose2
from sim.camera import SimCamera
from sim.config import CameraConfig
from sim.kinematics import CaneMount
from sim.scene import VenueScene
from sim.venues import load_venue
from slam.grid.depth_cloud import camera_frame_points
from slam.landmarks.config import (
    CoarseRegistration,
    OdometryNoise,
    PlaceRecognitionConfig,
    SlamConfig,
)
from slam.landmarks.graph import LandmarkGraph
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.landmark_map import SlamStats
from slam.landmarks.place_recognition import PlaceRecognizer
from slam.landmarks.planar import PlanarFrame, planar_pose
from slam.landmarks.registration import (
    SearchWindow,
    correlative_search,
    level_cloud,
    likelihood_field,
    register,
)


def _cloud(venue_name: str, user: tuple[float, float, float], seed: int
           ) -> tuple[np.ndarray, tuple[float, float, float]]:
    venue = load_venue(venue_name)
    camera = SimCamera(VenueScene(venue), CameraConfig(render_color=False),
                       np.random.default_rng(seed))
    pose = CaneMount().camera_pose(user)
    image = camera.render(pose)
    planar = planar_pose(pose)
    points = camera_frame_points(image.depth, image.intrinsics, stride=4)
    return level_cloud(points, pose, planar[2], PlaceRecognitionConfig()), planar


def test_two_views_of_one_place_register_to_their_true_motion() -> None:
    old, old_pose = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, new_pose = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    truth = between_pose2(old_pose, new_pose)
    # The estimate's guess is off by what a drifting odometry would have: 0.3 m and 5°.
    guess = (truth[0] + 0.3, truth[1] - 0.2, truth[2] + math.radians(5))
    match = register(old, new, guess, PlaceRecognitionConfig())
    assert match is not None
    # Depth noise at 2–4 m and a 5 cm voxel: a few centimetres and under a degree.
    assert math.hypot(match.delta[0] - truth[0], match.delta[1] - truth[1]) < 0.05
    assert abs(match.delta[2] - truth[2]) < math.radians(1.0)


def test_the_correlative_search_finds_a_planar_motion_anywhere_in_its_window() -> None:
    """A footprint (an L of walls and two boxes, points 5 cm apart) moved by a known planar
    motion 2.4 m and 12° from the guess is found within a cell and a yaw step."""
    rng = np.random.default_rng(3)
    wall = np.linspace(0.0, 4.0, 81)
    old = np.concatenate([np.column_stack([wall, np.zeros_like(wall)]),
                          np.column_stack([np.zeros_like(wall[:61]), wall[:61]]),
                          rng.uniform((1.0, 1.0), (1.4, 1.3), (40, 2)),
                          rng.uniform((2.5, 0.4), (2.8, 0.9), (40, 2))])
    truth = (0.6, -0.3, math.radians(8.0))   # the new frame in the old one
    c, s = math.cos(truth[2]), math.sin(truth[2])
    # The new view's points: the old ones expressed in the new frame.
    new = (old - truth[:2]) @ np.array([[c, -s], [s, c]])
    guess = (truth[0] - 1.9, truth[1] + 1.5, truth[2] - math.radians(12.0))
    field = likelihood_field(old, 0.05, 0.05)
    found = correlative_search(field, new, guess, SearchWindow(3.0, math.radians(15.0)),
                               0.05, math.radians(1.0), distinct_m=0.5)
    assert found is not None
    # One 5 cm cell (and its rounding) and one 1° step.
    assert math.hypot(found.pose[0] - truth[0], found.pose[1] - truth[1]) <= 0.08
    assert abs(found.pose[2] - truth[2]) <= math.radians(1.0) + 1e-9
    assert found.score > 0.8   # nearly every point lands on the old footprint
    assert found.rival < 0.8 * found.score   # and nowhere else does as well
    # A window that does not reach the motion cannot return it.
    narrow = correlative_search(field, new, guess, SearchWindow(1.0, math.radians(15.0)),
                                0.05, math.radians(1.0), distinct_m=0.5)
    assert narrow is None or math.hypot(narrow.pose[0] - guess[0],
                                        narrow.pose[1] - guess[1]) <= 1.0 + 1e-9


def test_a_footprint_that_repeats_is_ambiguous() -> None:
    """A corridor wall with a door recess every 2 m: the view of one recess matches each of
    them, so the best match has a rival as good, 2 m along."""
    along = np.arange(0.0, 10.0, 0.05)
    wall = np.column_stack([along, np.zeros_like(along)])
    recesses = [np.column_stack([np.full(9, x), np.linspace(0.0, 0.4, 9)])
                for start in np.arange(1.0, 9.0, 2.0) for x in (start, start + 0.9)]
    old = np.concatenate([wall, *recesses])
    view = old[(old[:, 0] > 2.5) & (old[:, 0] < 5.5)] - (4.0, 0.0)   # one recess and a half
    found = correlative_search(likelihood_field(old, 0.05, 0.05), view, (4.0, 0.0, 0.0),
                               SearchWindow(3.0, math.radians(5.0)), 0.05, math.radians(1.0),
                               distinct_m=0.5)
    assert found is not None
    assert found.rival > 0.9 * found.score


def test_a_registration_searches_the_window_the_drift_allows() -> None:
    """The estimate 2.4 m and 12° off (a long loop's drift): found when the request's window
    covers it, not by the least window alone (ICP starts too far to get there)."""
    old, old_pose = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, new_pose = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    truth = between_pose2(old_pose, new_pose)
    guess = (truth[0] + 1.9, truth[1] - 1.5, truth[2] + math.radians(12))
    config = PlaceRecognitionConfig()
    match = register(old, new, guess, config, window=SearchWindow(3.0, math.radians(15)))
    assert match is not None
    assert math.hypot(match.delta[0] - truth[0], match.delta[1] - truth[1]) < 0.05
    assert abs(match.delta[2] - truth[2]) < math.radians(1.0)
    unwindowed = register(old, new, guess, config)
    assert unwindowed is None or math.hypot(unwindowed.delta[0] - truth[0],
                                            unwindowed.delta[1] - truth[1]) > 0.5


def test_fpfh_coarse_registration_remains_an_option() -> None:
    old, old_pose = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, new_pose = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    truth = between_pose2(old_pose, new_pose)
    match = register(old, new, (0.0, 0.0, 0.0),
                     PlaceRecognitionConfig(coarse=CoarseRegistration.FPFH))
    assert match is not None   # no guess needed: features, not a window
    assert math.hypot(match.delta[0] - truth[0], match.delta[1] - truth[1]) < 0.05


def test_two_different_places_do_not_match() -> None:
    room, _ = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    elsewhere, _ = _cloud("cafe:size=8,seed=2", (2.0, 2.0, 0.3), seed=3)
    assert register(room, elsewhere, (0.0, 0.0, 0.0), PlaceRecognitionConfig()) is None


def test_a_registration_is_the_same_in_every_run_and_on_any_thread_count(tmp_path: Path
                                                                          ) -> None:
    """Open3D's voxel filter returns its points in no fixed order and the order steers the
    normals and RANSAC: unsorted, one floor walk gave ATEs from 0.03 to 0.10 m run to run.
    The keyframe cloud is sorted, so the same frame is the same cloud, and a registration
    repeats — in this process (one OpenMP thread, see conftest) and in one with two."""
    venue = load_venue("room2")
    camera = SimCamera(VenueScene(venue), CameraConfig(render_color=False),
                       np.random.default_rng(1))
    pose = CaneMount().camera_pose((1.8, 1.0, math.pi / 2))
    points = camera_frame_points(camera.render(pose).depth, camera.intrinsics,
                                 stride=4)
    yaw, config = planar_pose(pose)[2], PlaceRecognitionConfig()
    shuffled = points[np.random.default_rng(0).permutation(len(points))]
    assert np.array_equal(level_cloud(points, pose, yaw, config),
                          level_cloud(shuffled, pose, yaw, config))

    old, _ = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, _ = _cloud("room2", (2.4, 1.6, math.pi / 2 + 0.6), seed=2)   # a harder pair
    guess = (0.5, -0.5, 0.5)
    # Open3D's ICP sums in parallel, so the last bits vary (1e-15): equal to 1e-9.
    matches = [register(old, new, guess, PlaceRecognitionConfig(), seed=7) for _ in range(3)]
    assert all(m is not None for m in matches)
    figures = np.array([[*m.delta, m.fitness, m.rmse_m] for m in matches if m is not None])
    assert np.allclose(figures, figures[0], rtol=0, atol=1e-9)
    np.save(tmp_path / "old.npy", old)
    np.save(tmp_path / "new.npy", new)
    script = (
        "import numpy as np\n"
        "from slam.landmarks.config import PlaceRecognitionConfig\n"
        "from slam.landmarks.registration import register\n"
        "import sys; folder = sys.argv[1]\n"
        "old, new = np.load(folder + '/old.npy'), np.load(folder + '/new.npy')\n"
        f"m = register(old, new, {guess!r}, PlaceRecognitionConfig(), seed=7)\n"
        "print(*m.delta, m.fitness, m.rmse_m)\n")
    threaded = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True,
                              text=True, env={**os.environ, "OMP_NUM_THREADS": "2"}, check=True,
                              timeout=120)
    assert np.allclose([float(v) for v in threaded.stdout.split()], figures[0], rtol=0,
                       atol=1e-9)


def _drifted_revisit(place_config: PlaceRecognitionConfig, drift_per_m: float = 1.5
                     ) -> tuple[PlaceRecognizer, SlamStats]:
    """Room 2 seen from one place, then again from beside it after a walk the odometry got
    4.5 m wrong (it says the walk went 4.5 m sideways; it came back): an odometry said to
    drift 1.5 m per metre walked, so the drift's 3σ (6.4 m) reaches the old place."""
    config = SlamConfig(odometry=OdometryNoise(translation_sigma_per_m=drift_per_m),
                        place_recognition=place_config)
    graph = LandmarkGraph(config)
    chain = KeyframeChain(config, graph)
    stats = SlamStats()
    places = PlaceRecognizer(place_config, chain, stats)
    old, _ = _cloud("room2", (1.8, 1.0, math.pi / 2), seed=1)
    new, _ = _cloud("room2", (2.05, 1.3, math.pi / 2 + 0.15), seed=2)
    for k in range(11):
        # (The heading as the views have it: the position alone drifted.)
        chain.advance(PlanarFrame(float(k), (0.45 * k, 0.0, math.pi / 2 + 0.015 * k), []))
    places.add(0, old)
    places.add(10, new)
    return places, stats


def _recognised(places: PlaceRecognizer) -> bool:
    """Ask at the newest keyframe, then take the answers (they are due some keyframes
    later)."""
    try:
        asked = places.recognise()
        return places.drain() or asked
    finally:
        places.close()


def test_an_old_place_the_drift_has_moved_metres_off_is_still_searched() -> None:
    """The estimate has the revisit 4.5 m from the old view, past the 3 m search radius;
    the drift since says it may be that far wrong: the views are registered and the match
    enters the graph (one match is enough here)."""
    near_only = PlaceRecognitionConfig(min_age_keyframes=10, min_consistent_matches=1,
                                       max_search_radius_m=3.0)
    places, stats = _drifted_revisit(near_only)
    assert not _recognised(places) and stats.place_matches == 0
    places, stats = _drifted_revisit(near_only.model_copy(update={"max_search_radius_m": 10.0}))
    assert _recognised(places) and stats.place_matches == 1

    # An odometry said to drift 2 cm per metre cannot be 4.5 m wrong: the view is not tried.
    places, stats = _drifted_revisit(near_only.model_copy(update={"max_search_radius_m": 10.0}),
                                     drift_per_m=0.02)
    assert not _recognised(places) and stats.place_matches == 0


def test_a_far_search_shorter_than_the_near_one_is_refused() -> None:
    with pytest.raises(ValueError, match="max_search_radius_m"):
        PlaceRecognitionConfig(cloud_search_radius_m=3.0, max_search_radius_m=2.0)


def test_the_walks_last_views_are_searched_as_far_as_the_drift_allows() -> None:
    """A revisit in the walk's last keyframes has had no far search of its own (they run
    every ``far_search_spacing_keyframes``): at the end (``drain``) the last
    ``final_search_keyframes`` views are searched; with none, the revisit stays unmatched."""
    config = PlaceRecognitionConfig(min_age_keyframes=10, min_consistent_matches=1,
                                    max_search_radius_m=10.0)
    for last_views, matches in ((0, 0), (1, 1)):
        places, stats = _drifted_revisit(config.model_copy(
            update={"final_search_keyframes": last_views}))
        try:
            assert places.drain() == bool(matches)   # recognise() was never asked
        finally:
            places.close()
        assert stats.place_matches == matches
        assert stats.place_registrations == matches
