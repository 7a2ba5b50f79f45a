"""The keyframe chain's drift bound: what place recognition and merging widen their searches
and gates by."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slam.landmarks.config import SlamConfig
from slam.landmarks.graph import LandmarkGraph
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.planar import PlanarFrame


def _walked_square(side_m: float = 4.0, step_m: float = 0.5) -> KeyframeChain:
    """A chain walked once round a square at 1 m/s, a keyframe every step (the keyframe
    policy's distance is 0.4 m) and at each corner's turn."""
    config = SlamConfig()
    chain = KeyframeChain(config, LandmarkGraph(config))
    x = y = yaw = t = 0.0
    chain.advance(PlanarFrame(t, (x, y, yaw), []))
    for _side in range(4):
        for _ in range(round(side_m / step_m)):
            x, y, t = x + step_m * math.cos(yaw), y + step_m * math.sin(yaw), t + 0.5
            chain.advance(PlanarFrame(t, (x, y, yaw), []))
        yaw += math.pi / 2
        t += 0.5
        chain.advance(PlanarFrame(t, (x, y, yaw), []))
    return chain


def test_the_drift_from_every_keyframe_at_once_bounds_each_ones() -> None:
    """``drift_to`` reads the lever from every keyframe's position, ``drift`` from one in
    five: never less, and the same heading variance."""
    chain = _walked_square()
    last = len(chain.times) - 1
    shift, yaw = chain.drift_to(last)
    assert len(shift) == len(yaw) == last + 1
    for since in range(0, last + 1, 7):
        one_shift, one_yaw = chain.drift(since, last)
        assert yaw[since] == pytest.approx(one_yaw, rel=1e-12)
        assert shift[since] >= one_shift - 1e-12
        # The levers differ by at most the 5 keyframes (2.5 m) between the samples.
        assert math.sqrt(shift[since]) <= math.sqrt(one_shift) + 2.5 * math.sqrt(one_yaw)
    assert shift[last] == pytest.approx(0.0) and yaw[last] == pytest.approx(0.0)
    # Farther back, more drift: the search for an old place widens with the loop walked.
    assert np.all(np.diff(shift) <= 1e-12)
