"""Semantics: the OpenCV backend on real photos, the dominant depth mode,
drop reasons and roles."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from seatcane_common.pinhole import Intrinsics
from semantics.config import RoleConfig
from semantics.detector import Detection, DetectorUnavailableError
from semantics.opencv_backend import OpenCvYoloxDetector
from semantics.projection import (
    DropReason,
    Observation,
    ProjectionConfig,
    depth_mode,
    project,
    project_all,
)
from semantics.roles import ClassRole, role_of
from tests.conftest import shared_data


@pytest.fixture(scope="module")
def yolox() -> OpenCvYoloxDetector:
    return OpenCvYoloxDetector(shared_data("detector/yolox_nano.onnx"),
                               shared_data("detector/coco80.names"))


def _found(detections: list[Detection], cls: str, min_score: float = 0.25) -> int:
    return sum(1 for d in detections if d.cls == cls and d.score >= min_score)


def test_real_photos_people_and_chairs_are_found(yolox: OpenCvYoloxDetector) -> None:
    office = yolox.detect(cv2.imread(str(shared_data("detector/images/tum_office_chairs.png"))))
    assert _found(office, "chair", 0.5) == 2  # the two office chairs, 0.87 each
    assert _found(office, "dining table") >= 1
    person = yolox.detect(cv2.imread(str(shared_data("detector/images/darknet_person.jpg"))))
    assert _found(person, "person", 0.5) == 1 and _found(person, "dog", 0.5) == 1
    living = yolox.detect(cv2.imread(str(
        shared_data("detector/images/voc2007_000181_livingroom.jpg"))))
    assert _found(living, "person", 0.5) >= 3 and _found(living, "chair", 0.5) >= 1
    couch = yolox.detect(cv2.imread(str(
        shared_data("detector/images/coco_000000039769_couch_cats.png"))))
    assert _found(couch, "cat", 0.5) == 2
    assert _found(couch, "couch", 0.3) == 1  # with a "bed" beside it: the known weak spot
    x1, _y1, _x2, y2 = next(d.box for d in person if d.cls == "person")
    assert (185 < x1 < 195) and (365 < y2 < 375)  # decoded back to the photo's pixels


def test_missing_model_is_a_clear_error(tmp_path: object) -> None:
    with pytest.raises(DetectorUnavailableError, match=r"yolox_nano\.onnx"):
        OpenCvYoloxDetector("/nonexistent/model.onnx", ["person"])


def test_the_mode_ignores_background_bleed_where_the_median_does_not() -> None:
    rng = np.random.default_rng(0)
    chair = rng.normal(2.0, 0.01, 550)       # the chair's surface at 2 m
    wall = rng.normal(3.5, 0.02, 450)        # the mask bled onto the wall behind
    depths = np.concatenate([chair, wall])
    mode, members = depth_mode(depths, 0.06)
    assert members[:550].all() and not members[550:].any()  # the surface, whole and alone
    surface = float(np.median(depths[members]))
    median = float(np.median(depths))
    # 1 cm noise: the surface's own median is within 2 mm; the plain median is pulled 5σ of
    # its standard error towards the wall, the mean by 0.7 m.
    assert abs(surface - 2.0) < 0.002
    assert abs(median - 2.0) > 2 * abs(surface - 2.0) and np.mean(depths) > 2.6
    assert abs(mode - 2.0) < 0.06  # the histogram's peak, within a bin


def _flat_scene(depth_value: float, size: int = 60) -> tuple[np.ndarray, Intrinsics]:
    intrinsics = Intrinsics.from_fov(160, 120, 87.0)
    depth = np.zeros((120, 160), dtype=np.float32)
    depth[30:30 + size // 2, 50:50 + size] = depth_value
    return depth, intrinsics


def test_drop_reasons() -> None:
    depth, k = _flat_scene(2.0)
    box = (50.0, 30.0, 110.0, 60.0)
    assert isinstance(project(Detection("chair", 0.9, box), depth, k), Observation)
    assert project(Detection("chair", 0.9, (50.0, 30.0, 55.0, 33.0)), depth, k) is \
        DropReason.TOO_SMALL
    assert project(Detection("chair", 0.9, box), np.zeros_like(depth), k) is \
        DropReason.TOO_FEW_DEPTH
    nan = depth.copy()
    nan[nan > 0] = np.nan
    assert project(Detection("chair", 0.9, box), nan, k) is DropReason.TOO_FEW_DEPTH
    far, _ = _flat_scene(7.0)
    assert project(Detection("chair", 0.9, box), far, k) is DropReason.TOO_FAR
    ignored = project(Detection("sky", 0.9, box), depth, k, config=None)
    assert isinstance(ignored, Observation) and ignored.role is ClassRole.OBSTACLE


def test_infinite_depth_is_invalid_depth() -> None:
    depth, k = _flat_scene(2.0)
    depth[depth > 0] = np.inf
    assert project(Detection("chair", 0.9, (50.0, 30.0, 110.0, 60.0)), depth, k) is \
        DropReason.TOO_FEW_DEPTH


@pytest.mark.parametrize("box", [(0.0, 40.0, 40.0, 70.0), (120.0, 40.0, 160.0, 70.0),
                                 (60.0, 0.0, 100.0, 30.0), (60.0, 90.0, 100.0, 120.0)],
                         ids=["left", "right", "top", "bottom"])
def test_a_mask_cut_by_any_border_is_truncated(box: tuple[float, float, float, float]) -> None:
    k = Intrinsics.from_fov(160, 120, 87.0)
    depth = np.full((120, 160), 2.0, dtype=np.float32)
    strict = ProjectionConfig(keep_cut_at_top=False)
    assert project(Detection("chair", 0.9, box), depth, k, config=strict) is \
        DropReason.TRUNCATED
    # By default only the top may be cut (the camera looks down: a person's head is out of
    # view beyond 2 m, their floor position is not).
    kept = project(Detection("chair", 0.9, box), depth, k)
    assert isinstance(kept, Observation) if box[1] == 0.0 else kept is DropReason.TRUNCATED
    inside = (box[0] + 5, box[1] + 5, box[2] - 5, box[3] - 5)
    assert isinstance(project(Detection("chair", 0.9, inside), depth, k), Observation)


def test_sampling_a_large_mask_places_it_like_every_pixel() -> None:
    # A 300×200-pixel object at 2 m: a lattice of every 6th pixel keeps 1,700 of its 60,000
    # pixels. Its extents (5 % / 95 % percentiles) are then quantised by a lattice step, about
    # 3 cm at that range, and the centre, placed one footprint radius behind the surface, moves
    # with them by up to half a step: 1.5 cm.
    k = Intrinsics.from_fov(848, 480, 87.0)
    rng = np.random.default_rng(3)
    depth = np.zeros((480, 848), dtype=np.float32)
    depth[100:300, 250:550] = 2.0 + rng.normal(0.0, 0.02, (200, 300)).astype(np.float32)
    detection = Detection("chair", 0.9, (250.0, 100.0, 550.0, 300.0))
    sampled = project(detection, depth, k)
    every = project(detection, depth, k, config=ProjectionConfig(max_sample_pixels=100_000))
    assert isinstance(sampled, Observation) and isinstance(every, Observation)
    assert np.linalg.norm(sampled.position - every.position) < 0.015
    assert sampled.footprint_radius_m == pytest.approx(every.footprint_radius_m, abs=0.015)


def test_roles_keep_unknown_classes_as_obstacles() -> None:
    assert role_of("chair") is ClassRole.SEAT and role_of("person") is ClassRole.HUMAN
    assert role_of("backpack") is ClassRole.OCCUPIED
    assert role_of("dining table") is ClassRole.SUCCESS
    assert role_of("bed") is ClassRole.OBSTACLE  # unknown to the taxonomy: kept, not dropped
    assert role_of("bed", RoleConfig(seats=("chair", "couch", "bench", "bed"))) is \
        ClassRole.SEAT
    assert role_of("kite", RoleConfig(ignored=("kite",))) is None


def _strip_beside_a_stranger() -> tuple[np.ndarray, Intrinsics, Detection, Detection]:
    """A chair 3 m out of which only a 0.06 m strip shows, a seated stranger (at its depth:
    in front of its back rest) hiding the rest of it on the strip's left, nothing within the
    camera's range on its right (depth 0)."""
    k = Intrinsics.from_fov(848, 480, 87.0)
    depth = np.zeros((480, 848), dtype=np.float32)
    depth[150:330, 330:400] = 2.9                  # the stranger
    depth[180:320, 400:412] = 3.0                  # what shows of the chair
    person_mask = np.zeros(depth.shape, dtype=bool)
    person_mask[150:330, 330:400] = True
    chair_mask = np.zeros(depth.shape, dtype=bool)
    chair_mask[180:320, 400:412] = True
    return (depth, k, Detection("chair", 0.9, (400.0, 180.0, 412.0, 320.0), chair_mask),
            Detection("person", 0.9, (330.0, 150.0, 400.0, 330.0), person_mask))


