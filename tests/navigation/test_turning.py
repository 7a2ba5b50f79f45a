"""Turn codes fitted to the user's reactions: the delay and the turn rates learnt online, and
turns that stop on the mark without swinging back, for users across the study's ranges."""

from __future__ import annotations

import math

import numpy as np
import pytest

from haptics.codes import CodeSelector, TurnCode, anticipating_thresholds, intensities
from haptics.config import CodeThresholds
from navigation.config import TurningConfig
from navigation.turning import LongWayRound, TurnAnticipator
from sim.config import UserConfig
from sim.user import SimulatedUser
from sim.venues import parse_venue

OPEN_FLOOR = parse_venue("""
walls: [[-20, -20], [20, -20], [20, 20], [-20, 20]]
objects: []
start: {pose: [0, 0, 0]}
""")
FRAME_S = 1 / 30
# Turns asked for in turn, relative to the heading before each (degrees).
TURNS_DEG = (90, -45, 120, -90, 30, 170)


def _turns(delay_s: float, rate_deg_s: float, config: TurningConfig
           ) -> tuple[list[float], list[int], TurnAnticipator]:
    """A simulated user (no veer) turned to each of TURNS_DEG by the session's codes:
    the error left after each (degrees) and how often the code changed side in it."""
    user = SimulatedUser(OPEN_FLOOR, (0.0, 0.0, 0.0), UserConfig(
        reaction_delay_s=delay_s, turn_rate_deg_s=rate_deg_s,
        heading_noise_deg_per_sqrt_s=0.0, walking_speed_m_s=0.1), np.random.default_rng(0))
    user.start_guidance()
    turns = TurnAnticipator(config)
    selector = CodeSelector(anticipating_thresholds(CodeThresholds(), config.stop_within_deg)
                            if config.enabled else CodeThresholds())
    t = 0.0
    turns.reset(t)
    target = 0.0
    left, swings = [], []
    for turn in TURNS_DEG:
        target += math.radians(turn)
        side_changes, last_side = 0, 0
        for _ in range(int(6.0 / FRAME_S)):   # 6 s per turn: time to settle
            t += FRAME_S
            user.advance(FRAME_S)
            yaw = user.pose[2]
            turns.observe(t, yaw)
            error = math.remainder(target - yaw, 2 * math.pi)
            code = selector.update(turns.anticipated_error(t, error))
            turns.sent(t, code.side, code.level)
            if code.side and last_side and code.side != last_side:
                side_changes += 1
            last_side = code.side or last_side
            user.feel(t, *intensities(code))
        left.append(math.degrees(math.remainder(target - user.pose[2], 2 * math.pi)))
        swings.append(side_changes)
    return left, swings, turns


# The pilot study's ranges (experiments.studies.config.ParticipantRanges): reaction 0.3–1 s,
# turning 40–80°/s; its slowest participant at seed 7 (0.81 s, 78°/s) among them.
@pytest.mark.parametrize(("delay_s", "rate_deg_s"), [(0.3, 40.0), (0.81, 78.0), (1.0, 80.0)])
def test_turns_stop_on_the_mark_without_swinging_back(delay_s: float, rate_deg_s: float
                                                      ) -> None:
    left, swings, _ = _turns(delay_s, rate_deg_s, TurningConfig())
    # Within the soft code's threshold (15°: no further code is needed once walking) and no
    # swing back across the mark.
    assert max(abs(e) for e in left) < 10.0
    assert sum(swings) == 0


def test_without_anticipation_a_slow_user_swings_past_the_mark() -> None:
    """The failure it fixes: the code stops when the heading is right, 0.8 s before the user
    does (the paper's rule, ``turning.enabled: false``)."""
    _, swings, _ = _turns(1.0, 80.0, TurningConfig(enabled=False))
    assert sum(swings) >= len(TURNS_DEG)


def test_the_delay_and_the_rates_are_learnt_from_the_heading() -> None:
    _, _, turns = _turns(0.81, 78.0, TurningConfig(prior_delay_s=0.4,
                                                   prior_hard_rate_deg_s=50.0))
    # The user's own delay, read from a heading sampled at 30 Hz (a frame is 33 ms).
    assert turns.delay_s == pytest.approx(0.81, abs=0.07)
    assert math.degrees(turns.rates[2]) == pytest.approx(78.0, rel=0.1)
    assert math.degrees(turns.rates[1]) == pytest.approx(39.0, rel=0.15)


def test_the_turn_to_come_counts_only_the_codes_sent_in_the_last_delay() -> None:
    turns = TurnAnticipator(TurningConfig(prior_delay_s=1.0, prior_hard_rate_deg_s=60.0))
    turns.reset(0.0)
    turns.sent(10.0, TurnCode.HARD_LEFT.side, TurnCode.HARD_LEFT.level)
    turns.sent(10.5, TurnCode.STRAIGHT.side, TurnCode.STRAIGHT.level)
    # At 10.6 s: 0.5 s of a hard left sent within the last second, not yet acted on.
    assert math.degrees(turns.turn_to_come(10.6)) == pytest.approx(30.0)
    assert math.degrees(turns.anticipated_error(10.6, math.radians(40.0))) == \
        pytest.approx(10.0)
    # Two seconds on, all of it has been acted on.
    assert turns.turn_to_come(12.0) == 0.0
    # Off: the error as it is.
    off = TurnAnticipator(TurningConfig(enabled=False))
    off.sent(0.0, TurnCode.HARD_RIGHT.side, TurnCode.HARD_RIGHT.level)
    assert off.anticipated_error(0.5, 0.3) == 0.3


def test_a_turn_code_shorter_than_the_delay_teaches_no_delay() -> None:
    """A turn asked for and called off before the user began it: its "stop" shows no turning
    at once, which is no response at all, not a response after no delay. Only the start,
    seen a delay later, is learnt."""
    user_delay_s, rate = 0.8, math.radians(60.0)
    turns = TurnAnticipator(TurningConfig())
    turns.reset(0.0)
    t, yaw = 0.0, 0.0
    sent: list[tuple[float, int]] = [(-math.inf, 0)]

    def acted(at: float) -> int:
        return [level for when, level in sent if when <= at - user_delay_s][-1]

    for k in range(int(4.0 / FRAME_S)):
        t = (k + 1) * FRAME_S
        yaw += rate * FRAME_S * (acted(t) > 0)
        turns.observe(t, yaw)
        level = 2 if 1.0 <= t < 1.3 else 0   # a 0.3 s hard left, shorter than the delay
        if level != sent[-1][1]:
            sent.append((t, level))
        turns.sent(t, 1 if level else 0, level)
    assert len(turns.delays) == 1
    assert abs(turns.delays[0] - user_delay_s) < 0.15   # a frame and half a rate window


def test_a_long_way_round_holds_past_the_half_turn_and_lets_go_well_inside_it() -> None:
    """Told to turn left the long way (the error 150° to the right), the side holds while
    the error is to the right, past ±180° and down to 90° on the left; there it lets go.
    An error whose long way has grown past what is allowed (a new path 20° right) drops it."""
    way = LongWayRound(release_deg=90.0)
    way.side = 1
    for error_deg in (-150, -175, 179, 120, 95):
        assert way.held(math.radians(error_deg), 120.0) == 1
    assert way.held(math.radians(60), 120.0) is None
    way.side = 1
    assert way.held(math.radians(-20), 120.0) is None   # 340° the long way: not held
    way.side = -1
    way.reset()
    assert way.side is None and way.held(math.radians(-150), 120.0) is None
