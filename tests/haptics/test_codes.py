"""Turn codes from the bearing error: thresholds, hysteresis, symmetry, bad input."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from haptics.codes import CodeSelector, TurnCode, intensities, select_code
from haptics.config import CodeThresholds, HapticsConfig
from haptics.errors import HapticsError


def deg(value: float) -> float:
    return math.radians(value)


@pytest.mark.parametrize(("error_deg", "code"), [
    (0.0, TurnCode.STRAIGHT), (14.9, TurnCode.STRAIGHT), (15.0, TurnCode.SOFT_LEFT),
    (44.9, TurnCode.SOFT_LEFT), (45.0, TurnCode.HARD_LEFT), (179.0, TurnCode.HARD_LEFT),
    (-14.9, TurnCode.STRAIGHT), (-15.0, TurnCode.SOFT_RIGHT), (-45.0, TurnCode.HARD_RIGHT),
    (-179.0, TurnCode.HARD_RIGHT),
    (350.0, TurnCode.STRAIGHT),      # wrapped: −10°
    (315.0, TurnCode.HARD_RIGHT),    # wrapped: −45°
])
def test_each_code_and_threshold(error_deg: float, code: TurnCode) -> None:
    assert select_code(deg(error_deg)) is code


def test_hysteresis_holds_a_code_until_the_error_falls_clearly_below() -> None:
    selector = CodeSelector()
    assert selector.update(deg(16)) is TurnCode.SOFT_LEFT
    assert selector.update(deg(12)) is TurnCode.SOFT_LEFT  # within 5° of the 15° threshold
    assert selector.update(deg(10.5)) is TurnCode.SOFT_LEFT
    assert selector.update(deg(9.9)) is TurnCode.STRAIGHT
    assert selector.update(deg(12)) is TurnCode.STRAIGHT  # rising again: needs 15°
    assert selector.update(deg(50)) is TurnCode.HARD_LEFT
    assert selector.update(deg(41)) is TurnCode.HARD_LEFT
    assert selector.update(deg(39)) is TurnCode.SOFT_LEFT
    assert selector.update(deg(-39)) is TurnCode.SOFT_RIGHT  # a change of side starts afresh
    selector.reset()
    assert selector.code is TurnCode.STRAIGHT


def test_no_flicker_when_the_error_hovers_at_a_threshold() -> None:
    selector = CodeSelector()
    codes = [selector.update(deg(15.0 + 2.0 * math.sin(k))) for k in range(200)]
    assert len(set(codes[1:])) == 1  # once soft, it stays soft while hovering ±2°
    plain = [select_code(deg(15.0 + 2.0 * math.sin(k))) for k in range(200)]
    assert len(set(plain)) == 2  # without memory it would flicker


@given(st.floats(-20.0, 20.0), st.sampled_from(list(TurnCode)))
def test_left_and_right_are_mirror_images(error: float, previous: TurnCode) -> None:
    mirror = {TurnCode.HARD_LEFT: TurnCode.HARD_RIGHT, TurnCode.SOFT_LEFT: TurnCode.SOFT_RIGHT,
              TurnCode.STRAIGHT: TurnCode.STRAIGHT, TurnCode.SOFT_RIGHT: TurnCode.SOFT_LEFT,
              TurnCode.HARD_RIGHT: TurnCode.HARD_LEFT}
    if abs(math.remainder(error, 2 * math.pi)) in (0.0, math.pi):
        return  # no side to mirror
    assert select_code(-error, mirror[previous]) is mirror[select_code(error, previous)]


@given(st.floats(0.0, math.pi - 1e-6), st.floats(0.0, math.pi - 1e-6))
def test_a_larger_error_never_gives_a_weaker_code(a: float, b: float) -> None:
    small, large = sorted((a, b))
    assert select_code(large).level >= select_code(small).level


def test_soft_is_half_of_hard_and_straight_is_off() -> None:
    config = HapticsConfig()
    assert intensities(TurnCode.HARD_LEFT, config) == (1.0, 0.0)
    assert intensities(TurnCode.SOFT_LEFT, config) == (0.5, 0.0)
    assert intensities(TurnCode.SOFT_RIGHT, config) == (0.0, 0.5)
    assert intensities(TurnCode.HARD_RIGHT, config) == (0.0, 1.0)
    assert intensities(TurnCode.STRAIGHT, config) == (0.0, 0.0)


def test_unknown_bearing_is_refused_never_straight() -> None:
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(HapticsError, match="finite"):
            select_code(bad)


def test_threshold_config_is_checked() -> None:
    with pytest.raises(ValueError, match="soft_deg"):
        CodeThresholds(soft_deg=50, hard_deg=40)
    with pytest.raises(ValueError, match="hysteresis"):
        CodeThresholds(soft_deg=10, hysteresis_deg=12)
    custom = CodeThresholds(soft_deg=10, hard_deg=30, hysteresis_deg=2)
    assert select_code(deg(11), thresholds=custom) is TurnCode.SOFT_LEFT


def test_a_turn_told_its_side_goes_that_way_round() -> None:
    """150° to the right, turned left, is 210° to go: hard left until the error left is on
    the left (then the side given and the error's agree); a bad side is refused."""
    assert select_code(deg(-150), side=1) is TurnCode.HARD_LEFT
    assert select_code(deg(-150), side=-1) is TurnCode.HARD_RIGHT
    assert select_code(deg(20), side=1) is TurnCode.SOFT_LEFT
    assert select_code(deg(-178), TurnCode.HARD_LEFT, side=1) is TurnCode.HARD_LEFT
    with pytest.raises(HapticsError, match="side"):
        select_code(deg(30), side=2)
