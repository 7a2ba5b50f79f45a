"""The user's body heading from the camera on the cane's grip.

While the user walks, the cane sweeps side to side and the camera with it (±15° about once a
second): the body faces the camera's heading averaged over a sweep. Standing or turning in
place, the cane is held ahead and the camera's heading is the body's: averaging it over a
sweep there would show a turn half a window late (at 80°/s and 1.2 s, 48°), and turn codes
fitted to the user's reactions would stop that much too late.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from seatcane.config import SeatcaneConfig, SessionConfig
from seatcane_common.cane import body_position
from slam.landmarks.planar import Pose2


def is_walking(poses: Sequence[tuple[float, Pose2]], config: SeatcaneConfig) -> bool:
    """Whether the body has moved at a walking pace over ``session.walking_window_s``. The
    body is put behind the grip at each moment's camera heading: a turn in place swings the
    camera round the body, not the body."""
    session = config.session
    if not poses:
        return False
    t_now, now = poses[-1]
    for t, pose in reversed(poses):
        if t_now - t >= session.walking_window_s:
            a = body_position(pose[:2], pose[2], config.cane)
            b = body_position(now[:2], now[2], config.cane)
            return math.hypot(b[0] - a[0], b[1] - a[1]) >= session.walking_m_s * (t_now - t)
    return False


def walking_since(poses: Sequence[tuple[float, Pose2]], since: float | None, t: float,
                  config: SeatcaneConfig) -> float | None:
    """Since when the body walks, given since when it did before this pose (None: it
    stands or turns in place)."""
    if not is_walking(poses, config):
        return None
    # Seen at a walking pace over the window: the walk began about half of it ago.
    return since if since is not None else t - 0.5 * config.session.walking_window_s


def body_yaw(poses: Sequence[tuple[float, Pose2]], walking_from: float | None,
             session: SessionConfig) -> float:
    """The body's heading (rad): the camera's mean heading over ``heading_window_s`` while
    walking (from ``walking_from``, so never back into the turn in place before the walk,
    which would drag it towards where that turn began), over
    ``standing_heading_window_s`` otherwise."""
    t_now = poses[-1][0]
    since = t_now - session.standing_heading_window_s if walking_from is None \
        else max(t_now - session.heading_window_s, walking_from)
    yaws: list[float] = []
    for t, pose in reversed(poses):
        if t < since and yaws:
            break
        yaws.append(pose[2])
    array = np.array(yaws)
    return math.atan2(float(np.sin(array).mean()), float(np.cos(array).mean()))
