"""The simulated source: the user scans by turning in place, then walks by the haptic codes.

Frames come from a :class:`sim.walk.SimWalk` — the D455-like camera rendering the venue, the
T265-like odometry tracking the cane, the simulated detector (through ``semantics``'
simulated backend, as any detector) — and once guidance starts, the simulated user feels
the motor intensities the session plays and walks by them, so the loop is closed through
the haptics exactly as with a person. Scripted events drive the failure paths: an odometry
jump, a person sitting down on the goal seat, the handle unplugged and plugged back.

The source knows the truth of what it rendered; the session does not. ``truth`` maps each
observation id (``slam.landmarks.planar.observation_id``) to the venue object its detection
came from, for evaluation and for the user's goal (``follow_goal``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seatcane.config import SeatcaneConfig, resolve_simulation, simulation
from seatcane.session.state import SessionFrame, SessionOutput, SessionState
from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import pose2_to_transform
from semantics.backends import SimulatedBackend
from sim.kinematics import Pose2
from sim.user import SimulatedUser
from sim.venues import Venue, load_venue
from sim.walk import SimWalk
from slam.landmarks.planar import observation_id, planar_pose


@dataclass(frozen=True)
class SimEvents:
    """Faults of real life, scripted (times in seconds from the start of guidance)."""

    odometry_jump_after_s: float | None = None      # the pose leaps by jump_m
    jump_m: float = 2.0
    sit_on_goal_after_s: float | None = None        # a person sits down on the goal seat
    unplug_after_s: float | None = None             # the handle disconnects ...
    replug_after_s: float | None = None             # ... and comes back
    # A person (venue id) gets up and leaves this long after the run starts (while scanning).
    person_leaves: tuple[str, float] | None = None
    # A newcomer sits down on a seat (venue id) this long after the run starts.
    person_sits: tuple[str, float] | None = None
    # Someone steps in right in front of the user, once they walk this long after guidance
    # began, and stands there for the second time given (then goes).
    steps_in_front: tuple[float, float] | None = None


# Where someone who steps in front of the walking user stands: this far ahead of the body's
# centre (their front just past the cane's tip), facing the user.
STEP_IN_AHEAD_M = 1.4
STEPPED_IN_ID = "passer_by"


class SimSource:
    """Frames for the session, and the user who walks by its motor commands."""

    def __init__(self, venue: Venue, config: SeatcaneConfig,
                 events: SimEvents | None = None) -> None:
        self.config = resolve_simulation(config)
        self.events = events or SimEvents()
        self.walk = SimWalk(venue, simulation(self.config), config.cane, config.seed)
        self.detector = SimulatedBackend(self.walk)
        self.user_guided = False
        self._was_connected = True
        self._sat_down = False
        self._left = False
        self._newcomer = False
        self._stepped_in = self._stepped_out = False
        self.stepped_in_t: float | None = None   # when someone stepped in front of the user
        self._jump = np.eye(4)
        self.guidance_t: float | None = None
        self.goal_id: str | None = None
        self.truth: dict[int, str | None] = {}
        # Each frame's time, the camera's true floor pose and the odometry's (the walk).
        self.walk_poses: list[tuple[float, Pose2, Pose2]] = []

    @property
    def venue(self) -> Venue:
        return self.walk.venue

    @property
    def start(self) -> Pose2:
        return self.walk.start

    @property
    def T_world_venue(self) -> np.ndarray:  # noqa: N802 - the transform's usual name
        return self.walk.T_world_venue

    @property
    def user(self) -> SimulatedUser | None:
        return self.walk.user

    @property
    def intrinsics(self) -> Intrinsics:
        return self.walk.intrinsics

    @property
    def t(self) -> float:
        return self.walk.t

    # --- frames ----------------------------------------------------------------------------
    def frame(self) -> SessionFrame:
        shot = self.walk.frame()
        detections = self.detector.detect(shot.image)
        for index, detection in enumerate(detections):
            self.truth[observation_id(shot.index, index)] = detection.true_object_id
        self.walk_poses.append((shot.t, planar_pose(shot.true_T_world_camera),
                                planar_pose(shot.T_world_camera)))
        return SessionFrame(shot.t, shot.image.depth, shot.image.intrinsics,
                            self._jump @ shot.T_world_camera, detections,
                            haptics_connected=self._connected(), goal_touched=self.reached)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        """Play the session's output to the user, then let one frame period pass.
        ``handle_connected``: whether a real haptic device in the loop is connected."""
        if output.state is not SessionState.SCANNING and self.user is None:
            self.walk.hand_over(self.goal_id)
        user = self.user
        if user is not None:
            if output.state is SessionState.START and not self.user_guided:
                user.start_guidance()
                self.user_guided = True
                self.guidance_t = self.t
            left, right = output.motors
            connected = self._connected() and handle_connected
            if connected != self._was_connected and self.user_guided:
                # The user hears the warning and stands still (no vibration would otherwise
                # mean "walk straight on"); back, they wait for the first code again.
                if connected:
                    user.start_guidance()
                else:
                    user.stop_guidance()
            self._was_connected = connected
            if connected:
                user.feel(self.t, left, right)
        self._scripted()
        self.walk.advance()

    def close(self) -> None:
        """Nothing to release."""

    @property
    def reached(self) -> bool:
        return self.user is not None and self.user.reached

    def set_goal(self, object_id: str | None) -> None:
        """The venue object the session chose (the user stops when the cane touches it)."""
        self.goal_id = object_id
        if self.user is not None:
            self.user.goal_id = object_id

    # --- internals -------------------------------------------------------------------------
    def _since_guidance(self) -> float | None:
        return None if self.guidance_t is None else self.t - self.guidance_t

    def _connected(self) -> bool:
        since = self._since_guidance()
        events = self.events
        if since is None or events.unplug_after_s is None or since < events.unplug_after_s:
            return True
        return events.replug_after_s is not None and since >= events.replug_after_s

    def _scripted(self) -> None:
        events = self.events
        if events.person_leaves is not None and not self._left \
                and self.t >= events.person_leaves[1]:
            self._left = True
            self.walk.leave(events.person_leaves[0])
        if events.person_sits is not None and not self._newcomer \
                and self.t >= events.person_sits[1]:
            self._newcomer = True
            self.walk.sit_down_on(events.person_sits[0])
        since = self._since_guidance()
        if since is None:
            return
        if events.steps_in_front is not None and self.user is not None:
            after, stays = events.steps_in_front
            if since >= after and not self._stepped_in and self.user.state.walking:
                self._stepped_in = True
                self.stepped_in_t = self.t
                x, y, yaw = self.user.pose
                self.walk.step_in(STEPPED_IN_ID, x + STEP_IN_AHEAD_M * math.cos(yaw),
                                  y + STEP_IN_AHEAD_M * math.sin(yaw), yaw + math.pi)
            elif since >= after + stays and self._stepped_in and not self._stepped_out:
                self._stepped_out = True
                self.walk.leave(STEPPED_IN_ID)
        if events.odometry_jump_after_s is not None and since >= events.odometry_jump_after_s \
                and np.array_equal(self._jump, np.eye(4)):
            self._jump = pose2_to_transform(events.jump_m, 0.0, 0.0)
        if events.sit_on_goal_after_s is not None and since >= events.sit_on_goal_after_s \
                and self.goal_id is not None and not self._sat_down:
            self._sat_down = True   # once: the newcomer takes the first goal, not the next
            if not any(obj.parent == self.goal_id for obj in self.venue.objects):
                self.walk.sit_down_on(self.goal_id)


def open_sim(argument: str | None, config: SeatcaneConfig) -> SimSource:
    """``sim[:VENUE]``: the venue named (default: the configuration's)."""
    return SimSource(load_venue(argument or config.venue), config)