def test_a_chair_beside_the_stranger_on_it_is_centred_from_its_seen_end() -> None:
    # The stranger is 0.1 m nearer than the chair: not 'nearer' by the depth test (three
    # bins, 0.4 m at 3 m), but their instance mask borders the strip's left end, and no
    # depth at all lies past its right (the wall is beyond the 6 m range): the chair's
    # whole half width (0.25 m) lies left of its right end, not around the strip's middle.
    depth, k, chair, person = _strip_beside_a_stranger()
    config = ProjectionConfig()
    alone = project_all([chair], depth, k, config=config)
    together = project_all([chair, person], depth, k, config=config)
    assert len(alone) == 1 and len(together) == 2
    right_end = (412 - k.ppx) / k.fx * 3.0
    whole = config.whole_half_width_m["chair"]
    strip_middle = (406 - k.ppx) / k.fx * 3.0
    # Within 2 cm: the lattice's quantisation of the strip's ends at 3 m.
    assert alone[0].position[0] == pytest.approx(strip_middle, abs=0.02)
    assert together[0].position[0] == pytest.approx(right_end - whole, abs=0.02)
    # What is not seen of it widens its uncertainty across the line of sight either way.
    assert together[0].covariance[0, 0] >= (whole - 0.05) ** 2


def test_a_stranger_whose_mask_stops_short_of_the_chair_still_hides_its_end() -> None:
    # Two masks that touch in the image lie apart by what each lost at its edge (a
    # segmenter's boundary is a few pixels off): the stranger's mask ends 4 px short of the
    # strip, their body's depth running on to it. Looked for 3 px past the end, nothing hides
    # it and the chair is centred on what shows; at the default 5 px, from its seen end.
    depth, k, chair, person = _strip_beside_a_stranger()
    assert person.mask is not None
    person.mask[:, 396:400] = False
    short = Detection("person", 0.9, (330.0, 150.0, 396.0, 330.0), person.mask)
    right_end = (412 - k.ppx) / k.fx * 3.0
    strip_middle = (406 - k.ppx) / k.fx * 3.0
    config = ProjectionConfig()
    near = project_all([chair, short], depth, k, config=config)
    narrow = project_all([chair, short], depth, k,
                         config=ProjectionConfig(occluder_gap_px=3))
    # Within 2 cm: the lattice's quantisation of the strip's ends at 3 m (as above).
    assert near[0].position[0] == pytest.approx(
        right_end - config.whole_half_width_m["chair"], abs=0.02)
    assert narrow[0].position[0] == pytest.approx(strip_middle, abs=0.02)


