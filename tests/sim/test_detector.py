"""The simulated detector's failure rates match its knobs; masks erode, bleed, occlude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seatcane_common.transforms import R_BODY_OPTICAL, make_transform, rot_y, rot_z
from sim.camera import CameraImage, SimCamera
from sim.config import CameraConfig, DetectorConfig
from sim.detector import SimulatedDetector
from sim.scene import VenueScene
from sim.venues import Venue, parse_venue

FRAMES = 600


def _venue(objects: str) -> Venue:
    return parse_venue("walls: [[0, 0], [8, 0], [8, 8], [0, 8]]\n"
                       f"objects: [{objects}]\nstart: {{pose: [1, 4, 0]}}\n")


def _view(venue: Venue, x: float = 1.0, y: float = 4.0, pitch_deg: float = 15.0
          ) -> CameraImage:
    pose = make_transform(rot_z(0.0) @ rot_y(math.radians(pitch_deg)) @ R_BODY_OPTICAL,
                          np.array([x, y, 0.85]))
    return SimCamera(VenueScene(venue), CameraConfig(), np.random.default_rng(0)).render(pose)


THREE_CHAIRS = ("{id: a, class: chair, pose: [3.5, 3.0, 3.14]},"
                "{id: b, class: chair, pose: [3.5, 4.0, 3.14]},"
                "{id: c, class: chair, pose: [3.5, 5.0, 3.14]}")


def _binomial_tolerance(p: float, n: int) -> float:
    return 4.0 * math.sqrt(p * (1 - p) / n) + 1e-9  # 4σ: a false alarm once in ~16k runs


def test_miss_false_positive_and_confusion_rates_match_the_knobs() -> None:
    image = _view(_venue(THREE_CHAIRS))
    config = DetectorConfig(miss_rate=0.2, false_positive_rate=0.5,
                            confusion={"chair": {"couch": 0.15}}, occlusion_visible_fraction=0.0)
    detector = SimulatedDetector(_venue(THREE_CHAIRS), config, np.random.default_rng(42))
    hits = confused = fps = 0
    for _ in range(FRAMES):
        for detection in detector.detect(image):
            if detection.true_object_id is None:
                fps += 1
            else:
                hits += 1
                confused += detection.cls == "couch"
    candidates = 3 * FRAMES
    assert detector.stats.candidates == candidates
    assert 1 - hits / candidates == pytest.approx(0.2, abs=_binomial_tolerance(0.2, candidates))
    assert confused / hits == pytest.approx(0.15, abs=_binomial_tolerance(0.15, hits))
    # Poisson(0.5) per frame: the mean of 600 frames has σ = √(0.5/600) ≈ 0.029.
    assert fps / FRAMES == pytest.approx(0.5, abs=4 * math.sqrt(0.5 / FRAMES))


def test_perfect_detector_finds_every_visible_object_with_its_mask() -> None:
    venue = _venue(THREE_CHAIRS)
    image = _view(venue)
    config = DetectorConfig(miss_rate=0.0, false_positive_rate=0.0, confusion={},
                            mask_erosion_px=0, mask_bleed_px=0, occlusion_visible_fraction=0.0)
    detections = SimulatedDetector(venue, config, np.random.default_rng(0)).detect(image)
    assert sorted(d.true_object_id or "" for d in detections) == ["a", "b", "c"]
    for detection in detections:
        index = [o.id for o in venue.objects].index(detection.true_object_id or "")
        assert np.array_equal(detection.mask, image.instance == index)
        x1, y1, x2, y2 = detection.box
        rows, cols = np.nonzero(detection.mask)
        assert (x1, y1, x2, y2) == (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
        assert 0.0 < detection.score < 1.0


def test_masks_erode_and_bleed_only_onto_the_background() -> None:
    venue = _venue("{id: a, class: chair, pose: [3.0, 4.0, 3.14]}")
    image = _view(venue)
    truth = image.instance == 0
    eroding = DetectorConfig(miss_rate=0, false_positive_rate=0, confusion={}, mask_erosion_px=3,
                             mask_bleed_px=0, occlusion_visible_fraction=0.0)
    areas = [SimulatedDetector(venue, eroding, np.random.default_rng(s)).detect(image)[0]
             .mask.sum() for s in range(20)]
    assert min(areas) < truth.sum() and max(areas) <= truth.sum()
    bleeding = DetectorConfig(miss_rate=0, false_positive_rate=0, confusion={},
                              mask_erosion_px=0, mask_bleed_px=4, bleed_probability=1.0,
                              occlusion_visible_fraction=0.0)
    mask = SimulatedDetector(venue, bleeding, np.random.default_rng(1)).detect(image)[0].mask
    extra = mask & ~truth
    assert extra.sum() > 50
    own_depth = float(np.median(image.depth_true[truth]))
    assert (image.depth_true[extra] > own_depth).all()  # spilled onto what is behind


def test_occluded_objects_are_missed_more_often() -> None:
    # Chair b stands right behind a box that hides most of it.
    venue = _venue("{id: box, class: box, pose: [2.4, 4.0, 0], size: [0.7, 0.3, 0.7]},"
                   "{id: b, class: chair, pose: [3.2, 4.0, 3.14]},"
                   "{id: c, class: chair, pose: [3.2, 5.3, 3.14]}")
    image = _view(venue, pitch_deg=5.0)
    config = DetectorConfig(miss_rate=0.0, false_positive_rate=0.0, confusion={},
                            occlusion_visible_fraction=0.6, min_pixels=20)
    detector = SimulatedDetector(venue, config, np.random.default_rng(9))
    found = {"b": 0, "c": 0}
    fractions: dict[str, float] = {}
    for _ in range(200):
        for detection in detector.detect(image):
            if detection.true_object_id in found:
                found[detection.true_object_id] += 1
                fractions[detection.true_object_id] = detection.visible_fraction
    assert found["c"] == 200 and fractions["c"] > 0.9
    assert found["b"] < 150 and fractions["b"] < 0.6
    assert detector.stats.missed_occluded == 200 - found["b"]


def test_non_detectable_classes_are_never_reported() -> None:
    venue = _venue("{id: box, class: box, pose: [3.0, 4.0, 0]}")
    detector = SimulatedDetector(venue, DetectorConfig(false_positive_rate=0.0),
                                 np.random.default_rng(0))
    assert detector.detect(_view(venue)) == []


def test_seeded_detector_is_reproducible() -> None:
    venue = _venue(THREE_CHAIRS)
    image = _view(venue)
    runs = []
    for _ in range(2):
        detector = SimulatedDetector(venue, DetectorConfig(false_positive_rate=1.0),
                                     np.random.default_rng(5))
        runs.append([(d.cls, d.score, d.box) for _ in range(20) for d in detector.detect(image)])
    assert runs[0] == runs[1]
