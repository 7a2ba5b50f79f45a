"""Turn codes fitted to the user's reactions: how late they respond to a code and how fast
they turn, estimated online from the heading the odometry gives, and the heading error
anticipated at the moment a code sent now takes effect.

A code that stops when the heading is right is felt a reaction delay late; at 78°/s and
0.8 s that is 60° past the mark, and the user swings back and forth beside the obstacles
(the pilot study's slowest participant timed out in 4 of 18 trials so). The heading the
session steers by is itself averaged over the cane's sweep, so it lags the body too. Both
lags are one effective delay here: the time from a code's change to the change showing in
that heading. With the delay and the turn rates known, the heading still to come from the
codes already sent is known (a Smith predictor), and the code is chosen from the error that
will be left: the code ends early enough that the turn stops on the waypoint.
"""

from __future__ import annotations

import math
from collections import deque
from statistics import median

from navigation.config import TurningConfig


class TurnAnticipator:
    """One :meth:`observe` per frame (the user's heading), one :meth:`sent` per code given;
    :meth:`anticipated_error` is the bearing error that will be left once what was sent has
    been acted on."""

    def __init__(self, config: TurningConfig | None = None) -> None:
        self.config = config or TurningConfig()
        cfg = self.config
        self.rates = {1: math.radians(cfg.prior_soft_rate_deg_s),
                      2: math.radians(cfg.prior_hard_rate_deg_s)}   # rad/s by code level
        self.delays: deque[float] = deque(maxlen=cfg.delay_samples)
        self._headings: deque[tuple[float, float]] = deque()   # (t, unwrapped yaw)
        self._sent: deque[tuple[float, int, int]] = deque()     # (t, side, level)
        # A start or a stop whose response is not yet seen: (when, side, level, from level).
        self._change: tuple[float, int, int, int] | None = None
        self._responding_since: float | None = None   # the response to it first seen
        self._last_yaw: float | None = None
        self._positions: deque[tuple[float, float, float]] = deque()   # (t, x, y)
        self.walking_speed_m_s = cfg.prior_walking_speed_m_s
        # From "turn" given while walking to the body standing: the reaction alone (the
        # heading's averaging lag is not in it).
        self.stop_delays: deque[float] = deque(maxlen=cfg.delay_samples)
        self._stop_change: float | None = None

    @property
    def stop_delay_s(self) -> float:
        """From a turn code given while walking to the body standing (s): the median of the
        last seen, else the prior."""
        return median(self.stop_delays) if self.stop_delays else self.config.prior_stop_delay_s

    @property
    def delay_s(self) -> float:
        """The effective delay (s): the median of the last responses seen, else the prior."""
        return median(self.delays) if self.delays else self.config.prior_delay_s

    def reset(self, t: float) -> None:
        """Guidance (re)starts: the user stands; what was sent before is void."""
        self._sent.clear()
        self._sent.append((t, 0, 0))
        self._change = None

    # --- what happens ---------------------------------------------------------------------
    def observe(self, t: float, yaw: float, position: tuple[float, float] | None = None
                ) -> None:
        """The user's heading at ``t`` (rad), and where they are (m), when known."""
        if position is not None:
            self._positions.append((t, float(position[0]), float(position[1])))
            while len(self._positions) > 2 and self._positions[1][0] < t - self.config.history_s:
                self._positions.popleft()
        if self._last_yaw is not None and self._headings:
            unwrapped = self._headings[-1][1] + math.remainder(yaw - self._last_yaw, 2 * math.pi)
        else:
            unwrapped = yaw
        self._last_yaw = yaw
        self._headings.append((t, unwrapped))
        horizon = t - max(self.config.history_s, 2 * self.config.rate_window_s)
        while len(self._headings) > 2 and self._headings[1][0] < horizon:
            self._headings.popleft()
        rate = self.yaw_rate()
        if rate is None:
            return
        self._learn_delay(t, rate)
        self._learn_rate(t, rate)
        self._learn_speed(t)
        self._learn_stop_delay(t)

    def speed_now(self) -> float | None:
        """The body's speed over the last ``rate_window_s`` (m/s), when positions are known."""
        if len(self._positions) < 2:
            return None
        t1, x1, y1 = self._positions[-1]
        for t0, x0, y0 in reversed(self._positions):
            if t1 - t0 >= self.config.rate_window_s:
                return math.hypot(x1 - x0, y1 - y0) / (t1 - t0)
        return None

    def lead_m(self) -> float:
        """How far the user walks before a code given now takes effect: their speed times
        the delay while they walk, nothing while they stand or turn."""
        speed = self.speed_now()
        if speed is None or speed < self.config.walking_m_s:
            return 0.0
        return self.walking_speed_m_s * self.stop_delay_s

    def _learn_stop_delay(self, t: float) -> None:
        if self._stop_change is None:
            return
        elapsed = t - self._stop_change
        speed = self.speed_now()
        if elapsed > self.config.max_delay_s:
            self._stop_change = None
        elif speed is not None and speed < self.config.walking_m_s:
            # The speed is over a window too: it falls below the mark half a window late.
            self.stop_delays.append(max(elapsed - 0.5 * self.config.rate_window_s, 0.0))
            self._stop_change = None

    def _learn_speed(self, t: float) -> None:
        """While "walk straight" has been acted on for the whole window, the walking speed."""
        speed = self.speed_now()
        acted = self._sent_at(t - self.delay_s)
        if speed is None or acted is None or acted[2] != 0 or speed < self.config.walking_m_s \
                or acted[0] > t - self.delay_s - self.config.rate_window_s:
            return
        alpha = self.config.rate_smoothing
        self.walking_speed_m_s = (1 - alpha) * self.walking_speed_m_s + alpha * speed

    def sent(self, t: float, side: int, level: int) -> None:
        """The turn code in force from ``t`` on: its side (+1 left, −1 right, 0 none) and
        level (0 walk straight, 1 soft, 2 hard), as ``haptics.codes.TurnCode`` has them."""
        if self._sent and (self._sent[-1][1], self._sent[-1][2]) == (side, level):
            return
        if self._sent:
            previous = self._sent[-1]
            # A start from standing or a stop from turning: its response times the delay.
            # Only one that can be seen: a start while the heading is not already turning
            # that way, a stop while it is still turning at speed (a turn code shorter than
            # the delay ends before the turn it asked for begins; its "stop" would be timed
            # at once, as no delay at all), and only from standing or turning in place.
            speed = self.speed_now()
            walking = speed is not None and speed >= self.config.walking_m_s
            if (previous[2] == 0) != (level == 0):
                rate = self.yaw_rate()
                if walking:
                    # Walking, the heading is the camera's averaged over the cane's sweep:
                    # too rough to time a response by (``stop_delays`` time those).
                    visible = False
                elif level:
                    visible = rate is None or rate * side < 0.5 * self.rates[level]
                else:
                    visible = rate is not None and \
                        rate * previous[1] >= 0.5 * self.rates[previous[2]]
                if visible:   # (one that is not leaves the start before it still to see)
                    self._change = (t, side if level else previous[1], level, previous[2])
                    self._responding_since = None
            if previous[2] == 0 and level and walking:
                self._stop_change = t   # walking, told to turn: when does the body stand?
        self._sent.append((t, side, level))
        horizon = t - self.config.history_s
        while len(self._sent) > 1 and self._sent[1][0] < horizon:
            self._sent.popleft()

    def yaw_rate(self) -> float | None:
        """The heading's rate over the last ``rate_window_s`` (rad/s, left positive)."""
        if len(self._headings) < 2:
            return None
        t1, yaw1 = self._headings[-1]
        for t0, yaw0 in reversed(self._headings):
            if t1 - t0 >= self.config.rate_window_s:
                return (yaw1 - yaw0) / (t1 - t0)
        return None

    def _learn_delay(self, t: float, rate: float) -> None:
        if self._change is None:
            return
        t_change, side, level, from_level = self._change
        elapsed = t - t_change
        if elapsed > self.config.max_delay_s:
            self._change = None   # no response seen (the user was blocked, or paused)
            return
        if level:
            responded = rate * side >= 0.5 * self.rates[level]
        else:
            responded = abs(rate) <= 0.5 * self.rates[from_level]
        if not responded:
            self._responding_since = None
        elif self._responding_since is None:
            self._responding_since = t
        elif t - self._responding_since >= self.config.rate_window_s:
            # Held over a whole rate window (the next, independent, one), not one window's
            # worth of a walker's veer. The rate is a difference over a window: it crosses
            # half way half a window after the heading itself does.
            self.delays.append(max(self._responding_since - t_change
                                   - 0.5 * self.config.rate_window_s, 0.0))
            self._change = None
            self._responding_since = None

    def _learn_rate(self, t: float, rate: float) -> None:
        """While the code acted on has been one turn for the whole rate window, its rate is
        measured."""
        acted = self._sent_at(t - self.delay_s)
        if acted is None:
            return
        since, side, level = acted
        if level == 0 or since > t - self.delay_s - self.config.rate_window_s \
                or rate * side <= 0:
            return
        alpha = self.config.rate_smoothing
        self.rates[level] = (1 - alpha) * self.rates[level] + alpha * abs(rate)

    def _sent_at(self, t: float) -> tuple[float, int, int] | None:
        """The code in force at ``t`` (when it was sent, its side, its level)."""
        found = None
        for entry in self._sent:
            if entry[0] > t:
                break
            found = entry
        return found

    # --- the anticipation -----------------------------------------------------------------
    def turn_to_come(self, t: float) -> float:
        """The heading change (rad, left positive) still to come from the codes sent in the
        last delay: each acted on a delay after it was sent, at its level's rate."""
        delay = self.delay_s
        start = t - delay
        total = 0.0
        entries = list(self._sent)
        for k, (when, side, level) in enumerate(entries):
            until = entries[k + 1][0] if k + 1 < len(entries) else t
            low, high = max(when, start), min(until, t)
            if high > low and level:
                total += side * self.rates[level] * (high - low)
        return total

    def anticipated_error(self, t: float, bearing_error: float) -> float:
        """The bearing error (rad) left once the codes already sent have been acted on."""
        if not self.config.enabled:
            return bearing_error
        return math.remainder(bearing_error - self.turn_to_come(t), 2 * math.pi)


class LongWayRound:
    """A turn in place taken the long way round (``clearance.roomier_turn_side``): its side,
    held from the turn's start until the error left is on that side and within
    ``release_deg`` — not at the half turn itself, where a tick of heading noise back
    across ±180° would flip the code to the short way — and dropped when the long way has
    grown past what is allowed (a new path, another error)."""

    def __init__(self, release_deg: float = 90.0) -> None:
        self.release_deg = release_deg
        self.side: int | None = None

    def reset(self) -> None:
        self.side = None

    def held(self, error: float, max_extra_deg: float) -> int | None:
        """The side still held for a bearing ``error`` (rad, left positive), or None."""
        if self.side is None:
            return None
        error = math.remainder(error, 2 * math.pi)
        on_side = error != 0.0 and (error > 0) == (self.side > 0)
        let_go = abs(math.degrees(error)) < self.release_deg if on_side else \
            math.degrees(2 * math.pi - 2 * abs(error)) > max_extra_deg
        if let_go:   # well inside the half turn, or the long way grown too long
            self.side = None
        return self.side