def test_a_back_post_seen_edge_on_is_not_taken_for_a_back_rest() -> None:
    # A chair in profile shows its back post above its seat: a few centimetres on the
    # floor plan, a little longer one way than the other (a "slab" by the spreads' ratio)
    # but not a back rest's width, so it says nothing of where the seat's middle lies (a
    # café's chair was put 0.2 m off so). A back rest seen from behind, 0.4 m wide, places it.
    from semantics.projection import _back_rest_centre

    rng = np.random.default_rng(5)
    seat = (rng.uniform(-0.2, 0.2, 300), rng.uniform(2.0, 2.4, 300), rng.uniform(0.1, 0.5, 300))
    post = (rng.uniform(0.19, 0.21, 80), rng.uniform(2.0, 2.08, 80), rng.uniform(0.65, 0.9, 80))
    rest = (rng.uniform(-0.2, 0.2, 80), rng.uniform(2.0, 2.03, 80), rng.uniform(0.65, 0.9, 80))
    for top, placed in ((post, False), (rest, True)):
        across, along, heights = (np.concatenate([s, t]).astype(np.float32)
                                  for s, t in zip(seat, top, strict=True))
        centre = _back_rest_centre(along, across, along, heights, 0.2, 0.01,
                                   min_width=ProjectionConfig().min_back_rest_width_m)
        assert (centre is not None) is placed
        if centre is not None:   # the seat is beyond the back rest: 0.2 m past its middle
            assert centre[0] == pytest.approx(0.0, abs=0.03)
            assert centre[1] == pytest.approx(2.215, abs=0.03)


