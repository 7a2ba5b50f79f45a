"""The paper's verbal overview: "{Goal object} found about {d} meters away in the {h} o'clock
direction", plus ", with obstacles in the path" when the straight line to the goal is blocked,
and "a narrow passage" where the path must pass closer to obstacles than the cane's sweep
needs (``NavConfig.comfortable_clearance_m``): a user then slows and narrows the sweep.

Rounding: the distance to the nearest whole metre, at least 1 ("about 1 meter", singular);
the direction to the nearest hour of a clock face whose 12 is the user's heading and whose 3
is to the right (30° an hour), so never "0 o'clock" (straight ahead is 12, behind is 6).
"""

from __future__ import annotations

import math


def clock_hour(bearing: float) -> int:
    """1–12 for a bearing (rad, counter-clockwise from the heading: left is positive)."""
    hours = round(-math.degrees(math.remainder(bearing, 2 * math.pi)) / 30.0) % 12
    return 12 if hours == 0 else int(hours)


def overview_sentence(goal_class: str, user: tuple[float, float, float],
                      goal: tuple[float, float], obstacles_in_path: bool,
                      narrow_passage: bool = False) -> str:
    x, y, yaw = user
    distance = math.hypot(goal[0] - x, goal[1] - y)
    metres = max(1, round(distance))
    bearing = math.atan2(goal[1] - y, goal[0] - x) - yaw
    unit = "meter" if metres == 1 else "meters"
    sentence = (f"{goal_class.capitalize()} found about {metres} {unit} away in the "
                f"{clock_hour(bearing)} o'clock direction")
    if obstacles_in_path and narrow_passage:
        sentence += ", with obstacles in the path and a narrow passage"
    elif obstacles_in_path:
        sentence += ", with obstacles in the path"
    elif narrow_passage:
        sentence += ", with a narrow passage"
    return sentence
