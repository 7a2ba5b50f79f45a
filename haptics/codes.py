"""The paper's five turn codes, chosen from the bearing error with hysteresis.

The bearing error is the angle from the user's heading to the next waypoint, counter-clockwise
positive (DESIGN.md): positive means "the waypoint is to your left", so the left motor
vibrates and the user turns left in place. No vibration means "walk straight".
"""

from __future__ import annotations

import math
from enum import Enum

from haptics.config import CodeThresholds, HapticsConfig
from haptics.errors import HapticsError


class TurnCode(Enum):
    """What the motors tell the user."""

    HARD_LEFT = "hard_left"
    SOFT_LEFT = "soft_left"
    STRAIGHT = "straight"
    SOFT_RIGHT = "soft_right"
    HARD_RIGHT = "hard_right"

    @property
    def level(self) -> int:
        """0 straight, 1 soft, 2 hard."""
        return _LEVEL[self]

    @property
    def side(self) -> int:
        """+1 left, −1 right, 0 straight."""
        return _SIDE[self]


_LEVEL = {TurnCode.HARD_LEFT: 2, TurnCode.SOFT_LEFT: 1, TurnCode.STRAIGHT: 0,
          TurnCode.SOFT_RIGHT: 1, TurnCode.HARD_RIGHT: 2}
_SIDE = {TurnCode.HARD_LEFT: 1, TurnCode.SOFT_LEFT: 1, TurnCode.STRAIGHT: 0,
         TurnCode.SOFT_RIGHT: -1, TurnCode.HARD_RIGHT: -1}
# Radians → degrees round-off (1e−14°) must not move an error across a threshold.
_ROUNDING_DEG = 1e-9
_BY_SIDE_LEVEL = {(code.side, code.level): code for code in TurnCode}


def select_code(bearing_error: float, previous: TurnCode = TurnCode.STRAIGHT,
                thresholds: CodeThresholds | None = None, side: int | None = None
                ) -> TurnCode:
    """The code for a bearing error (rad), given the code in force before.

    Without hysteresis the code rises to soft at ``soft_deg`` and to hard at ``hard_deg``.
    Once in force, a code on the same side holds until the error falls ``hysteresis_deg``
    below the threshold that raised it; a change of side never inherits the other side's
    level. With ``side`` (+1 left, −1 right), the turn goes that way round whatever the
    error's sign: an error of 150° to the right, turned left, is 210° to go. A non-finite
    error is refused: "no vibration" means "walk", so an unknown bearing must never be
    turned into it.
    """
    if not math.isfinite(bearing_error):
        raise HapticsError(f"bearing error must be finite, got {bearing_error}")
    limits = thresholds or CodeThresholds()
    wrapped = math.remainder(bearing_error, 2.0 * math.pi)
    # A hair over, so an error of exactly 15° (given in radians) counts as 15°.
    magnitude = math.degrees(abs(wrapped)) + _ROUNDING_DEG
    if side is not None and side not in (-1, 1):
        raise HapticsError(f"a turn's side is +1 (left) or -1 (right), got {side}")
    if side is not None and wrapped != 0.0 and (wrapped > 0) != (side > 0):
        magnitude = 360.0 - magnitude   # the long way round
    else:
        side = 1 if wrapped > 0 else -1
    level = 2 if magnitude >= limits.hard_deg else 1 if magnitude >= limits.soft_deg else 0
    if previous.side == side:
        if previous.level == 2 and magnitude >= limits.hard_deg - limits.hysteresis_deg:
            level = 2
        elif previous.level >= 1 and magnitude >= limits.soft_deg - limits.hysteresis_deg:
            level = max(level, 1)
    if level == 0:
        return TurnCode.STRAIGHT
    return _BY_SIDE_LEVEL[(side, level)]


def anticipating_thresholds(thresholds: CodeThresholds, stop_within_deg: float
                            ) -> CodeThresholds:
    """The thresholds for codes chosen from an anticipated error (the error left once what
    was sent is acted on, ``navigation.turning``): a turn code holds until that error is
    within ``stop_within_deg`` — the hysteresis reaches down to it — not the 10° the plain
    hysteresis leaves, which an anticipated error need not keep in reserve."""
    hysteresis = min(max(thresholds.hysteresis_deg, thresholds.soft_deg - stop_within_deg),
                     0.99 * thresholds.soft_deg)
    return thresholds.model_copy(update={"hysteresis_deg": hysteresis})


class CodeSelector:
    """:func:`select_code` with its memory: one ``update`` per guidance step."""

    def __init__(self, thresholds: CodeThresholds | None = None) -> None:
        self.thresholds = thresholds or CodeThresholds()
        self.code = TurnCode.STRAIGHT

    def update(self, bearing_error: float, side: int | None = None) -> TurnCode:
        """``side``: turn that way round (``select_code``)."""
        self.code = select_code(bearing_error, self.code, self.thresholds, side)
        return self.code

    def reset(self) -> None:
        self.code = TurnCode.STRAIGHT


def intensities(code: TurnCode, config: HapticsConfig | None = None) -> tuple[float, float]:
    """(left, right) motor intensities in [0, 1] for a code: soft is half of hard."""
    config = config or HapticsConfig()
    value = config.hard_intensity if code.level == 2 else config.soft_intensity
    if code.side > 0:
        return (value, 0.0)
    if code.side < 0:
        return (0.0, value)
    return (0.0, 0.0)
