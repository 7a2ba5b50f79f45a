"""People who leave: whether a person's place is in view (pure, on a depth image), and the
count of detector runs that missed them there."""

from __future__ import annotations

import numpy as np
import pytest

from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import R_BODY_OPTICAL, make_transform
from slam.landmarks.config import DepartureConfig
from slam.landmarks.departures import DepartureWatch, Evidence, evidence
from slam.landmarks.landmark_map import Landmark

K = Intrinsics(640, 480, 500.0, 500.0, 319.5, 239.5)
# A level camera 1.0 m above the floor at the origin, looking along +x.
CAMERA = make_transform(R_BODY_OPTICAL, np.array([0.0, 0.0, 1.0]))
CONFIG = DepartureConfig()


def _depth(metres: float) -> np.ndarray:
    return np.full((480, 640), metres, dtype=np.float32)


def test_a_place_in_plain_view_is_visible_whatever_stands_there() -> None:
    place = np.array([3.0, 0.0])
    # Someone there (depth ends at the place), or the chair's back and the wall behind it
    # (0.3 m further), or the room beyond: in view all the same.
    for metres in (2.9, 3.3, 6.0):
        assert evidence(place, 0.0, _depth(metres), K, CAMERA, CONFIG) is Evidence.VISIBLE


def test_a_place_hidden_behind_something_nearer_is_no_news() -> None:
    assert evidence(np.array([3.0, 0.0]), 0.0, _depth(1.5), K, CAMERA, CONFIG) \
        is Evidence.OCCLUDED


@pytest.mark.parametrize(("place", "depth"), [
    ((-3.0, 0.0), 3.0),    # behind the camera
    ((3.0, 4.0), 3.0),     # off to the side, out of the image
    ((7.0, 0.0), 7.0),     # beyond the range the depth is judged in
    ((0.3, 0.0), 0.3),     # too near
    ((3.0, 0.0), 0.0),     # no depth there (0: the sensor's "no reading")
    ((3.0, 0.0), np.nan),  # NaN depth
])
def test_out_of_view_or_without_depth_is_no_news(place: tuple[float, float],
                                                 depth: float) -> None:
    assert evidence(np.array(place), 0.0, _depth(depth), K, CAMERA, CONFIG) \
        is Evidence.OUT_OF_VIEW


def test_a_pitched_down_camera_judges_by_the_heights_it_sees() -> None:
    """A far person's head is above a down-pitched view; their trunk is in it."""
    from seatcane_common.transforms import rot_y

    pitched = make_transform(rot_y(0.45) @ R_BODY_OPTICAL, np.array([0.0, 0.0, 0.9]))
    assert evidence(np.array([4.0, 0.0]), 0.0, _depth(4.0), K, pitched, CONFIG) \
        is Evidence.VISIBLE


def test_ten_detector_runs_missing_someone_in_view_and_they_are_gone() -> None:
    watch = DepartureWatch(DepartureConfig(frames=10))
    person = Landmark(id=4, role="human")
    for k in range(9):
        assert not watch.update(0.1 * k, person, Evidence.VISIBLE, True, False)
    # Hidden, out of view, or no detector run on the frame: the count stands, no more.
    assert not watch.update(1.0, person, Evidence.OCCLUDED, True, False)
    assert not watch.update(1.1, person, Evidence.OUT_OF_VIEW, True, False)
    assert not watch.update(1.2, person, Evidence.VISIBLE, False, False)
    assert person.departed_t is None
    assert watch.update(1.3, person, Evidence.VISIBLE, True, False)
    assert person.departed_t == 1.3 and watch.departed == [(1.3, 4)]


def test_a_detection_resets_the_count() -> None:
    watch = DepartureWatch(DepartureConfig(frames=3))
    person = Landmark(id=1, role="human")
    for t in (0.0, 0.1):
        watch.update(t, person, Evidence.VISIBLE, True, False)
    watch.update(0.2, person, Evidence.VISIBLE, True, True)      # seen again: still here
    for t in (0.3, 0.4):
        assert not watch.update(t, person, Evidence.VISIBLE, True, False)
    assert watch.update(0.5, person, Evidence.VISIBLE, True, False)


def test_a_person_found_over_the_place_breaks_the_row_of_misses() -> None:
    """Someone mostly hidden, found on every other detector run without an observation
    (lounge r7 of the choice study: 3.5 m off, behind an armchair, legs in the frame):
    their misses never come ten in a row."""
    watch = DepartureWatch(DepartureConfig(frames=10))
    person = Landmark(id=5, role="human")
    for k in range(40):
        seen = Evidence.DETECTED_THERE if k % 3 == 0 else Evidence.VISIBLE
        assert not watch.update(0.1 * k, person, seen, True, False)
    assert person.departed_t is None
    # Then ten misses in a row, and they are gone.
    assert [watch.update(4.0 + 0.1 * k, person, Evidence.VISIBLE, True, False)
            for k in range(10)] == [False] * 9 + [True]


def test_the_settings_refuse_nonsense() -> None:
    with pytest.raises(ValueError):
        DepartureConfig(frames=0)
    with pytest.raises(ValueError):
        DepartureConfig(margin_m=-0.1)
