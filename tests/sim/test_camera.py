"""The D455-like camera: intrinsics, analytic depth, noise, invalid pixels, labels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import R_BODY_OPTICAL, make_transform, rot_y, rot_z
from sim.camera import SimCamera
from sim.config import CameraConfig
from sim.scene import LABELS, VenueScene
from sim.venues import Venue, parse_venue


def _box_room(size: float = 10.0, objects: str = "[]") -> Venue:
    return parse_venue(
        f"walls: [[0, 0], [{size}, 0], [{size}, {size}], [0, {size}]]\n"
        f"wall_height: 3.0\nobjects: {objects}\nstart: {{pose: [1, 1, 0]}}\n")


def _pose(x: float, y: float, z: float, yaw: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    return make_transform(rot_z(yaw) @ rot_y(pitch) @ R_BODY_OPTICAL, np.array([x, y, z]))


def test_default_intrinsics_match_a_d455_at_848x480() -> None:
    camera = SimCamera(VenueScene(_box_room()), CameraConfig())
    k = camera.intrinsics
    assert (k.width, k.height) == (848, 480)
    assert k.hfov_deg == pytest.approx(87.0, abs=1e-6)
    assert k.vfov_deg == pytest.approx(58.0, abs=2.0)  # square pixels at 16:9 give 56.5°
    assert k.ppx == pytest.approx(423.5) and k.ppy == pytest.approx(239.5)


def test_project_deproject_round_trip() -> None:
    rng = np.random.default_rng(7)
    k = Intrinsics.from_fov(848, 480, 87.0)
    points = np.column_stack([rng.uniform(-2, 2, 500), rng.uniform(-1, 1, 500),
                              rng.uniform(0.4, 6, 500)])
    pixels = k.project(points)
    back = k.deproject(pixels, points[:, 2])
    np.testing.assert_allclose(back, points, atol=1e-9)  # exact algebra, float64 round-off
    # And from pixels: deproject then project gives the same pixel.
    again = k.project(k.deproject(pixels, np.full(500, 3.0)))
    np.testing.assert_allclose(again, pixels, atol=1e-9)


def _noise_free(**overrides: object) -> CameraConfig:
    settings: dict[str, object] = {"depth_noise_k": 0.0, "dropout_fraction": 0.0,
                                   "edge_invalid_probability": 0.0, "baseline_m": 0.0,
                                   "depth_unit_m": 1e-6}
    settings.update(overrides)
    return CameraConfig.model_validate(settings)


def test_depth_of_a_wall_equals_its_distance() -> None:
    # Camera 5 m from the wall x = 10, looking straight at it: every wall pixel has z = 5.
    scene = VenueScene(_box_room())
    exact = SimCamera(scene, _noise_free()).render(_pose(5.0, 5.0, 1.5))
    wall = exact.label == LABELS.index("walls")
    assert wall.mean() > 0.5
    np.testing.assert_allclose(exact.depth[wall], 5.0, atol=1e-5)  # float32 ray casting
    noisy = SimCamera(scene, CameraConfig(), np.random.default_rng(3)).render(
        _pose(5.0, 5.0, 1.5))
    values = noisy.depth[wall & (noisy.depth > 0)]
    sigma = 0.005 * 25.0  # σ = k z² = 12.5 cm at 5 m
    # Mean of ~200k samples: standard error 0.3 mm; 5 mm allows for 1 mm quantisation bias.
    assert abs(values.mean() - 5.0) < 0.005
    assert values.std() == pytest.approx(sigma, rel=0.05)


def test_depth_noise_is_two_percent_at_four_metres() -> None:
    scene = VenueScene(_box_room())
    image = SimCamera(scene, CameraConfig(), np.random.default_rng(4)).render(
        _pose(6.0, 5.0, 1.5))
    wall = (image.label == LABELS.index("walls")) & (image.depth > 0)
    relative = image.depth[wall].std() / 4.0
    assert relative == pytest.approx(0.02, rel=0.05)


def test_floor_depth_matches_the_plane() -> None:
    # Pitched down 30° at 1.0 m: each floor pixel's ray meets z = 0 at a known depth.
    scene = VenueScene(_box_room())
    camera = SimCamera(scene, _noise_free())
    pose = _pose(2.0, 5.0, 1.0, pitch=math.radians(30))
    image = camera.render(pose)
    floor = (image.label == LABELS.index("floor")) & (image.depth_true < 5.5)  # within range
    rows, cols = np.nonzero(floor)
    pick = np.random.default_rng(0).choice(rows.size, 300, replace=False)
    rays_cam = camera.intrinsics.deproject(np.column_stack([cols[pick], rows[pick]]),
                                           np.ones(300))
    rays_world = rays_cam @ pose[:3, :3].T
    expected_z = -1.0 / rays_world[:, 2]  # the ray (z-depth 1) drops this much per unit
    np.testing.assert_allclose(image.depth[rows[pick], cols[pick]], expected_z, rtol=1e-5)


def test_out_of_range_and_left_band_have_no_depth() -> None:
    scene = VenueScene(_box_room(12.0))
    camera = SimCamera(scene, CameraConfig(dropout_fraction=0.0, edge_invalid_probability=0.0),
                       np.random.default_rng(1))
    far = camera.render(_pose(3.0, 6.0, 1.5))  # the wall is 9 m away, beyond 6 m
    wall = far.label == LABELS.index("walls")
    # 7.5 m true depth is 5σ of noise above the 6 m limit: none of it may come back valid.
    assert wall.any() and not far.depth[wall & (far.depth_true > 7.5)].any()
    assert (far.depth[far.depth_true < 5.0] > 0).mean() > 0.95
    image = camera.render(_pose(8.0, 6.0, 1.5))  # 4 m from the wall
    band = 446.8 * 0.095 / 4.0  # fx·B/z ≈ 10.6 px
    wall = image.label == LABELS.index("walls")
    left = wall[:, : int(band)]
    assert left.any() and not image.depth[:, : int(band)][left].any()
    right = wall[:, int(band) + 2:]
    assert (image.depth[:, int(band) + 2:][right] > 0).mean() > 0.99
    close = SimCamera(VenueScene(_box_room(objects="[{id: b1, class: box, pose: [1.2, 5, 0], "
                                                    "size: [2, 0.4, 2]}]")),
                      CameraConfig(), np.random.default_rng(0)).render(_pose(0.8, 5.0, 1.0))
    box = close.instance == 0
    assert box.mean() > 0.5 and not close.depth[box & (close.depth_true < 0.4)].any()


def test_nan_free_outputs_and_edges_are_dropped() -> None:
    venue = _box_room(objects="[{id: c1, class: chair, pose: [4, 5, 3.14]}]")
    image = SimCamera(VenueScene(venue), CameraConfig(), np.random.default_rng(2)).render(
        _pose(1.5, 5.0, 0.85, pitch=math.radians(20)))
    assert np.isfinite(image.depth).all() and image.depth.dtype == np.float32
    assert (image.depth >= 0).all()
    chair = image.instance == 0
    assert chair.sum() > 1000
    # The chair's silhouette has depth jumps: part of its border pixels lose their depth.
    border = chair & ~np.roll(chair, 1, axis=1)
    assert (image.depth[border] == 0).mean() > 0.3
    assert (image.depth[chair] > 0).mean() > 0.8


def test_labels_and_colour() -> None:
    venue = _box_room(objects="[{id: c1, class: chair, pose: [3, 5, 3.14]}, "
                              "{id: p1, class: person, pose: [4, 4, 3.14]}]")
    image = SimCamera(VenueScene(venue), CameraConfig(render_color=True),
                      np.random.default_rng(2)).render(
        _pose(1.0, 5.0, 0.85, pitch=math.radians(15)))
    assert set(image.visible_objects()) == {"c1", "p1"}
    chair = image.instance == 0
    assert (image.label[chair] == LABELS.index("chair")).all()
    assert (image.label[image.instance == 1] == LABELS.index("person")).all()
    assert (image.instance[image.label == LABELS.index("floor")] == -1).all()
    assert image.color is not None and image.color.shape == (480, 848, 3)
    assert image.color.dtype == np.uint8 and image.color.std() > 10


def test_rendering_is_reproducible_for_a_seed() -> None:
    scene = VenueScene(_box_room())
    a = SimCamera(scene, CameraConfig(), np.random.default_rng(11)).render(_pose(5, 5, 1))
    b = SimCamera(scene, CameraConfig(), np.random.default_rng(11)).render(_pose(5, 5, 1))
    c = SimCamera(scene, CameraConfig(), np.random.default_rng(12)).render(_pose(5, 5, 1))
    assert np.array_equal(a.depth, b.depth)
    assert not np.array_equal(a.depth, c.depth)


def test_configurable_resolution() -> None:
    camera = SimCamera(VenueScene(_box_room()), CameraConfig(width=640, height=360))
    image = camera.render(_pose(5, 5, 1))
    assert image.depth.shape == (360, 640)


L_ROOM = ("walls: [[0, 0], [6, 0], [6, 3], [3, 3], [3, 6], [0, 6]]\n"  # non-convex (L-shaped)
          "objects: [{id: c1, class: chair, pose: [1.5, 4.5, -1.57]},"
          " {id: p1, class: person, pose: [4.5, 1.5, 3.14]}]\n"
          "drops: [{id: d1, polygon: [[1, 0.5], [2.5, 0.5], [2.5, 2], [1, 2]], depth: 0.2}]\n"
          "start: {pose: [0.5, 2.5, 0]}\n")


@pytest.mark.parametrize("venue_name", ["room3", "cafe", "floor", "L"])
def test_hybrid_renderer_equals_full_ray_casting(venue_name: str) -> None:
    from sim.config import RenderMode
    from sim.kinematics import ScanMotion
    from sim.venues import load_venue

    venue = parse_venue(L_ROOM) if venue_name == "L" else load_venue(venue_name)
    scene = VenueScene(venue)
    hybrid = SimCamera(scene, CameraConfig(render_color=True), np.random.default_rng(0))
    reference = SimCamera(scene, CameraConfig(renderer=RenderMode.RAYCAST, render_color=True),
                          np.random.default_rng(0))
    scan = ScanMotion(venue.start.pose)
    mismatched = total = 0
    for t in np.linspace(0.0, scan.duration, 12):
        pose = scan.camera_pose(float(t))
        a, b = hybrid.render(pose), reference.render(pose)
        mismatched += int(np.count_nonzero(a.label != b.label))
        total += a.label.size
        finite = np.isfinite(b.depth_true)
        # Same surface, float32 intersection arithmetic: agreement to 10 µm.
        same = (a.label == b.label) & finite
        np.testing.assert_allclose(a.depth_true[same], b.depth_true[same], atol=1e-5)
        assert a.color is not None and b.color is not None
        assert np.abs(a.color.astype(int) - b.color.astype(int))[same].max() <= 2
    # Rays grazing an edge may resolve to the other face in float32: a handful of pixels.
    assert mismatched <= 1e-5 * total


def test_a_drop_shows_as_floor_below_the_floor() -> None:
    venue = parse_venue(L_ROOM)
    camera = SimCamera(VenueScene(venue), _noise_free())
    image = camera.render(_pose(0.5, 1.25, 1.0, yaw=0.0, pitch=math.radians(40)))
    drop = image.label == LABELS.index("drop")
    assert drop.sum() > 1000
    rows, cols = np.nonzero(drop)
    points = camera.intrinsics.deproject(np.column_stack([cols, rows]), image.depth[drop])
    pose = _pose(0.5, 1.25, 1.0, yaw=0.0, pitch=math.radians(40))
    world = points @ pose[:3, :3].T + pose[:3, 3]
    assert np.median(world[:, 2]) < -0.1  # the pit's bottom at −0.2 m and its sides


def test_a_pose_with_nan_is_refused() -> None:
    from sim.errors import SimError

    camera = SimCamera(VenueScene(_box_room()), CameraConfig())
    pose = _pose(5, 5, 1)
    pose[0, 3] = np.nan
    with pytest.raises(SimError, match="finite 4×4"):
        camera.render(pose)
    with pytest.raises(SimError):
        camera.render(np.eye(3))
