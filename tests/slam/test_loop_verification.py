"""Place matches verified against each other (PCM-style) before they enter the graph."""

from __future__ import annotations

import math

import numpy as np

from seatcane_common.transforms import between_pose2, compose_pose2
from slam.landmarks.loop_verification import PlaceMatch, Tolerance, consistent, correction, verified
from slam.landmarks.planar import Pose2

TOLERANCE = Tolerance(0.25, math.radians(3.0))


def _scene(drift: Pose2) -> tuple[dict[int, Pose2], dict[int, Pose2]]:
    """True poses of old keyframes 0–9 and new ones 100–109 revisiting them, and estimates
    whose new part carries a drift (a rigid error of the whole revisit)."""
    truth: dict[int, Pose2] = {}
    for k in range(10):
        truth[k] = (0.4 * k, 0.0, 0.0)
        truth[100 + k] = (0.4 * k + 0.2, 0.3, 0.05)
    estimate = dict(truth)
    for k in range(100, 110):
        estimate[k] = compose_pose2(drift, truth[k])
    return truth, estimate


def _true_match(truth: dict[int, Pose2], old: int, new: int, rng: np.random.Generator
                ) -> PlaceMatch:
    delta = between_pose2(truth[old], truth[new])
    # Registration noise of a few centimetres and a tenth of a degree.
    noisy = (delta[0] + rng.normal(0, 0.02), delta[1] + rng.normal(0, 0.02),
             delta[2] + rng.normal(0, 0.002))
    return PlaceMatch(old, new, noisy, 0.8, 0.04)


def _wrong_match(truth: dict[int, Pose2], old: int, new: int, shift: Pose2) -> PlaceMatch:
    """Confidently wrong: the corridor's aliasing, the true delta moved by ``shift``."""
    return PlaceMatch(old, new, compose_pose2(between_pose2(truth[old], truth[new]), shift),
                      0.9, 0.04)


def test_a_match_that_agrees_with_the_estimate_stands_alone() -> None:
    rng = np.random.default_rng(0)
    truth, estimate = _scene((0.05, -0.03, 0.01))
    match = _true_match(truth, 3, 103, rng)
    assert verified([match], estimate.__getitem__, TOLERANCE, 2) == [match]


def test_a_large_correction_needs_a_second_keyframe_that_agrees() -> None:
    rng = np.random.default_rng(1)
    drift = (1.2, -0.8, math.radians(9))   # what a heading bias leaves after a long loop
    truth, estimate = _scene(drift)
    first = _true_match(truth, 3, 103, rng)
    assert max(abs(c) for c in correction(first, estimate.__getitem__)[:2]) > 0.5
    assert verified([first], estimate.__getitem__, TOLERANCE, 2) == []
    # Two views of one new keyframe share its cloud (and its aliasing): not yet enough.
    same_keyframe = _true_match(truth, 4, 103, rng)
    assert verified([first, same_keyframe], estimate.__getitem__, TOLERANCE, 2) == []
    second = _true_match(truth, 5, 105, rng)
    assert consistent(first, second, estimate.__getitem__, TOLERANCE)
    accepted = verified([first, same_keyframe, second], estimate.__getitem__, TOLERANCE, 2)
    assert accepted == [first, same_keyframe, second]


def test_wrong_matches_that_disagree_are_left_out() -> None:
    rng = np.random.default_rng(2)
    truth, estimate = _scene((1.0, 0.5, math.radians(-8)))
    true_matches = [_true_match(truth, k, 100 + k, rng) for k in (2, 4, 6)]
    # The corner seen as its mirror (40° off) and a door-spacing shift: confident, wrong,
    # and each wrong in its own way.
    wrong = [_wrong_match(truth, 3, 103, (0.2, 0.1, math.radians(40))),
             _wrong_match(truth, 5, 107, (2.6, 0.0, 0.0))]
    accepted = verified(true_matches + wrong, estimate.__getitem__, TOLERANCE, 2)
    assert accepted == true_matches


def test_two_rival_sets_of_equal_support_wait_for_more_evidence() -> None:
    rng = np.random.default_rng(3)
    truth, estimate = _scene((1.0, 0.5, math.radians(-8)))
    true_matches = [_true_match(truth, k, 100 + k, rng) for k in (2, 4)]
    # A systematic alias (one chair spacing along the corridor) seen from two keyframes.
    aliases = [_wrong_match(truth, k, 100 + k, (2.6, 0.0, 0.0)) for k in (3, 5)]
    assert verified(true_matches + aliases, estimate.__getitem__, TOLERANCE, 2) == []
    third = _true_match(truth, 6, 106, rng)
    assert verified([*true_matches, *aliases, third], estimate.__getitem__, TOLERANCE,
                    2) == [*true_matches, third]
