"""The user's floor pose and the cane camera's 6-DoF pose.

The user stands at a floor pose (x, y, yaw) in the venue frame. The camera is mounted on the
cane near the grip: it rides with the hand (in front of and beside the body, at grip height),
pitched down towards the floor, and it turns with the cane as the cane sweeps from side to side
while walking. Its tilt is therefore arbitrary and changing, which is exactly what the mapping
must cope with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seatcane_common.cane import CaneGeometry, hand_position
from seatcane_common.transforms import R_BODY_OPTICAL, make_transform, rot_x, rot_y, rot_z
from sim.config import CaneMotionConfig, RouteConfig, ScanConfig

Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class CaneState:
    """How the cane is held at one instant, relative to the user's body."""

    sweep: float = 0.0   # yaw of the cane relative to the body's heading (rad, left positive)
    pitch: float = 0.0   # extra pitch of the handle (rad, positive down)
    roll: float = 0.0    # roll of the handle (rad)


# The cane held straight ahead, without sweep or sway.
HELD_STILL = CaneState()


class CaneMount:
    """Maps the user's floor pose and the cane's state to the camera pose."""

    def __init__(self, geometry: CaneGeometry | None = None,
                 motion: CaneMotionConfig | None = None) -> None:
        self.geometry = geometry or CaneGeometry()
        self.motion = motion or CaneMotionConfig()

    def hand_position(self, user: Pose2) -> NDArray[np.float64]:
        """Where the camera (at the grip) is, in the venue frame."""
        return hand_position(user, self.geometry)

    def camera_pose(self, user: Pose2, cane: CaneState = HELD_STILL) -> NDArray[np.float64]:
        """``T_venue_camera`` (optical frame) for a user pose and cane state."""
        geometry = self.geometry
        rotation = (
            rot_z(user[2] + cane.sweep)
            @ rot_y(math.radians(geometry.pitch_deg) + cane.pitch)
            @ rot_x(math.radians(geometry.roll_deg) + cane.roll)
            @ R_BODY_OPTICAL
        )
        return make_transform(rotation, self.hand_position(user))

    def user_to_camera(self, cane: CaneState = HELD_STILL) -> NDArray[np.float64]:
        """``T_user_camera``: the camera in the user's floor frame."""
        return self.camera_pose((0.0, 0.0, 0.0), cane)

    def walking_cane(self, t: float, phase: float = 0.0) -> CaneState:
        """The cane's state at time t while walking: a side-to-side sweep, handle sway."""
        cfg = self.motion
        omega = 2 * math.pi * cfg.sweep_frequency_hz
        sway = math.radians(cfg.tilt_sway_deg)
        return CaneState(
            sweep=math.radians(cfg.sweep_amplitude_deg) * math.sin(omega * t + phase),
            # The tip touches down at both ends of the arc: the handle dips twice per sweep.
            pitch=sway * math.cos(2 * (omega * t + phase)),
            roll=0.6 * sway * math.sin(omega * t + phase),
        )

    def scanning_cane(self, t: float, phase: float = 0.0) -> CaneState:
        """The cane's state while the user turns in place: held forward, wobbling a little."""
        wobble = math.radians(self.motion.scan_wobble_deg)
        return CaneState(
            sweep=wobble * math.sin(1.3 * t + phase),
            pitch=0.7 * wobble * math.sin(0.9 * t + 2.0 + phase),
            roll=0.5 * wobble * math.sin(1.7 * t + 1.0 + phase),
        )

    def cane_tip(self, user: Pose2, cane: CaneState) -> tuple[float, float]:
        """Where the cane's tip touches the floor (venue frame)."""
        hand = self.hand_position(user)
        heading = user[2] + cane.sweep
        reach = self.geometry.tip_reach_m
        return (float(hand[0] + reach * math.cos(heading)),
                float(hand[1] + reach * math.sin(heading)))