def test_a_back_rest_turned_away_hides_the_seat_behind_it() -> None:
    # A chair at a desk seen from behind and 50° off: its legs stand under the back rest's
    # line on the floor plan and the seat is hidden behind it. The seat is looked for there,
    # 0.2 m past the back rest's middle along its normal, up to the configured turn (72°);
    # at 37° (the old limit) it was not, and a classroom's chairs were put 0.15 m near.
    from semantics.projection import _back_rest_centre

    rng = np.random.default_rng(11)
    turn = math.radians(50.0)
    normal = np.array([math.sin(turn), math.cos(turn)])     # (across, along)
    direction = np.array([math.cos(turn), -math.sin(turn)])
    def slab(count: int, behind: float) -> NDArray[np.float64]:
        return (np.array([0.0, 2.0])[:, None] + np.outer(direction, rng.uniform(-0.2, 0.2, count))
                + np.outer(normal, behind + rng.uniform(-0.025, 0.025, count)))
    rest, legs = slab(150, 0.0), slab(150, 0.03)
    across = np.concatenate([rest[0], legs[0]]).astype(np.float32)
    along = np.concatenate([rest[1], legs[1]]).astype(np.float32)
    heights = np.concatenate([rng.uniform(0.65, 0.9, 150), rng.uniform(0.05, 0.45, 150)])
    placed = _back_rest_centre(along, across, along, heights, 0.2, 0.01, min_width=0.2,
                               min_facing=math.cos(math.radians(
                                   ProjectionConfig().max_back_rest_turn_deg)))
    assert placed is not None   # 2 cm: the slab's ends and middle are a uniform sample's
    assert placed[0] == pytest.approx(0.2 * normal[0], abs=0.02)
    assert placed[1] == pytest.approx(2.0 + 0.2 * normal[1], abs=0.02)
    assert _back_rest_centre(along, across, along, heights, 0.2, 0.01, min_width=0.2,
                             min_facing=math.cos(math.radians(36.87))) is None
    # With a depth noise of 5 cm, far more than the slab's own spread across it, what is
    # left of that spread once the noise is taken out is negative: its turn cannot be read.
    assert _back_rest_centre(along, across, along, heights, 0.2, 0.05, min_width=0.2,
                             min_facing=0.3) is None


def test_a_back_rest_half_hidden_and_facing_the_camera_still_places_the_chair_in_depth() -> None:
    # A café's chair seen from behind at 3.5 m with a neighbour's hiding half of it: 0.15 m
    # of its back rest shows, too short for the spreads' ratio or a back rest's width, but
    # 2.5 cm thin along the line of sight. The seat lies behind it: the centre 0.2 m past
    # it along the line of sight, across left to what hides it (None). The chair went
    # 0.15-0.22 m near in 10 of its 14 frames without it; a 12 cm deep blob places nothing.
    from semantics.projection import _back_rest_centre

    rng = np.random.default_rng(13)
    rest = (rng.uniform(0.0, 0.15, 200), rng.uniform(3.5, 3.525, 200), rng.uniform(0.6, 0.9, 200))
    legs = (rng.uniform(0.0, 0.15, 150), rng.uniform(3.52, 3.55, 150), rng.uniform(0.05, 0.45, 150))
    config = ProjectionConfig()

    def placed(rest: tuple[NDArray[np.float64], ...]) -> tuple[float | None, float] | None:
        across, along, heights = (np.concatenate([r, g]).astype(np.float32)
                                  for r, g in zip(rest, legs, strict=True))
        return _back_rest_centre(along, across, along, heights, 0.2, 0.01,
                                 config.min_back_rest_width_m, 0.3,
                                 config.face_on_back_rest_thickness_m,
                                 config.min_face_on_back_rest_width_m)

    centre = placed(rest)
    assert centre is not None and centre[0] is None
    assert centre[1] == pytest.approx(3.5125 + 0.2, abs=0.01)   # the percentiles' sampling
    deep = (rest[0], rng.uniform(3.4, 3.52, 200), rest[2])
    assert placed(deep) is None
