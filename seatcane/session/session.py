"""The session: scan → select → plan → announce → start → guide → arrive, one ``step()`` per
camera frame; when no good seat is in view, or much of the venue is unseen, a walk further
to look (start → explore → look around) before the choice.

The core knows nothing of where frames come from (the simulator, a RealSense, a recording)
or where its outputs go (motors, speech): each frame brings the depth, the odometry's camera
pose and the detections; each step returns the state, the motor intensities to play now and
the sentences to say. Perception builds the map (``perception``); decisions are the stages'
pure functions (``social.policy.decide``, ``social.scoring.score_seats``, navigation's
planner and guidance, ``haptics.codes``) and the monitors (``monitors``).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from haptics.codes import CodeSelector, TurnCode, anticipating_thresholds, intensities
from haptics.patterns import START_SEQUENCE, STOP_SEQUENCE, Pattern
from navigation.clearance import roomier_turn_side
from navigation.cspace import ConfigurationSpace
from navigation.frontiers import Frontier, frontiers, unseen_interior_m2
from navigation.guidance import Guidance
from navigation.turning import LongWayRound, TurnAnticipator
from seatcane.config import SeatcaneConfig
from seatcane.session.heading import body_yaw, walking_since
from seatcane.session.messages import Message
from seatcane.session.monitors import TrackingMonitor, goal_taken
from seatcane.session.perception import Perception
from seatcane.session.planning import SeatPath, SeatPlanner
from seatcane.session.state import (
    FINAL_STATES,
    Exploration,
    Goal,
    Rechoice,
    SessionFrame,
    SessionLog,
    SessionOutput,
    SessionState,
)
from seatcane_common.cane import body_position
from seatcane_common.errors import SeatcaneError
from seatcane_common.grid import GridMap
from seatcane_common.pinhole import PinholeLike
from semantics.roles import ClassRole
from slam.landmarks.landmark_map import Landmark
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import Pose2
from social.policy import better_seat, coverage, decide, wants_to_look_further
from social.scoring import MapObject, Selection, score_seats

log = logging.getLogger(__name__)

# Where the user is led by the handle (a lost handle pauses these), where the user walks
# (a frozen odometry there is lost tracking), and where the map takes every frame's depth.
_LED = frozenset({SessionState.START, SessionState.GUIDING, SessionState.EXPLORING,
                  SessionState.LOOKING})
_WALKING = frozenset({SessionState.GUIDING, SessionState.EXPLORING})
_SCANNING = frozenset({SessionState.SCANNING, SessionState.LOOKING})
# The look around at a frontier: turn in place to the left, slowly (half the speed of a hard
# code: about the 30°/s of the paper's scan).
_LOOK_CODE = TurnCode.SOFT_LEFT


class SessionError(SeatcaneError):
    """The session cannot go on (a frame it cannot use)."""


def map_objects(landmarks: list[Landmark], min_observations: int
                ) -> list[tuple[Landmark, MapObject]]:
    """The landmark map as the seat scorer reads it (seats, people, the rest; each named
    ``L<id>``), beside the landmark each object stands for."""
    objects = []
    for landmark in landmarks:
        if landmark.observations < min_observations:
            continue
        role = ClassRole(landmark.role) if landmark.role in ClassRole._value2member_map_ \
            else None
        objects.append((landmark, MapObject(
            f"L{landmark.id}", landmark.cls, (float(landmark.mean[0]), float(landmark.mean[1])),
            None, landmark.covariance, landmark.observations, role)))
    return objects


class Session:
    """The product's loop, one :meth:`step` per camera frame."""

    def __init__(self, config: SeatcaneConfig, intrinsics: PinholeLike) -> None:
        self.config = config
        self.perception = Perception(config, intrinsics)
        self.planner = SeatPlanner(config)
        session = config.session
        self.tracking = TrackingMonitor(session.tracking_jump_m, session.tracking_jump_rad,
                                        session.tracking_frozen_s)
        self.state = SessionState.SCANNING
        self.frames = 0       # frames stepped so far
        self.log = SessionLog(poses=self.perception.poses, plan_ms=self.planner.plan_ms)
        self.goal: Goal | None = None
        self.guidance: Guidance | None = None
        turning = config.navigation.turning
        self.selector = CodeSelector(anticipating_thresholds(
            config.haptics.thresholds, turning.stop_within_deg) if turning.enabled
            else config.haptics.thresholds)
        self.turns = TurnAnticipator(config.navigation.turning)
        # The reactive stop: the frame being decided on, since when something blocks the
        # way ahead, and since when it has been clear again.
        self._frame: SessionFrame | None = None
        self._blocked_since: float | None = None
        self._clear_since: float | None = None
        self._walk_check: tuple[float, Pose2] | None = None   # since when told to walk, where
        self._walking_since: float | None = None   # the body walking (not standing) since
        self._closer_tried: set[int] = set()   # seats whose cane-reach walk was replanned
        self._t0: float | None = None
        self._last_select_t = -math.inf
        self._sequence: tuple[Pattern, float] | None = None
        self._excluded: set[int] = set()
        self._paused_from: SessionState | None = None
        self._cspace: ConfigurationSpace | None = None
        self._cspace_grid: GridMap | None = None
        self._optimistic = False   # the current path goes through unseen space
        # Exploration: the frontier walked to now, where the user scanned first (seats are
        # scored from there, as a sighted person choosing at the door would), and when the
        # scan going on now began.
        self._frontier: Frontier | None = None
        self._entrance: Pose2 | None = None
        # Where the seat was chosen from (the seats are scored again from there on the way),
        # and when they were last.
        self._chosen_from: Pose2 | None = None
        self._last_rechoose_t = -math.inf
        self._scan_t0: float | None = None
        self._turned = 0.0                  # rad turned in place since this scan began
        self._look_yaw: float | None = None
        self._last_body: Pose2 | None = None   # where the body was, while exploring
        # A turn in place taken the long way round (the short way's held cane comes onto
        # more): its side, held until the turn is well under way on it.
        self._long_way = LongWayRound()
        # The scorer's ids of the last map scored, to the landmarks they stand for.
        self._scored: dict[str, int] = {}
        self.last_selection: Selection | None = None   # the latest scoring, for reports

    @property
    def slam(self) -> ObjectSlam:
        return self.perception.slam

    # --- the step ---------------------------------------------------------------------------
    def step(self, frame: SessionFrame) -> SessionOutput:
        begin = time.perf_counter()
        # Every frame is counted, used or not: its observations' ids are (this index, the
        # detection's), which whoever gave the frame can join to what it knows of them.
        index, self.frames = self.frames, self.frames + 1
        if self._t0 is None:
            self._t0 = self._scan_t0 = frame.t
            self._enter(SessionState.SCANNING, frame.t)
        say: list[str] = []
        if not np.all(np.isfinite(frame.T_world_camera)):
            raise SessionError(f"frame at t={frame.t:.2f} s: the camera pose is not finite")
        if self.state not in FINAL_STATES and self.tracking.lost(
                frame.t, frame.T_world_camera, self.state in _WALKING):
            self._enter(SessionState.TRACKING_LOST, frame.t)
            say.append(Message.TRACKING_LOST)
            return self._output(frame.t, (0.0, 0.0), say=say)
        self.perception.step(frame, index, fuse_grid=self.state in _SCANNING)
        self._frame = frame
        self.note_walking(frame.t)
        if self.state in _WALKING:
            body = self.user_pose()
            self.turns.observe(frame.t, body[2], body[:2])
        if self.state in (SessionState.EXPLORING, SessionState.LOOKING):
            # The body's way, not the camera's: the camera swings with the cane's sweep.
            body = self.user_pose()
            if self._last_body is not None:
                self.log.explorations[-1].walked_m += math.hypot(body[0] - self._last_body[0],
                                                                 body[1] - self._last_body[1])
            self._last_body = body
        output = self._decide(frame, say)
        self.log.frame_ms.append((time.perf_counter() - begin) * 1e3)
        return output

    def pose(self) -> Pose2:
        """The camera's floor pose now."""
        return self.perception.pose()

    def user_pose(self) -> Pose2:
        """The user's body: behind the grip, facing the camera's heading averaged over the
        cane's sweep while walking, the camera's own while standing or turning in place
        (``session.heading``)."""
        camera = self.pose()
        yaw = body_yaw(self.log.poses, self._walking_since, self.config.session) \
            if self.log.poses else camera[2]
        return (*body_position(camera[:2], yaw, self.config.cane), yaw)

    def note_walking(self, t: float) -> None:
        """Once per pose logged: whether, and since when, the body walks."""
        self._walking_since = walking_since(self.log.poses, self._walking_since, t,
                                            self.config)

    def grid(self) -> GridMap:
        """The occupancy grid, with the ground the user has stood on marked free."""
        return self.perception.grid()

    def cspace(self) -> ConfigurationSpace:
        """The configuration space the path being walked is checked in (unseen space free
        when that path had to go through it; a box's-shadow pocket free as when it was
        planned, ``NavConfig.walkable_pocket_m2``)."""
        grid = self.grid()
        if self._cspace is None or self._cspace_grid is not grid:
            nav = self.config.navigation
            self._cspace = ConfigurationSpace(grid, nav.body_radius_m,
                                              nav.unknown_is_obstacle and not self._optimistic,
                                              nav.walkable_pocket_m2)
            self._cspace_grid = grid
        return self._cspace

    def seats_seen(self) -> int:
        """Seat landmarks seen often enough to be candidates."""
        return sum(1 for lm in self.slam.live_landmarks()
                   if lm.role == ClassRole.SEAT.value
                   and lm.observations >= self.config.social.min_observations)

    # --- decisions --------------------------------------------------------------------------
    def _decide(self, frame: SessionFrame, say: list[str]) -> SessionOutput:
        t = frame.t
        if not frame.haptics_connected and self.state in _LED:
            self._paused_from = self.state
            self._enter(SessionState.HAPTICS_LOST, t)
            say.append(Message.HANDLE_DISCONNECTED)
            return self._output(t, (0.0, 0.0), say=say)
        if self.state is SessionState.HAPTICS_LOST:
            if not frame.haptics_connected:
                return self._output(t, (0.0, 0.0))
            resumed = self._paused_from or SessionState.GUIDING
            self._enter(resumed, t)
            say.append(Message.HANDLE_BACK)
            if resumed is SessionState.START:
                self._sequence = (START_SEQUENCE, t)
        if self.state in _SCANNING:
            yaw = self.pose()[2]
            self._look_yaw = yaw if self._look_yaw is None else self._look_yaw
            self._turned += abs(math.remainder(yaw - self._look_yaw, 2 * math.pi))
            self._look_yaw = yaw
            if t - self._last_select_t >= self.config.session.select_every_s:
                self._last_select_t = t
                return self._select(t, say)
            return self._scan_on(t, say)
        if self.state is SessionState.START:
            return self._play_start(t, say)
        if self.state is SessionState.GUIDING:
            if frame.goal_touched:
                return self.arrive(t, say)
            return self._guide(t, say)
        if self.state is SessionState.EXPLORING:
            return self._guide(t, say)
        return self._output(t, self._sequence_motors(t), say=say)

    def conclude(self, t: float) -> SessionOutput:
        """The frames ended while scanning (a recording cannot walk): choose from the map as
        it stands — as at the scan's time-out — then plan and announce from the last pose."""
        say: list[str] = []
        if self.state not in _SCANNING or self._t0 is None:
            return self._output(t, (0.0, 0.0), say=say)
        self.log.concluded_t = t
        return self._select(t, say, frames_ended=True)

    def _select(self, t: float, say: list[str], frames_ended: bool = False) -> SessionOutput:
        assert self._t0 is not None and self._scan_t0 is not None
        grid = self.grid()
        user = self.user_pose()
        if self._entrance is None:
            self._entrance = user
        selection = self._score(grid, user)
        seen = coverage(grid, user, self.config.social.coverage)
        if self.state is SessionState.LOOKING:
            # The map round a frontier may already look seen from afar: the look counts
            # only as far as the user has turned.
            seen = min(seen, self._turned / (2 * math.pi))
        self.log.scan_coverage = seen
        elapsed = t - self._scan_t0
        if frames_ended:   # no more frames to scan with: what the time-out would decide
            elapsed = max(elapsed, self.config.social.scan_timeout_s)
        elif self._may_explore():
            # The turn first: what it leaves unseen decides whether to look further.
            if not self._turned_round(elapsed):
                return self._scan_on(t, say)
            explore = self.config.navigation.explore
            poor = wants_to_look_further(selection, elapsed, seen, self.config.social)
            # Any frontier worth a look while much of the venue is unseen inside the walls
            # and furniture seen (a café's far side, where a sighted person looks too), or
            # some of it with no good seat in view. Otherwise only a frontier onto much open
            # space: the far end of a hall lies outside all that was seen, beyond the
            # camera's range; a room seen whole (the shadows behind its furniture, 2–3 m²)
            # hides no better seat than the poor one in view (room 3's free, unanchored
            # chair in mid-room had the user walked 4 m and turned round beside a stranger).
            unseen = unseen_interior_m2(grid)
            any_frontier = unseen >= explore.unseen_venue_m2 or \
                (poor and unseen >= explore.min_gain_m2)
            trip = self._next_trip(grid, user, t, explore.min_gain_m2 if any_frontier
                                   else explore.unseen_venue_m2)
            if trip is not None:
                self.log.selection = selection
                say.append(Message.LOOKING_FURTHER if poor else Message.LOOKING_FURTHER_UNSEEN)
                return self._explore(*trip, t, say)
        decision = decide(selection, elapsed, seen, self.config.social)
        if not decision.go:
            if decision.timed_out:
                self._enter(SessionState.NO_SEAT, t)
                self.log.scan_end_t = self.log.scan_end_t or t
                say.append(Message.NO_SEAT)
            return self._scan_on(t, say)
        reachable = self._first_reachable(selection)
        timed_out = elapsed >= self.config.social.scan_timeout_s
        if reachable is None and not timed_out:
            # A seat worth going to, but no way to it through what is seen so far (a shadow
            # behind a table, a doorway not yet in view): scan on rather than give up.
            log.info("t=%.1f s: no path to a good seat yet; scanning on", t)
            return self._scan_on(t, say)
        self.log.selection = selection
        self.log.scan_end_t = self.log.scan_end_t or t
        self._chosen_from = user
        self._enter(SessionState.SELECTING, t)
        return self._plan(selection, t, say, reachable=reachable)

    def _path_to(self, landmark: Landmark) -> SeatPath | None:
        """A path from the user to the seat, and which space guidance checks it in."""
        path = self.planner.path_to(self.grid(), self.user_pose(), landmark)
        if path is not None and path.optimistic != self._optimistic:
            self._optimistic = path.optimistic
            self._cspace = None
        return path

    def _follow(self, landmark: Landmark, path: SeatPath) -> None:
        goal = Goal(landmark.id, landmark.cls, (float(landmark.mean[0]),
                                                float(landmark.mean[1])))
        if self.goal is None or self.goal.landmark_id != goal.landmark_id:
            self.log.goals.append(goal)
        self.goal = goal
        plan = path.plan.plan
        self.log.waypoints = [np.asarray(w) for w in plan.waypoints]
        self.log.unpruned = [np.asarray(w) for w in plan.raw]
        self.log.tree = list(plan.tree)
        self.log.narrowest_m = path.plan.narrowest_m
        self.guidance = Guidance(plan.waypoints, landmark.mean,
                                 self.config.session.seat_radius(landmark.cls),
                                 self.config.navigation,
                                 cane_approach=path.plan.cane_approach)
        self._long_way.reset()   # a new path: its turns are decided afresh

    def _first_reachable(self, selection: Selection) -> tuple[Landmark, SeatPath] | None:
        """The best available seat that has a path from the user, with that path."""
        for seat in [s for s in selection.ranking if s.available]:
            landmark = self.slam.landmarks[self._scored[seat.id]]
            path = self._path_to(landmark)
            if path is not None:
                return landmark, path
        return None

    def _plan(self, selection: Selection, t: float, say: list[str], *,
              reachable: tuple[Landmark, SeatPath] | None = None) -> SessionOutput:
        """Plan to the best available seat that has a path, announce it, start."""
        self._enter(SessionState.PLANNING, t)
        reachable = reachable or self._first_reachable(selection)
        if reachable is None:
            self._enter(SessionState.NO_SEAT, t)
            say.append(Message.NO_PATH)
            return self._output(t, (0.0, 0.0), say=say)
        landmark, path = reachable
        self._follow(landmark, path)
        self.selector.reset()
        self._enter(SessionState.ANNOUNCING, t)
        if self.config.session.verbal_overview:
            say.append(path.plan.overview)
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
        self._enter(SessionState.EXPLORING if self._frontier is not None
                    else SessionState.GUIDING, t)
        self.log.start_t = self.log.start_t if self.log.start_t is not None else since
        return self._guide(t, say)

    def _guide(self, t: float, say: list[str]) -> SessionOutput:
        assert self.guidance is not None
        session = self.config.session
        if self.goal is not None and goal_taken(
                self.slam.live_landmarks(), self.goal.position, session.goal_taken_radius_m,
                self.config.social.min_observations):
            return self._seat_taken(t, say)
        if self.log.start_t is not None and t - self.log.start_t > session.navigation_timeout_s:
            self._enter(SessionState.TIMED_OUT, t)
            self.log.end_t = t
            say.append(Message.WALK_TIMED_OUT)
            return self._output(t, (0.0, 0.0), say=say)
        held = self._reactive_stop(t, say)
        if held is not None:
            return held
        if self.state is SessionState.GUIDING:
            self._rechoose(t, say)
        step = self.guidance.update(self.user_pose(), self.cspace(), self.turns.lead_m())
        if step.arrived:
            if self._frontier is not None:
                return self._start_look(t, say)
            closer = self._closer_approach(t)
            if closer is not None:
                return closer
            return self.arrive(t, say)
        if step.replan is not None:
            log.info("replanning at t=%.1f s: %s", t, step.replan.value)
            self.perception.forget_grid()
            if self._frontier is not None:
                return self._replan_trip(t, say)
            return self._replan(t, say)
        # The code from the error left once the codes already sent are acted on: it ends
        # early enough for the turn to stop on the waypoint.
        error = self.turns.anticipated_error(t, step.bearing_error)
        code = self.selector.update(error, self._turn_side(t, error))
        self.turns.sent(t, code.side, code.level)
        if self._stuck(t, code):
            # Told to walk, the body has not moved: something the map lacks is in the way
            # (below the camera's view, or the user pressed against a corner).
            log.info("t=%.1f s: no progress while told to walk: replanning", t)
            if self._frame is not None:
                self.perception.fuse(self._frame)
            body = self.user_pose()
            ahead = self.config.navigation.body_radius_m + self.config.session.bump_radius_m
            self.perception.bump((body[0] + ahead * math.cos(body[2]),
                                  body[1] + ahead * math.sin(body[2])))
            self._cspace = None
            return self._replan_trip(t, say) if self._frontier is not None \
                else self._replan(t, say)
        return self._output(t, intensities(code, self.config.haptics), code=code, say=say)

    def _rechoose(self, t: float, say: list[str]) -> None:
        """On the way, every ``session.rechoose_every_s``: the seats scored again on the map
        as it has grown, from where the choice was made; a seat better by the margin
        (``social.policy.better_seat``) with a path to it becomes the goal, and is said."""
        session = self.config.session
        if (self.goal is None or self._chosen_from is None
                or self.config.social.rechoose_margin is None
                or len(self.log.rechoices) >= session.max_rechoices
                or t - self._last_rechoose_t < session.rechoose_every_s):
            return
        self._last_rechoose_t = t
        body = self.user_pose()
        if math.hypot(self.goal.position[0] - body[0],
                      self.goal.position[1] - body[1]) < session.rechoose_min_goal_m:
            return
        current = self.goal.landmark_id
        selection = self._score(self.grid(), self._chosen_from)
        current_score = next((s.score for s in selection.ranking if s.id == f"L{current}"),
                             None)
        better = better_seat(selection, f"L{current}", self.config.social)
        if better is None or current_score is None or better.score is None:
            return
        landmark = self.slam.landmarks[self._scored[better.id]]
        path = self._path_to(landmark)
        if path is None:
            return
        log.info("t=%.1f s: a better seat on the way, L%d (%.2f) for L%d (%.2f)", t,
                 landmark.id, better.score, current, current_score)
        self.log.rechoices.append(Rechoice(t, current, landmark.id, current_score,
                                           better.score))
        self.log.selection = Selection(better.id, selection.ranking,
                                       "a better seat came into view on the way")
        self._follow(landmark, path)
        self.selector.reset()
        say.append(Message.BETTER_SEAT)
        if self.config.session.verbal_overview:
            say.append(path.plan.overview)

    def _turn_side(self, t: float, error: float) -> int | None:
        """The side to turn the long way round (``error``: the anticipated bearing error),
        for a turn from standing or walking (not one under way) whose short way's held cane
        comes onto more of what is mapped than the long way's; held while it is under way
        (``LongWayRound``)."""
        limit = self.config.navigation.turning.long_way_max_extra_deg
        if self._long_way.side is not None:
            return self._long_way.held(error, limit)
        if self.selector.code.level or limit <= 0:
            return None
        body = self.user_pose()
        # The anticipated error is from the heading the codes already sent will leave.
        heading = body[2] + self.turns.turn_to_come(t)
        side = roomier_turn_side(self.cspace(), np.array(body[:2]), heading, error,
                                 self.config.navigation.turn_sweep_reach_m, limit,
                                 self.config.navigation.turning.same_contact_deg)
        if side is not None:
            log.info("turning %.0f° the long way round (%s): the short way's held cane "
                     "comes onto more", 360 - abs(math.degrees(error)),
                     "left" if side > 0 else "right")
        self._long_way.side = side
        return side

    def _closer_approach(self, t: float) -> SessionOutput | None:
        """At the end of a walk planned to stop within the cane's reach only (the seat's
        surroundings were unseen when it was planned), once: a path on to within the arm's
        reach, if the map now has one (the cane may not reach the seat from there)."""
        assert self.guidance is not None and self.goal is not None
        if not self.guidance.cane_approach or self.goal.landmark_id in self._closer_tried:
            return None
        self._closer_tried.add(self.goal.landmark_id)
        landmark = self.slam.landmarks[self.slam.resolve(self.goal.landmark_id)]
        path = self._path_to(landmark)
        if path is None or path.plan.cane_approach:
            return None
        log.info("the seat's surroundings are seen now: on to within arm's reach")
        self._follow(landmark, path)
        return self._output(t, (0.0, 0.0))

    def _stuck(self, t: float, code: TurnCode) -> bool:
        """Whether the user, told to walk straight for ``navigation.stuck_s``, has moved less
        than ``navigation.stuck_progress_m``."""
        nav = self.config.navigation
        if code is not TurnCode.STRAIGHT:
            self._walk_check = None
            return False
        body = self.user_pose()
        if self._walk_check is None:
            self._walk_check = (t, body)
            return False
        since, there = self._walk_check
        if t - since < nav.stuck_s:
            return False
        self._walk_check = None
        return math.hypot(body[0] - there[0], body[1] - there[1]) < nav.stuck_progress_m

    def _reactive_stop(self, t: float, say: list[str]) -> SessionOutput | None:
        """Hold the user with the start/stop pattern while something the map did not have
        stands right ahead (``navigation.reactive``); once it has cleared for a moment, go
        on; if it stays, take it into the map and plan round it. None: walk on."""
        reactive = self.config.navigation.reactive
        frame = self._frame
        if not reactive.enabled or frame is None:
            return None
        ignore = None
        if self.goal is not None and self._frontier is None:
            # The seat walked to: its sides, first seen close up, are no one stepping in.
            ignore = (self.goal.position, self.config.session.seat_radius(self.goal.cls)
                      + self.config.navigation.seat_reach_m)
        blocked = self.perception.obstacle_ahead(frame, self.user_pose(), ignore) >= \
            reactive.min_points
        if blocked:
            self._clear_since = None
            if self._blocked_since is None:
                self._blocked_since = t
                self.log.reactive_stops.append(t)
                log.info("t=%.1f s: something ahead the map did not have: stop", t)
                say.append(Message.OBSTACLE_AHEAD)
            if t - self._blocked_since >= reactive.replan_after_s:
                self._blocked_since = None
                self.perception.fuse(frame)
                self._cspace = None
                say.append(Message.OBSTACLE_STAYS)
                self.turns.reset(t)
                return self._replan_trip(t, say) if self._frontier is not None \
                    else self._replan(t, say)
        elif self._blocked_since is not None:
            self._clear_since = self._clear_since if self._clear_since is not None else t
            if t - self._clear_since >= reactive.clear_s:
                self._blocked_since = self._clear_since = None
                self.turns.reset(t)   # the user stood: no code sent before counts
                return None
        else:
            return None
        assert self._blocked_since is not None
        duration = STOP_SEQUENCE.duration_ms or 1
        return self._output(t, STOP_SEQUENCE.at(int((t - self._blocked_since) * 1e3) % duration),
                            pattern=STOP_SEQUENCE, say=say)

    def arrive(self, t: float, say: list[str] | None = None) -> SessionOutput:
        """The seat is reached (by the map, or the source felt the cane touch it)."""
        say = say if say is not None else []
        self._enter(SessionState.ARRIVED, t)
        self.log.end_t = t
        self._sequence = (STOP_SEQUENCE, t)
        say.append(Message.ARRIVED)
        return self._output(t, STOP_SEQUENCE.at(0), pattern=STOP_SEQUENCE, say=say)

    def _replan(self, t: float, say: list[str]) -> SessionOutput:
        """A new path to the same seat, from where the user is, and guidance goes on; a new
        choice (announced, with the start sequence) only if that seat has no path now."""
        assert self.goal is not None
        self.log.replans.append(t)
        landmark = self.slam.landmarks[self.slam.resolve(self.goal.landmark_id)]
        path = self._path_to(landmark)
        if path is not None:
            self._follow(landmark, path)
            return self._output(t, (0.0, 0.0), say=say)
        self._excluded.add(landmark.id)
        selection = self._score(self.grid(), self.user_pose())
        self.log.selection = selection
        return self._plan(selection, t, say)

    # --- exploration ------------------------------------------------------------------------
    def _may_explore(self) -> bool:
        """Exploring is on and trips are left."""
        explore = self.config.navigation.explore
        return explore.enabled and len(self.log.explorations) < explore.max_trips

    def _next_trip(self, grid: GridMap, user: Pose2, t: float, min_gain_m2: float
                   ) -> tuple[Frontier, SeatPath] | None:
        """The frontier to walk to and the path there, when time is left and a frontier
        revealing at least ``min_gain_m2`` has a path; else None (settle as the paper)."""
        explore = self.config.navigation.explore.model_copy(
            update={"min_gain_m2": min_gain_m2})
        assert self._t0 is not None
        speed = self.config.navigation.assumed_walking_speed_m_s
        left_s = self.config.session.navigation_timeout_s - (t - self._t0)
        # Rays pass the tables mapped (a walk round one shows what is behind it), not walls,
        # and not seats: a couch's landmark sits by the wall it stands against, and clearing
        # round it opened the wall onto the unseen space outside (lounge venues).
        tables = [(float(lm.mean[0]), float(lm.mean[1]))
                  for lm in self.slam.live_landmarks()
                  if lm.role == ClassRole.SUCCESS.value
                  and lm.observations >= self.config.social.min_observations]
        for frontier in frontiers(grid, user[:2], self.config.navigation.body_radius_m,
                                  explore, tables):
            # There, a look around, and back as far again: within the cut-off, with room to
            # spare for the walk to the seat.
            needed = 2 * frontier.distance_m / speed + self.config.social.scan_timeout_s
            if needed + explore.reserve_s > left_s:
                continue
            path = self.planner.path_to_point(grid, user, frontier.goal)
            if path is not None:
                return frontier, path
        return None

    def _explore(self, frontier: Frontier, path: SeatPath, t: float, say: list[str]
                 ) -> SessionOutput:
        """Lead the user to the frontier (the reason was said by the caller)."""
        log.info("t=%.1f s: walking %.1f m to look past a frontier at (%.1f, %.1f), "
                 "%.1f m² unseen", t, frontier.distance_m, *frontier.goal, frontier.gain_m2)
        self.log.scan_end_t = self.log.scan_end_t or t
        self.log.explorations.append(Exploration(
            t, frontier.goal, frontier.gain_m2, frontier.distance_m,
            [np.asarray(w) for w in path.plan.plan.waypoints]))
        self._frontier = frontier
        self._lead(path, frontier.goal)
        self.selector.reset()
        self._enter(SessionState.START, t)
        self._sequence = (START_SEQUENCE, t)
        return self._output(t, START_SEQUENCE.at(0), pattern=START_SEQUENCE, say=say)

    def _lead(self, path: SeatPath, goal: tuple[float, float]) -> None:
        """Guidance to a point (no seat there: arrival within the arm's reach of it)."""
        if path.optimistic != self._optimistic:
            self._optimistic = path.optimistic
            self._cspace = None
        self.guidance = Guidance(path.plan.plan.waypoints, np.array(goal), 0.0,
                                 self.config.navigation)
        self._long_way.reset()

    def _replan_trip(self, t: float, say: list[str]) -> SessionOutput:
        """The way to the frontier is blocked or lost: a new one, else look from here."""
        assert self._frontier is not None
        self.log.replans.append(t)
        path = self.planner.path_to_point(self.grid(), self.user_pose(), self._frontier.goal)
        if path is None:
            return self._start_look(t, say)
        self._lead(path, self._frontier.goal)
        return self._output(t, (0.0, 0.0), say=say)

    def _start_look(self, t: float, say: list[str]) -> SessionOutput:
        """At the frontier: the handle leads a slow turn in place, and the scan goes on."""
        self._frontier = None
        self.guidance = None
        self.log.explorations[-1].looked_t = t
        body = self.user_pose()
        self.log.explorations[-1].looked_from = (float(body[0]), float(body[1]))
        self._scan_t0 = t
        self._turned, self._look_yaw = 0.0, self.pose()[2]
        self._last_select_t = t   # a first choice after a second of looking, not at once
        self._enter(SessionState.LOOKING, t)
        say.append(Message.LOOK_AROUND)
        return self._scan_on(t, say)

    def _turned_round(self, elapsed_s: float) -> bool:
        """Whether the scan going on has turned all the way round (or timed out): before,
        what lies behind the user is unseen, not worth a walk."""
        explore = self.config.navigation.explore
        return self._turned >= math.radians(explore.look_turn_deg) \
            or elapsed_s >= self.config.social.scan_timeout_s

    def _scan_on(self, t: float, say: list[str]) -> SessionOutput:
        """The scan goes on: the user turns by themselves at the start (the paper's scan),
        led by the handle at a frontier; after either, the motors are still."""
        if self.state is SessionState.LOOKING:
            return self._output(t, intensities(_LOOK_CODE, self.config.haptics),
                                code=_LOOK_CODE, say=say)
        return self._output(t, (0.0, 0.0), say=say)

    def _score(self, grid: GridMap, user: Pose2) -> Selection:
        """The seats ranked on the map as it stands, without those this session gave up on.
        Once the user has walked further to look, from where they scanned first: the choice
        is the one made at the door, with more of the venue known."""
        self.slam.merge_all()
        objects = map_objects(self.slam.live_landmarks(), self.config.social.min_observations)
        self._scored = {obj.id: landmark.id for landmark, obj in objects}
        kept = [obj for landmark, obj in objects
                if not (obj.kind is ClassRole.SEAT and landmark.id in self._excluded)]
        if self.log.explorations and self._entrance is not None:
            user = self._entrance
        self.last_selection = score_seats(grid, kept, user, self.config.social)
        return self.last_selection

    def scored_landmark(self, score_id: str) -> int | None:
        """The landmark a scored object (``L<id>``) stands for."""
        return self._scored.get(score_id)

    def _seat_taken(self, t: float, say: list[str]) -> SessionOutput:
        assert self.goal is not None
        self._enter(SessionState.SEAT_TAKEN, t)
        self._excluded.add(self.goal.landmark_id)
        selection = self._score(self.grid(), self.user_pose())
        self.log.selection = selection
        if selection.chosen is None:
            self._enter(SessionState.NO_SEAT, t)
            say.append(Message.SEAT_TAKEN_NONE_LEFT)
            return self._output(t, (0.0, 0.0), say=say)
        say.append(Message.SEAT_TAKEN_NEXT)
        return self._plan(selection, t, say)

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
        if state in _WALKING and self.state not in _WALKING:
            self.turns.reset(t)   # the user stood until now: no code sent before counts
        if not self.log.states or self.log.states[-1][1] != state.value:
            self.log.states.append((t, state.value))
            log.info("t=%.1f s: %s", t, state.value)
        self.state = state

    def _output(self, t: float, motors: tuple[float, float], *, code: TurnCode | None = None,
                pattern: Pattern | None = None, say: list[str] | None = None) -> SessionOutput:
        said = tuple(str(sentence) for sentence in say or ())
        self.log.said.extend((t, sentence) for sentence in said)
        return SessionOutput(self.state, motors, code, pattern, said)

    @property
    def done(self) -> bool:
        return self.state in FINAL_STATES and self._sequence is None