class ScanMotion:
    """Turning in place "with gradual movement", as the paper asks its users to scan.

    The turn rate rises and falls around its mean, and the body's centre shuffles by a few
    centimetres, as a person turning on the spot does. ``pose(t)`` is defined for every t ≥ 0;
    after :attr:`duration` the user stands still at the final heading.
    """

    def __init__(self, start: Pose2, config: ScanConfig | None = None,
                 mount: CaneMount | None = None, phase: float = 0.0) -> None:
        self.start = start
        self.config = config or ScanConfig()
        self.mount = mount or CaneMount()
        self.phase = phase
        cfg = self.config
        self._rate = math.radians(cfg.turn_rate_deg_s)
        self._total = math.radians(cfg.total_turn_deg)
        self._sign = -1.0 if cfg.clockwise else 1.0
        # Find the duration numerically: the angle is monotone because variation < 1.
        self.duration = self._solve_duration()

    def _angle(self, t: float) -> float:
        cfg = self.config
        omega = 2 * math.pi / cfg.rate_period_s
        # ∫ rate·(1 + a·sin(ωτ + φ)) dτ from 0 to t
        a = cfg.rate_variation
        return self._rate * (t + a / omega * (math.cos(self.phase) - math.cos(omega * t
                                                                              + self.phase)))

    def _solve_duration(self) -> float:
        low, high = 0.0, 2.0 * self._total / self._rate + 10.0
        for _ in range(60):
            mid = 0.5 * (low + high)
            if self._angle(mid) < self._total:
                low = mid
            else:
                high = mid
        return high

    def turned(self, t: float) -> float:
        """Angle turned so far (rad, always positive)."""
        return min(self._angle(max(t, 0.0)), self._total)

    def pose(self, t: float) -> Pose2:
        x, y, yaw = self.start
        angle = self.turned(t)
        shuffle = self.config.shuffle_m
        return (
            x + shuffle * math.sin(0.7 * angle + self.phase),
            y + shuffle * math.sin(0.5 * angle + 1.0 + self.phase) * 0.8,
            math.remainder(yaw + self._sign * angle, 2 * math.pi),
        )

    def cane(self, t: float) -> CaneState:
        return self.mount.scanning_cane(t, self.phase)

    def camera_pose(self, t: float) -> NDArray[np.float64]:
        return self.mount.camera_pose(self.pose(t), self.cane(t))


class RouteMotion:
    """Walking a route of waypoints: turn in place toward the next one, then walk to it, the
    cane sweeping. ``pose(t)`` holds the last pose after :attr:`duration`."""

    def __init__(self, start: Pose2, waypoints: list[tuple[float, float]],
                 mount: CaneMount | None = None, phase: float = 0.0,
                 config: RouteConfig | None = None) -> None:
        self.mount = mount or CaneMount()
        self.phase = phase
        config = config or RouteConfig()
        speed_m_s = config.speed_m_s
        # Segments: (start time, duration, start pose, kind, amount).
        self._segments: list[tuple[float, float, Pose2, str, float]] = []
        t, pose = 0.0, start
        turn_rate = math.radians(config.turn_rate_deg_s)
        for wx, wy in waypoints:
            dx, dy = wx - pose[0], wy - pose[1]
            distance = math.hypot(dx, dy)
            if distance < 1e-6:
                continue
            turn = math.remainder(math.atan2(dy, dx) - pose[2], 2 * math.pi)
            if abs(turn) > 1e-6:
                duration = abs(turn) / turn_rate
                self._segments.append((t, duration, pose, "turn", turn))
                t += duration
                pose = (pose[0], pose[1], math.remainder(pose[2] + turn, 2 * math.pi))
            duration = distance / speed_m_s
            self._segments.append((t, duration, pose, "walk", distance))
            t += duration
            pose = (wx, wy, pose[2])
        self._end = pose
        self.duration = t

    def pose(self, t: float) -> Pose2:
        for begin, duration, (x, y, yaw), kind, amount in self._segments:
            if t < begin + duration:
                share = max(t - begin, 0.0) / duration
                if kind == "turn":
                    return (x, y, math.remainder(yaw + share * amount, 2 * math.pi))
                return (x + share * amount * math.cos(yaw), y + share * amount * math.sin(yaw),
                        yaw)
        return self._end

    def cane(self, t: float) -> CaneState:
        return self.mount.walking_cane(t, self.phase)

    def camera_pose(self, t: float) -> NDArray[np.float64]:
        return self.mount.camera_pose(self.pose(t), self.cane(t))


class SequenceMotion:
    """Motions one after the other (a scan, then a walk), each on its own clock."""

    def __init__(self, motions: list[ScanMotion | RouteMotion]) -> None:
        self.motions = motions
        self.duration = sum(m.duration for m in motions)

    def _at(self, t: float) -> tuple[ScanMotion | RouteMotion, float]:
        for motion in self.motions[:-1]:
            if t < motion.duration:
                return motion, t
            t -= motion.duration
        return self.motions[-1], t

    def pose(self, t: float) -> Pose2:
        motion, local = self._at(t)
        return motion.pose(local)

    def cane(self, t: float) -> CaneState:
        motion, local = self._at(t)
        return motion.cane(local)

    def camera_pose(self, t: float) -> NDArray[np.float64]:
        motion, local = self._at(t)
        return motion.camera_pose(local)
