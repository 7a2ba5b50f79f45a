"""The simulated source: the user scans by turning in place, then walks by the haptic codes.

Frames come from the D455-like camera rendering the venue, the T265-like odometry tracking
the cane and the simulated detector; once guidance starts, the simulated user feels the
motor intensities the session plays and walks by them, so the loop is closed through the
haptics exactly as with a person. Scripted events drive the failure paths: an odometry jump,
a person sitting down on the goal seat, the handle unplugged and plugged back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from seatcane.config import SeatcaneConfig
from seatcane.session import SessionFrame, SessionOutput, SessionState
from seatcane_common.transforms import invert_transform, pose2_to_transform
from semantics.detector import Detection
from sim.camera import Intrinsics, SimCamera
from sim.detector import SimulatedDetector
from sim.geometry import VenueScene
from sim.kinematics import CaneMount, Pose2, ScanMotion
from sim.odometry import OdometrySimulator
from sim.user import SimulatedUser
from sim.venues import Venue
from slam.planar import planar_pose


@dataclass(frozen=True)
class SimEvents:
    """Faults of real life, scripted (times in seconds from the start of guidance)."""

    odometry_jump_after_s: float | None = None      # the pose leaps by jump_m
    jump_m: float = 2.0
    sit_on_goal_after_s: float | None = None        # a person sits down on the goal seat
    unplug_after_s: float | None = None             # the handle disconnects ...
    replug_after_s: float | None = None             # ... and comes back


class SimSource:
    """Frames for the session, and the user who walks by its motor commands."""

    def __init__(self, venue: Venue, config: SeatcaneConfig,
                 events: SimEvents | None = None) -> None:
        self.venue = venue
        self.config = config
        self.events = events or SimEvents()
        rng = np.random.default_rng(config.seed)
        self.start = venue.start.sample(rng)
        self.mount = CaneMount(config.sim.cane)
        self.scan = ScanMotion(self.start, config.sim.scan, self.mount,
                               phase=float(rng.uniform(0, 2 * math.pi)))
        self.camera = SimCamera(VenueScene(venue), config.sim.camera,
                                np.random.default_rng(rng.integers(1 << 32)))
        self._detector_rng = np.random.default_rng(rng.integers(1 << 32))
        self.detector = SimulatedDetector(venue, config.sim.detector, self._detector_rng)
        self.odometry = OdometrySimulator(self.start, config.sim.odometry,
                                          np.random.default_rng(rng.integers(1 << 32)),
                                          self.mount)
        self._user_rng = np.random.default_rng(rng.integers(1 << 32))
        self.user: SimulatedUser | None = None
        self.user_guided = False
        self._was_connected = True
        self._sat_down = False
        self.t = 0.0
        self.period = 1.0 / config.session.frame_rate_hz
        self._odometry_period = 1.0 / config.sim.odometry.rate_hz
        self._next_odometry_t = 0.0
        self._jump = np.eye(4)
        self.guidance_t: float | None = None
        self.goal_id: str | None = None
        self.truth: list[tuple[float, Pose2]] = []     # the camera's true floor pose
        self.T_world_venue = invert_transform(pose2_to_transform(*self.start))
        self._advance_odometry(0.0)

    @property
    def intrinsics(self) -> Intrinsics:
        return self.camera.intrinsics

    # --- frames ----------------------------------------------------------------------------
    def frame(self) -> SessionFrame:
        T_venue_camera = self._camera_pose()  # noqa: N806
        image = self.camera.render(T_venue_camera, self.t)
        detections = [Detection(d.cls, d.score, d.box, d.mask, d.true_object_id)
                      for d in self.detector.detect(image)]
        T_world_camera = self._jump @ self.odometry_sample  # noqa: N806
        self.truth.append((self.t, planar_pose(self.T_world_venue @ T_venue_camera)))
        return SessionFrame(self.t, image.depth, image.intrinsics, T_world_camera, detections,
                            haptics_connected=self._connected(), goal_touched=self.reached)

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        """Play the session's output to the user, then let one frame period pass.
        ``handle_connected``: whether a real haptic device in the loop is connected."""
        if output.state not in (SessionState.SCANNING,) and self.user is None:
            self._start_walking()
        if self.user is not None:
            if output.state is SessionState.START and not self.user_guided:
                self.user.start_guidance()
                self.user_guided = True
                self.guidance_t = self.t
            left, right = output.motors
            connected = self._connected() and handle_connected
            if connected != self._was_connected and self.user_guided:
                # The user hears the warning and stands still (no vibration would otherwise
                # mean "walk straight on"); back, they wait for the first code again.
                if connected:
                    self.user.start_guidance()
                else:
                    self.user.stop_guidance()
            self._was_connected = connected
            if connected:
                self.user.feel(self.t, left, right)
        self._scripted()
        self.t += self.period
        self._advance_odometry(self.t)

    @property
    def reached(self) -> bool:
        return self.user is not None and self.user.reached

    # --- internals -------------------------------------------------------------------------
    def _camera_pose(self) -> np.ndarray:
        if self.user is not None:
            return self.user.camera_pose()
        return self.scan.camera_pose(min(self.t, self.scan.duration))

    def _start_walking(self) -> None:
        t = min(self.t, self.scan.duration)
        self.user = SimulatedUser(self.venue, self.scan.pose(t), self.config.sim.user,
                                  self._user_rng, self.mount, goal_id=self.goal_id, t0=self.t)

    def set_goal(self, object_id: str | None) -> None:
        """The venue object the session chose (the user stops when the cane touches it)."""
        self.goal_id = object_id
        if self.user is not None:
            self.user.goal_id = object_id

    def _advance_odometry(self, t: float) -> None:
        while self._next_odometry_t <= t + 1e-9:
            step_t = self._next_odometry_t
            if self.user is not None:
                self.user.advance(max(0.0, step_t - self.user.state.t))
                pose, cane = self.user.pose, self.user.state.cane
            else:
                scan_t = min(step_t, self.scan.duration)
                pose, cane = self.scan.pose(scan_t), self.scan.cane(scan_t)
            self._latest = self.odometry.update(step_t, pose, cane)
            self._next_odometry_t += self._odometry_period

    @property
    def odometry_sample(self) -> np.ndarray:
        return np.asarray(self._latest.T_world_camera, dtype=np.float64)

    def _since_guidance(self) -> float | None:
        return None if self.guidance_t is None else self.t - self.guidance_t

    def _connected(self) -> bool:
        since = self._since_guidance()
        events = self.events
        if since is None or events.unplug_after_s is None or since < events.unplug_after_s:
            return True
        return events.replug_after_s is not None and since >= events.replug_after_s

    def _scripted(self) -> None:
        since = self._since_guidance()
        if since is None:
            return
        events = self.events
        if events.odometry_jump_after_s is not None and since >= events.odometry_jump_after_s \
                and np.array_equal(self._jump, np.eye(4)):
            self._jump = pose2_to_transform(events.jump_m, 0.0, 0.0)
        if events.sit_on_goal_after_s is not None and since >= events.sit_on_goal_after_s \
                and self.goal_id is not None and not self._sat_down:
            self._sat_down = True   # once: the newcomer takes the first goal, not the next
            if not self._someone_on(self.goal_id):
                self._sit_down_on(self.goal_id)

    def _someone_on(self, seat_id: str) -> bool:
        return any(obj.parent == seat_id for obj in self.venue.objects)

    def _sit_down_on(self, seat_id: str) -> None:
        """A person sits down on the seat: the venue, its scene and the detector change."""
        self.venue = self.venue.with_person_seated(seat_id)
        self.camera.scene = VenueScene(self.venue)
        self.detector = SimulatedDetector(self.venue, self.config.sim.detector,
                                          self._detector_rng)
        if self.user is not None:
            self.user.set_venue(self.venue)
