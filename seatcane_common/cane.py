"""Where the camera sits on the cane, relative to the person holding it.

The simulator renders from it and the session uses it the other way round (the user's body
from the camera's pose), so one model holds it for both: the camera near the grip, in front
of and beside the body at hand height, pitched down towards the floor, and the cane's reach
from the hand to its tip.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from seatcane_common.config_base import FrozenModel


class CaneGeometry(FrozenModel):
    """The camera's mount in the user's floor frame (x forward, y left, z up)."""

    # The camera near the grip: hand height of an adult holding a long cane in front.
    mount_forward_m: float = 0.30
    mount_left_m: float = -0.12     # held in the right hand
    mount_height_m: float = Field(0.85, gt=0.2, lt=2.0)
    pitch_deg: float = Field(25.0, ge=-10, le=80)  # camera pitched down towards the floor
    roll_deg: float = 0.0
    # Horizontal distance from the hand to the cane's tip on the floor.
    tip_reach_m: float = Field(1.1, gt=0)


def hand_position(user: tuple[float, float, float], geometry: CaneGeometry
                  ) -> NDArray[np.float64]:
    """Where the camera (at the grip) is for a user standing at ``user`` (x, y, yaw)."""
    x, y, yaw = user
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * geometry.mount_forward_m - s * geometry.mount_left_m,
                     y + s * geometry.mount_forward_m + c * geometry.mount_left_m,
                     geometry.mount_height_m])


def body_position(camera: tuple[float, float], yaw: float, geometry: CaneGeometry
                  ) -> tuple[float, float]:
    """The user's floor position, behind the grip, for a camera at ``camera`` (x, y) held by
    a body facing ``yaw``: :func:`hand_position` inverted."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (camera[0] - c * geometry.mount_forward_m + s * geometry.mount_left_m,
            camera[1] - s * geometry.mount_forward_m - c * geometry.mount_left_m)
