"""The user's body heading from the cane's camera: averaged over the sweep while walking,
the camera's own while standing or turning in place (the cane is held ahead then)."""

from __future__ import annotations

import math

import numpy as np

from seatcane.config import SeatcaneConfig
from seatcane.session.heading import body_yaw, walking_since
from seatcane_common.cane import body_position, hand_position

FRAME_S = 1 / 30
SWEEP_DEG, SWEEP_HZ = 15.0, 0.9   # the simulated cane's arc (anchors/CANE.md), one per step
CONFIG = SeatcaneConfig()


class _Walker:
    """The camera's floor poses logged as the session logs them, and the body read back."""

    def __init__(self) -> None:
        self.poses: list[tuple[float, tuple[float, float, float]]] = []
        self.since: float | None = None

    def log(self, t: float, body: tuple[float, float, float], sweep: float) -> None:
        """The camera's floor pose for a body so, its cane swept by ``sweep`` (rad)."""
        x, y, _ = hand_position(body, CONFIG.cane)
        self.poses.append((t, (float(x), float(y), body[2] + sweep)))
        self.since = walking_since(self.poses, self.since, t, CONFIG)

    def body(self) -> tuple[float, float, float]:
        yaw = body_yaw(self.poses, self.since, CONFIG.session)
        return (*body_position(self.poses[-1][1][:2], yaw, CONFIG.cane), yaw)


def test_a_turn_in_place_is_seen_without_the_sweeps_averaging_lag() -> None:
    """At 80°/s, a 1.2 s average lags the turn by 48°: the turn code would be stopped a
    reaction and half a second late. Standing, the heading is the camera's (within 7°: the
    0.15 s window's own lag at that rate is 6°)."""
    walker = _Walker()
    rate = math.radians(80.0)
    t, yaw = 0.0, 0.0
    for _ in range(int(1.5 / FRAME_S)):
        t += FRAME_S
        yaw += rate * FRAME_S
        walker.log(t, (1.0, 2.0, yaw), 0.0)
        pose = walker.body()
    assert abs(math.degrees(math.remainder(pose[2] - yaw, 2 * math.pi))) < 7.0
    assert math.hypot(pose[0] - 1.0, pose[1] - 2.0) < 0.05   # the body, not the camera


def test_walking_the_heading_is_averaged_over_the_sweep_not_the_turn_before() -> None:
    """Walking north after turning from east: the camera swings ±15°, the body's heading
    stays within a few degrees of north, and the turn in place before the walk does not
    drag it back towards east."""
    walker = _Walker()
    t = 0.0
    for k in range(int(1.0 / FRAME_S)):         # turn from east to north in place
        t += FRAME_S
        walker.log(t, (0.0, 0.0, math.pi / 2 * (k + 1) * FRAME_S / 1.0), 0.0)
    errors = []
    y = 0.0
    for _ in range(int(3.0 / FRAME_S)):         # then walk north at 0.6 m/s
        t += FRAME_S
        y += 0.6 * FRAME_S
        sweep = math.radians(SWEEP_DEG) * math.sin(2 * math.pi * SWEEP_HZ * t)
        walker.log(t, (0.0, y, math.pi / 2), sweep)
        errors.append(math.degrees(walker.body()[2] - math.pi / 2))
    settled = np.abs(errors[int(1.5 / FRAME_S):])   # after one full sweep
    # A 1.2 s window over a 1.11 s sweep leaves a few degrees of the swing.
    assert settled.max() < 4.0
    assert np.abs(errors).max() < SWEEP_DEG   # never the turn before, never a full swing
