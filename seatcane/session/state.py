"""What goes in and out of the session, frame by frame, and what it keeps for the report."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from haptics.codes import TurnCode
from haptics.patterns import Pattern
from seatcane_common.pinhole import PinholeLike
from semantics.detector import Detection
from slam.landmarks.planar import Pose2
from social.scoring import Selection


class SessionState(StrEnum):
    SCANNING = "scanning"
    SELECTING = "selecting"
    PLANNING = "planning"
    ANNOUNCING = "announcing"
    START = "start sequence"
    GUIDING = "guiding"
    # Beyond the paper: no good seat in view, so the user is guided to a frontier of the map
    # (EXPLORING) and turns in place there (LOOKING), led by the handle.
    EXPLORING = "walking further to look"
    LOOKING = "looking around"
    ARRIVED = "arrived"
    # Failures, each with a spoken reason.
    NO_SEAT = "no seat found"
    SEAT_TAKEN = "seat taken"
    TRACKING_LOST = "tracking lost"
    HAPTICS_LOST = "haptic device lost"
    TIMED_OUT = "timed out"      # the paper's 2.5 min cut-off of a walk


FINAL_STATES = frozenset({SessionState.ARRIVED, SessionState.NO_SEAT,
                          SessionState.TRACKING_LOST, SessionState.TIMED_OUT})


@dataclass(frozen=True)
class EarlierDetections:
    """Detections of an earlier frame, finished off the loop (``semantics.worker``): applied
    at that frame's pose, with that frame's depth."""

    frames_ago: int                            # 1: the frame before the one carrying them
    depth: NDArray[np.float32]
    intrinsics: PinholeLike
    T_world_camera: NDArray[np.float64]
    detections: list[Detection]
    t: float = 0.0


@dataclass(frozen=True)
class SessionFrame:
    """One camera frame as the session needs it."""

    t: float
    depth: NDArray[np.float32]                 # metres, 0 = no depth
    intrinsics: PinholeLike
    T_world_camera: NDArray[np.float64]        # the odometry's camera pose (optical frame)
    detections: list[Detection]
    haptics_connected: bool = True
    # The cane touched the goal seat (the simulator knows; a handle button could say so).
    goal_touched: bool = False
    # A gyro's heading change since the previous frame (rad, about the vertical) and its σ:
    # a factor of its own in the graph (the live source without a tracking camera).
    gyro_yaw: float | None = None
    gyro_yaw_sigma_rad: float = 0.0
    # Detections of earlier frames that a detection worker finished since the last frame.
    earlier: tuple[EarlierDetections, ...] = ()
    # time.perf_counter() when the camera delivered the frame (a real source's): the loop
    # measures the frame → motor command latency from it.
    received_s: float | None = None
    # Whether a detector's results came with this frame (its own, or a worker's for an
    # earlier one): a frame without is no evidence that nobody is there.
    detector_ran: bool = True


@dataclass(frozen=True)
class SessionOutput:
    state: SessionState
    motors: tuple[float, float]                # left, right intensity in [0, 1]
    code: TurnCode | None = None               # the turn code while guiding
    pattern: Pattern | None = None             # a sequence that starts now
    say: tuple[str, ...] = ()


@dataclass
class Goal:
    """The seat being walked to: a landmark of the map (evaluation may join it to the truth
    through its observations, ``slam.eval.truth.landmark_owner``)."""

    landmark_id: int
    cls: str
    position: tuple[float, float]


@dataclass
class Exploration:
    """One walk to a frontier, and the look around made there."""

    t: float                                   # when it was decided
    goal: tuple[float, float]                  # where the user was sent to look from
    gain_m2: float                             # the unseen floor expected in view there
    distance_m: float                          # the walk, as planned
    waypoints: list[NDArray[np.float64]] = field(default_factory=list)
    looked_t: float | None = None              # when the look around began
    looked_from: tuple[float, float] | None = None   # where the user stood for it
    walked_m: float = 0.0                      # metres the camera moved, there and looking


@dataclass(frozen=True)
class Rechoice:
    """On the way, a better seat gone to instead (``social.policy.better_seat``)."""

    t: float
    from_landmark: int
    to_landmark: int
    from_score: float
    to_score: float


@dataclass
class SessionLog:
    """What the report needs: states with times, the choice, the plan, timings."""

    states: list[tuple[float, str]] = field(default_factory=list)
    selection: Selection | None = None
    goals: list[Goal] = field(default_factory=list)
    waypoints: list[NDArray[np.float64]] = field(default_factory=list)
    tree: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = field(default_factory=list)
    unpruned: list[NDArray[np.float64]] = field(default_factory=list)
    said: list[tuple[float, str]] = field(default_factory=list)
    frame_ms: list[float] = field(default_factory=list)
    plan_ms: list[float] = field(default_factory=list)
    replans: list[float] = field(default_factory=list)
    # When the reactive stop held the user (something ahead the map did not have).
    reactive_stops: list[float] = field(default_factory=list)
    explorations: list[Exploration] = field(default_factory=list)
    rechoices: list[Rechoice] = field(default_factory=list)
    # The least clearance along the planned walk (m; the seat's surroundings left out).
    narrowest_m: float | None = None
    poses: list[tuple[float, Pose2]] = field(default_factory=list)
    scan_end_t: float | None = None
    start_t: float | None = None
    end_t: float | None = None
    scan_coverage: float = 0.0
    # The frames ended while scanning, and the choice was made from the map then.
    concluded_t: float | None = None
    # The loop's: when each frame's output was out (time.perf_counter()), and the frame →
    # motor command latency of the frames a camera stamped on arrival.
    output_wall_s: list[float] = field(default_factory=list)
    latency_ms: list[float] = field(default_factory=list)
