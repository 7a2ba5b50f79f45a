"""One simulated walk of a venue: the only place a walk is assembled and its seed split.

From the seed, in this order: the start pose in the venue's start area, the phase of the
scan's motion, then one generator each for the camera's noise, the detector, the odometry
and the walking user. So ``slam run``, ``slam grid`` and ``demo`` with one venue, seed and
configuration see the same frames: the same true poses, depth noise, detections and
odometry — whether or not they use all of it.

The walk is scripted (the scan, turning in place at the start; then, for a venue with a
walking ``route`` when asked, the route) until it is handed to a :class:`SimulatedUser`,
who walks by the motor intensities a session plays (``hand_over``). Frames come at
``SimConfig.frame_rate_hz``; frame k is at k / rate, the odometry runs at its own rate in
between.

Frames: the *world* frame is the user's true start pose (DESIGN.md: origin and x axis at the
start pose); the *venue* frame is the venue file's.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from seatcane_common.cane import CaneGeometry
from seatcane_common.pinhole import Intrinsics
from seatcane_common.transforms import invert_transform, pose2_to_transform
from sim.camera import CameraImage, SimCamera
from sim.config import SimConfig
from sim.detector import Detection, SimulatedDetector
from sim.kinematics import CaneMount, CaneState, Pose2, RouteMotion, ScanMotion, SequenceMotion
from sim.odometry import OdometrySimulator, OdometryStream
from sim.scene import VenueScene
from sim.user import SimulatedUser
from sim.venues import Venue


@dataclass(frozen=True)
class WalkFrame:
    """One camera frame of the walk, with the truth beside it."""

    index: int
    t: float
    image: CameraImage                       # depth, labels; colour when configured
    T_world_camera: NDArray[np.float64]      # the odometry's camera pose (world frame)
    true_T_world_camera: NDArray[np.float64]  # noqa: N815 - the camera's true pose (world frame)


class SimWalk:
    """Frames of one walk; ``advance`` moves it on by one frame period."""

    def __init__(self, venue: Venue, config: SimConfig, cane: CaneGeometry, seed: int, *,
                 walk_route: bool = False) -> None:
        self.venue = venue
        self.config = config
        self.seed = seed
        rng = np.random.default_rng(seed)
        self.start: Pose2 = venue.start.sample(rng)
        self.mount = CaneMount(cane, config.cane)
        phase = float(rng.uniform(0, 2 * math.pi))
        self.scan = ScanMotion(self.start, config.scan, self.mount, phase=phase)
        self.motion: ScanMotion | SequenceMotion = self.scan
        if walk_route and venue.route:
            route = RouteMotion(self.scan.pose(self.scan.duration),
                                [(float(p[0]), float(p[1])) for p in venue.route], self.mount,
                                phase=phase, config=config.route)
            self.motion = SequenceMotion([self.scan, route])
        self.camera = SimCamera(VenueScene(venue), config.camera,
                                np.random.default_rng(rng.integers(1 << 32)))
        self._detector_rng = np.random.default_rng(rng.integers(1 << 32))
        self.detector = SimulatedDetector(venue, config.detector, self._detector_rng)
        self.odometry = OdometrySimulator(self.start, config.odometry,
                                          np.random.default_rng(rng.integers(1 << 32)),
                                          self.mount)
        self._user_rng = np.random.default_rng(rng.integers(1 << 32))
        self.user: SimulatedUser | None = None
        self.T_world_venue = invert_transform(pose2_to_transform(*self.start))
        self.period = 1.0 / config.frame_rate_hz
        self.index = 0
        self._odometry = OdometryStream(self._true_motion, self.odometry)
        self._odometry.advance_to(0.0)

    @property
    def t(self) -> float:
        return self.index * self.period

    @property
    def duration(self) -> float:
        """How long the scripted motion lasts (the scan, and the route if walked)."""
        return self.motion.duration

    @property
    def intrinsics(self) -> Intrinsics:
        return self.camera.intrinsics

    # --- frames ----------------------------------------------------------------------------
    def frame(self) -> WalkFrame:
        """The frame at the walk's current time."""
        T_venue_camera = self._camera_pose()  # noqa: N806
        latest = self._odometry.latest
        assert latest is not None
        return WalkFrame(self.index, self.t, self.camera.render(T_venue_camera, self.t),
                         np.asarray(latest.T_world_camera, dtype=np.float64),
                         self.T_world_venue @ T_venue_camera)

    def detect(self, image: CameraImage) -> list[Detection]:
        """The simulated detector on a frame's image (its draws are the walk's own)."""
        return self.detector.detect(image)

    def advance(self) -> None:
        """One frame period on: the odometry (and the user, once walking) up to it."""
        self.index += 1
        self._odometry.advance_to(self.t)

    def scripted_frames(self) -> Iterator[WalkFrame]:
        """Every frame of the scripted motion, advancing as it goes."""
        while self.t < self.duration:
            yield self.frame()
            self.advance()

    # --- the walking user ------------------------------------------------------------------
    def hand_over(self, goal_id: str | None = None) -> SimulatedUser:
        """From now on a simulated user walks (from where the scan left them) by what they
        feel; the scripted motion ends."""
        if self.user is None:
            t = min(self.t, self.scan.duration)
            self.user = SimulatedUser(self.venue, self.scan.pose(t), self.config.user,
                                      self._user_rng, self.mount, goal_id=goal_id, t0=self.t)
        return self.user

    def sit_down_on(self, seat_id: str) -> None:
        """A person sits down on the seat: the venue, its scene, the detector and the user's
        obstacles change (the detector keeps its generator)."""
        self._change_venue(self.venue.with_person_seated(seat_id))

    def step_in(self, person_id: str, x: float, y: float, yaw: float) -> None:
        """A person steps in and stands at (x, y) (venue frame)."""
        self._change_venue(self.venue.with_person_standing(person_id, x, y, yaw))

    def leave(self, person_id: str) -> None:
        """A person gets up and goes: gone from the venue, its scene and the detector."""
        self._change_venue(self.venue.without(person_id))

    def _change_venue(self, venue: Venue) -> None:
        self.venue = venue
        self.camera.scene = VenueScene(self.venue)
        self.detector = SimulatedDetector(self.venue, self.config.detector, self._detector_rng)
        if self.user is not None:
            self.user.set_venue(self.venue)

    # --- internals -------------------------------------------------------------------------
    def _camera_pose(self) -> NDArray[np.float64]:
        if self.user is not None:
            return self.user.camera_pose()
        return self.motion.camera_pose(min(self.t, self.motion.duration))

    def _true_motion(self, t: float) -> tuple[Pose2, CaneState]:
        """The true floor pose and cane at an odometry sample's time: the walking user's
        (integrated up to it), else the scripted motion's (held at its end)."""
        if self.user is not None:
            self.user.advance(max(0.0, t - self.user.state.t))
            return self.user.pose, self.user.state.cane
        scripted_t = min(t, self.motion.duration)
        return self.motion.pose(scripted_t), self.motion.cane(scripted_t)
