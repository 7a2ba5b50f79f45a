"""The session: scan → select → plan → announce → start → guide → arrive, one ``step()`` per
camera frame.

The core knows nothing of where frames come from (the simulator, a RealSense, a recording)
or where its outputs go (motors, speech): each frame brings the depth, the odometry's camera
pose and the detections; each step returns the state, the motor intensities to play now and
the sentences to say. Decisions are the stages' pure functions (``social.policy.decide``,
``social.scoring.score_seats``, ``navigation``'s planner and guidance, ``haptics.codes``).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from haptics.codes import CodeSelector, TurnCode, intensities
from haptics.patterns import START_SEQUENCE, STOP_SEQUENCE, Pattern
from navigation.cspace import ConfigurationSpace
from navigation.guidance import Guidance
from navigation.planner import NoPathReason
from seatcane.config import SeatcaneConfig
from seatcane.nav_run import NavRun, plan_on
from seatcane.slam_run import planar_observations
from seatcane_common.errors import SeatcaneError
from seatcane_common.grid import GridMap
from seatcane_common.pinhole import PinholeLike
from seatcane_common.transforms import compose_pose2
from semantics.detector import Detection
from semantics.projection import project_all
from slam.mapping import GridMapper
from slam.object_slam import Landmark, ObjectSlam, PlanarFrame
from slam.planar import Pose2, planar_pose
from social.policy import coverage, decide
from social.scoring import MapObject, Role, Selection, score_seats

log = logging.getLogger(__name__)


class SessionError(SeatcaneError):
    """The session cannot go on (a frame it cannot use)."""


class SessionState(StrEnum):
    SCANNING = "scanning"
    SELECTING = "selecting"
    PLANNING = "planning"
    ANNOUNCING = "announcing"
    START = "start sequence"
    GUIDING = "guiding"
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


@dataclass(frozen=True)
class SessionOutput:
    state: SessionState
    motors: tuple[float, float]                # left, right intensity in [0, 1]
    code: TurnCode | None = None               # the turn code while guiding
    pattern: Pattern | None = None             # a sequence that starts now
    say: tuple[str, ...] = ()


@dataclass
class Goal:
    landmark_id: int
    cls: str
    position: tuple[float, float]
    true_object_id: str | None                 # in simulation: the venue object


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
    poses: list[tuple[float, Pose2]] = field(default_factory=list)
    scan_end_t: float | None = None
    start_t: float | None = None
    end_t: float | None = None
    scan_coverage: float = 0.0


def map_objects(landmarks: list[Landmark], min_observations: int) -> list[MapObject]:
    """The landmark map as the seat scorer reads it (seats, people, the rest)."""
    objects = []
    for landmark in landmarks:
        if landmark.observations < min_observations:
            continue
        role = Role(landmark.role) if landmark.role in Role._value2member_map_ else None
        objects.append(MapObject(f"L{landmark.id}", landmark.cls,
                                 (float(landmark.mean[0]), float(landmark.mean[1])),
                                 None, landmark.covariance, landmark.observations, role))
    return objects


def nearest_free(cspace: ConfigurationSpace, point: tuple[float, float] | NDArray[np.float64],
                 radius: float) -> NDArray[np.float64] | None:
    """The point itself when the body fits there, else the centre of the nearest free cell
    within ``radius``, else None."""
    x, y = float(point[0]), float(point[1])
    if cspace.is_free(x, y):
        return np.array([x, y])
    grid = cspace.grid
    free = cspace.free_mask
    rows, cols = np.nonzero(free)
    if len(rows) == 0:
        return None
    centres = np.column_stack([grid.origin[0] + (cols + 0.5) * grid.resolution,
                               grid.origin[1] + (rows + 0.5) * grid.resolution])
    distances = np.hypot(centres[:, 0] - x, centres[:, 1] - y)
    best = int(np.argmin(distances))
    return centres[best] if distances[best] <= radius else None


class Session:
    """The product's loop, one :meth:`step` per camera frame."""

    def __init__(self, config: SeatcaneConfig, intrinsics: PinholeLike) -> None:
        self.config = config
        self.slam = ObjectSlam()
        self.mapper = GridMapper(intrinsics, config.grid)
        self.state = SessionState.SCANNING
        self.log = SessionLog()
        self.goal: Goal | None = None
        self.guidance: Guidance | None = None
        self.selector = CodeSelector(config.haptics.thresholds)
        self._t0: float | None = None
        self._last_select_t = -math.inf
        self._sequence: tuple[Pattern, float] | None = None
        self._excluded: set[int] = set()
        self._previous_pose: NDArray[np.float64] | None = None
        self._still_since: float | None = None
        self._paused_from: SessionState | None = None
        self._grid: GridMap | None = None
        self._cspace: ConfigurationSpace | None = None
        self._optimistic = False   # the current path goes through unseen space

    # --- the step ---------------------------------------------------------------------------
    def step(self, frame: SessionFrame) -> SessionOutput:
        begin = time.perf_counter()
        if self._t0 is None:
            self._t0 = frame.t
            self._enter(SessionState.SCANNING, frame.t)
        say: list[str] = []
        if not np.all(np.isfinite(frame.T_world_camera)):
            raise SessionError(f"frame at t={frame.t:.2f} s: the camera pose is not finite")
        if self.state not in FINAL_STATES and self._tracking_lost(frame):
            self._enter(SessionState.TRACKING_LOST, frame.t)
            say.append("Tracking lost. Stop, please, and scan the room again.")
            return self._output(frame.t, (0.0, 0.0), say=say)
        self._perceive(frame)
        output = self._decide(frame, say)
        self.log.frame_ms.append((time.perf_counter() - begin) * 1e3)
        return output

    def _perceive(self, frame: SessionFrame) -> None:
        planar = planar_observations(
            project_all(frame.detections, frame.depth, frame.intrinsics, frame.t),
            frame.T_world_camera)
        keyframes = self.slam.graph.keyframes
        self.slam.step(PlanarFrame(frame.t, planar_pose(frame.T_world_camera), planar,
                                   gyro_yaw=frame.gyro_yaw,
                                   gyro_yaw_sigma_rad=frame.gyro_yaw_sigma_rad))
        new_keyframe = self.slam.graph.keyframes > keyframes
        # The grid is fused while scanning (and at keyframes while walking: what the path is
        # checked against). Keyframe scans are not kept for rebuilds: a room-sized session
        # closes no loop that would move them, and keeping one costs 13 ms (voxel filter).
        if self.state is SessionState.SCANNING or new_keyframe:
            self.mapper.step(frame.depth, frame.T_world_camera)
            self._grid = None
        self.log.poses.append((frame.t, self.pose()))

    def pose(self) -> Pose2:
        """The camera's floor pose now, from the optimised keyframe and the odometry since."""
        keyframe, delta = self.slam.last_anchor
        return compose_pose2(self.slam.graph.pose(keyframe), delta)

    def user_pose(self) -> Pose2:
        """The user's body: the camera's heading averaged over the cane's sweep (the camera
        swings ±20° about once a second while walking), the body behind the grip."""
        camera = self.pose()
        cfg = self.config.session
        if self.log.poses:
            now = self.log.poses[-1][0]
            yaws = np.array([p[2] for t, p in self.log.poses[-200:]
                             if t >= now - cfg.heading_window_s])
            yaw = math.atan2(float(np.sin(yaws).mean()), float(np.cos(yaws).mean()))
        else:
            yaw = camera[2]
        mount = self.config.sim.cane   # the mount geometry, shared with the simulator
        c, s = math.cos(yaw), math.sin(yaw)
        return (camera[0] - c * mount.mount_forward_m + s * mount.mount_left_m,
                camera[1] - s * mount.mount_forward_m - c * mount.mount_left_m, yaw)

    def grid(self) -> GridMap:
        """The occupancy grid, with the ground the user has stood on marked free."""
        if self._grid is None:
            stood = np.array([pose[:2] for _, pose in self.log.poses[::5]] + [self.pose()[:2]])
            self._grid = self.mapper.gridmap().stood_on(stood,
                                                        self.config.session.stood_radius_m)
            self._cspace = None
        return self._grid

    def cspace(self) -> ConfigurationSpace:
        """The configuration space the path being walked is checked in (unseen space free
        when that path had to go through it)."""
        if self._cspace is None or self._grid is None:
            nav = self.config.navigation
            self._cspace = ConfigurationSpace(self.grid(), nav.body_radius_m,
                                              nav.unknown_is_obstacle and not self._optimistic)
        return self._cspace

    # --- decisions --------------------------------------------------------------------------
    def _decide(self, frame: SessionFrame, say: list[str]) -> SessionOutput:
        t = frame.t
        cfg = self.config.session
        if not frame.haptics_connected and self.state in (SessionState.START,
                                                          SessionState.GUIDING):
            self._paused_from = self.state
            self._enter(SessionState.HAPTICS_LOST, t)
            say.append("The handle is disconnected. Guidance is paused; please stand still.")
            return self._output(t, (0.0, 0.0), say=say)
        if self.state is SessionState.HAPTICS_LOST:
            if not frame.haptics_connected:
                return self._output(t, (0.0, 0.0))
            resumed = self._paused_from or SessionState.GUIDING
            self._enter(resumed, t)
            say.append("The handle is back. Guidance resumes.")
            if resumed is SessionState.START:
                self._sequence = (START_SEQUENCE, t)
        if self.state is SessionState.SCANNING:
            if t - self._last_select_t >= cfg.select_every_s:
                self._last_select_t = t
                return self._select(t, say)
            return self._output(t, (0.0, 0.0), say=say)
        if self.state is SessionState.START:
            return self._play_start(t, say)
        if self.state is SessionState.GUIDING:
            if frame.goal_touched:
                return self.arrive(t, say)
            return self._guide(t, say)
        return self._output(t, self._sequence_motors(t), say=say)

    def _select(self, t: float, say: list[str]) -> SessionOutput:
        assert self._t0 is not None
        grid = self.grid()
        user = self.user_pose()
        selection = score_seats(grid, self._map_objects(), user, self.config.social)
        seen = coverage(grid, user, self.config.session.coverage_radius_m)
        self.log.scan_coverage = seen
        decision = decide(selection, t - self._t0, seen, self.config.social)
        if not decision.go:
            if decision.reason.startswith("time-out"):
                self._enter(SessionState.NO_SEAT, t)
                self.log.scan_end_t = t
                say.append("No free seat found. Turn slowly in place to scan again.")
            return self._output(t, (0.0, 0.0), say=say)
        reachable = self._first_reachable(selection)
        timed_out = t - self._t0 >= self.config.social.scan_timeout_s
        if reachable is None and not timed_out:
            # A seat worth going to, but no way to it through what is seen so far (a shadow
            # behind a table, a doorway not yet in view): scan on rather than give up.
            log.info("t=%.1f s: no path to a good seat yet; scanning on", t)
            return self._output(t, (0.0, 0.0), say=say)
        self.log.selection = selection
        self.log.scan_end_t = self.log.scan_end_t or t
        self._enter(SessionState.SELECTING, t)
        return self._plan(selection, t, say, reachable=reachable)

    def _path_to(self, landmark: Landmark) -> NavRun | None:
        """A path from the user to the seat's approach point, or None.

        Through seen free space first; failing that, through unseen space too (a shadow
        behind a table is usually floor): guidance then checks the path against the grid
        as the walk reveals it and replans when it turns out blocked."""
        for optimistic in (False, True):
            run = self._plan_from_user(landmark, optimistic)
            if run is not None:
                if optimistic:
                    log.info("path to seat L%d through unseen space", landmark.id)
                if optimistic != self._optimistic:
                    self._optimistic = optimistic
                    self._cspace = None
                return run
        return None

    def _plan_from_user(self, landmark: Landmark, optimistic: bool) -> NavRun | None:
        nav = self.config.navigation
        if optimistic:
            nav = nav.model_copy(update={"unknown_is_obstacle": False})
        seat = (float(landmark.mean[0]), float(landmark.mean[1]))
        begin = time.perf_counter()
        user = self.user_pose()
        cspace = ConfigurationSpace(self.grid(), nav.body_radius_m, nav.unknown_is_obstacle)
        start = nearest_free(cspace, user[:2], self.config.session.start_snap_m)
        if start is None:
            log.info("the user stands in no free space within %.1f m",
                     self.config.session.start_snap_m)
            return None
        # A user pressed against an obstacle first steps away to the nearest free spot.
        planned_from = (float(start[0]), float(start[1]), user[2])
        run = plan_on(self.grid(), planned_from, seat=seat,
                      seat_radius=self.config.session.seat_radius_m, seat_class=landmark.cls,
                      config=nav)
        if run.plan.reason is NoPathReason.NOT_FOUND:
            # The sampler ran out of time (a long way round, a narrow door): the user waits
            # a moment longer rather than being sent to a worse seat.
            run = plan_on(self.grid(), planned_from, seat=seat,
                          seat_radius=self.config.session.seat_radius_m,
                          seat_class=landmark.cls,
                          config=nav.model_copy(update=self._retry_budget()))
        self.log.plan_ms.append((time.perf_counter() - begin) * 1e3)
        if not run.plan.found:
            log.info("no path to seat L%d: %s", landmark.id, run.plan.reason)
            return None
        if planned_from[:2] != user[:2]:
            run.plan.waypoints.insert(0, np.array(user[:2]))
            run.plan.raw.insert(0, np.array(user[:2]))
        return run

    def _retry_budget(self) -> dict[str, float | int]:
        """The planner's second budget: more time, or as many more iterations."""
        nav = self.config.navigation
        scale = self.config.session.plan_retry_budget_s / nav.time_budget_s
        budget: dict[str, float | int] = {"time_budget_s": self.config.session.plan_retry_budget_s}
        if nav.max_iterations is not None:
            budget["max_iterations"] = math.ceil(nav.max_iterations * scale)
        return budget

    def _follow(self, landmark: Landmark, run: NavRun) -> None:
        true_id = landmark.true_ids.most_common(1)[0][0] if landmark.true_ids else None
        goal = Goal(landmark.id, landmark.cls, (float(landmark.mean[0]),
                                                float(landmark.mean[1])), true_id)
        if self.goal is None or self.goal.landmark_id != goal.landmark_id:
            self.log.goals.append(goal)
        self.goal = goal
        self.log.waypoints = [np.asarray(w) for w in run.plan.waypoints]
        self.log.unpruned = [np.asarray(w) for w in run.plan.raw]
        self.log.tree = list(run.plan.tree)
        self.guidance = Guidance(run.plan.waypoints, landmark.mean,
                                 self.config.session.seat_radius_m, self.config.navigation)

    def _first_reachable(self, selection: Selection) -> tuple[Landmark, NavRun] | None:
        """The best available seat that has a path from the user, with that path."""
        for seat in [s for s in selection.ranking if s.available]:
            landmark = self.slam.landmarks[int(seat.id[1:])]
            run = self._path_to(landmark)
            if run is not None:
                return landmark, run
        return None

    def _plan(self, selection: Selection, t: float, say: list[str], *,
              reachable: tuple[Landmark, NavRun] | None = None) -> SessionOutput:
        """Plan to the best available seat that has a path, announce it, start."""
        self._enter(SessionState.PLANNING, t)
        reachable = reachable or self._first_reachable(selection)
        if reachable is None:
            self._enter(SessionState.NO_SEAT, t)
            say.append("Seats were found, but no free path to any of them. Turn slowly in "
                       "place to scan again.")
            return self._output(t, (0.0, 0.0), say=say)
        landmark, run = reachable
        self._follow(landmark, run)
        self.selector.reset()
        self._enter(SessionState.ANNOUNCING, t)
        if self.config.session.verbal_overview:
            say.append(run.overview)
        self._enter(SessionState.START, t)
        self._sequence = (START_SEQUENCE, t)
        return self._output(t, START_SEQUENCE.at(0), pattern=START_SEQUENCE, say=say)

    def _play_start(self, t: float, say: list[str]) -> SessionOutput:
        assert self._sequence is not None
        pattern, since = self._sequence
        duration = (pattern.duration_ms or 0) / 1e3
        if t - since < duration:
            return self._output(t, pattern.at(int((t - since) * 1e3)), say=say)
        self._sequence = None
        self._enter(SessionState.GUIDING, t)
        self.log.start_t = self.log.start_t if self.log.start_t is not None else since
        return self._guide(t, say)

    def _guide(self, t: float, say: list[str]) -> SessionOutput:
        assert self.guidance is not None and self.goal is not None
        if self._goal_taken():
            return self._seat_taken(t, say)
        if self.log.start_t is not None and \
                t - self.log.start_t > self.config.session.navigation_timeout_s:
            self._enter(SessionState.TIMED_OUT, t)
            self.log.end_t = t
            say.append("Guidance stopped: the walk took too long. Please ask for help.")
            return self._output(t, (0.0, 0.0), say=say)
        step = self.guidance.update(self.user_pose(), self.cspace())
        if step.arrived:
            return self.arrive(t, say)
        if step.replan is not None:
            log.info("replanning at t=%.1f s: %s", t, step.replan.value)
            self._grid = None
            assert self.log.selection is not None
            return self._replan(t, say)
        code = self.selector.update(step.bearing_error)
        return self._output(t, intensities(code, self.config.haptics), code=code, say=say)

    def arrive(self, t: float, say: list[str] | None = None) -> SessionOutput:
        """The seat is reached (by the map, or the source felt the cane touch it)."""
        say = say if say is not None else []
        self._enter(SessionState.ARRIVED, t)
        self.log.end_t = t
        self._sequence = (STOP_SEQUENCE, t)
        say.append("You have reached the seat.")
        return self._output(t, STOP_SEQUENCE.at(0), pattern=STOP_SEQUENCE, say=say)

    def _replan(self, t: float, say: list[str]) -> SessionOutput:
        """A new path to the same seat, from where the user is, and guidance goes on; a new
        choice (announced, with the start sequence) only if that seat has no path now."""
        assert self.goal is not None
        self.log.replans.append(t)
        landmark = self.slam.landmarks[self.slam.resolve(self.goal.landmark_id)]
        run = self._path_to(landmark)
        if run is not None:
            self._follow(landmark, run)
            return self._output(t, (0.0, 0.0), say=say)
        self._excluded.add(landmark.id)
        selection = score_seats(self.grid(), self._map_objects(), self.user_pose(),
                                self.config.social)
        self.log.selection = selection
        return self._plan(selection, t, say)

    def _map_objects(self) -> list[MapObject]:
        """The map for seat scoring, without the seats this session gave up on."""
        return [obj for obj in map_objects(self.slam.live_landmarks(),
                                           self.config.session.min_observations)
                if not (obj.kind is Role.SEAT and int(obj.id[1:]) in self._excluded)]

    def _goal_taken(self) -> bool:
        """A person is mapped on the goal seat (someone sat down)."""
        assert self.goal is not None
        radius = self.config.session.taken_radius_m
        goal = np.array(self.goal.position)
        return any(lm.role == Role.HUMAN.value and
                   lm.observations >= self.config.session.min_observations and
                   float(np.linalg.norm(lm.mean - goal)) <= radius
                   for lm in self.slam.live_landmarks())

    def _seat_taken(self, t: float, say: list[str]) -> SessionOutput:
        assert self.goal is not None
        self._enter(SessionState.SEAT_TAKEN, t)
        self._excluded.add(self.goal.landmark_id)
        selection = score_seats(self.grid(), self._map_objects(), self.user_pose(),
                                self.config.social)
        self.log.selection = selection
        if selection.chosen is None:
            self._enter(SessionState.NO_SEAT, t)
            say.append("Someone sat down on the seat, and no other free seat is known.")
            return self._output(t, (0.0, 0.0), say=say)
        say.append("Someone sat down on the seat. Going to the next best seat.")
        return self._plan(selection, t, say)

    def _tracking_lost(self, frame: SessionFrame) -> bool:
        """An odometry jump (faster than anyone walks or turns) or a frozen pose while the
        user is being guided."""
        cfg = self.config.session
        pose = np.asarray(frame.T_world_camera, dtype=np.float64)
        previous, self._previous_pose = self._previous_pose, pose
        if previous is None:
            return False
        jump = float(np.linalg.norm(pose[:3, 3] - previous[:3, 3]))
        turn = math.acos(float(np.clip((np.trace(previous[:3, :3].T @ pose[:3, :3]) - 1) / 2,
                                       -1.0, 1.0)))
        if jump > cfg.tracking_jump_m or turn > cfg.tracking_jump_rad:
            log.warning("odometry jumped %.2f m / %.0f° in one frame", jump, math.degrees(turn))
            return True
        if self.state is SessionState.GUIDING and np.array_equal(pose, previous):
            self._still_since = self._still_since if self._still_since is not None else frame.t
            if frame.t - self._still_since >= cfg.tracking_frozen_s:
                log.warning("odometry frozen for %.1f s", frame.t - self._still_since)
                return True
        else:
            self._still_since = None
        return False

    # --- helpers ----------------------------------------------------------------------------
    def _sequence_motors(self, t: float) -> tuple[float, float]:
        if self._sequence is None:
            return (0.0, 0.0)
        pattern, since = self._sequence
        duration = (pattern.duration_ms or 0) / 1e3
        if t - since >= duration:
            self._sequence = None
            return (0.0, 0.0)
        return pattern.at(int((t - since) * 1e3))

    def _enter(self, state: SessionState, t: float) -> None:
        if not self.log.states or self.log.states[-1][1] != state.value:
            self.log.states.append((t, state.value))
            log.info("t=%.1f s: %s", t, state.value)
        self.state = state

    def _output(self, t: float, motors: tuple[float, float], *, code: TurnCode | None = None,
                pattern: Pattern | None = None, say: list[str] | None = None) -> SessionOutput:
        said = tuple(say or ())
        self.log.said.extend((t, sentence) for sentence in said)
        return SessionOutput(self.state, motors, code, pattern, said)

    @property
    def done(self) -> bool:
        return self.state in FINAL_STATES and self._sequence is None
