"""A simulated blind walking user who follows the paper's five haptic codes.

The user feels two motors under the thumb. Vibration on one side means "turn in place that
way" — at full speed for a hard (full-intensity) code, at half for a soft one; no vibration
means "walk straight ahead"; both motors together (the start/stop sequence) mean "stand and
wait". The user reacts after a delay, walks at their own speed and veers (heading noise), as a
blindfolded walker does. Every contact of the body or the cane with an object, a wall, a person
or a drop-off is recorded — the collisions of the paper's Fig. 7 — and the user stops when the
cane touches the goal seat ("FOUND").

The user knows nothing of the haptic protocol: it is driven by motor intensities in [0, 1].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from sim.config import UserConfig
from sim.errors import SimError
from sim.kinematics import CaneMount, CaneState, Pose2
from sim.venues.model import Venue

WALL_ID = "wall"
# Both motors felt within this time: the user is in the start/stop sequence and stands still
# (the sequence's pauses are 750 ms long).
_SEQUENCE_HOLD_S = 0.9


class Activity(StrEnum):
    """What the user was doing at a contact."""

    STANDING = "standing"
    TURNING = "turning"            # in place, on a turn code
    WALKING = "walking"


@dataclass(frozen=True)
class Contact:
    """The body or the cane touched something."""

    t: float
    object_id: str        # venue object id, "wall", or "drop:<id>"
    part: str             # "body" or "cane"
    position: tuple[float, float]
    activity: Activity = Activity.STANDING
    walked_m: float = 0.0  # how far the user had walked by then (0: before the first step)


class Phase(StrEnum):
    """Where in the walk a contact came."""

    FIRST_TURN = "first_turn"   # turning in place before the first step: onto the path
    TURNING = "turning"         # turning in place, later
    WALKING = "walking"
    STANDING = "standing"


def contact_phase(contact: Contact) -> Phase:
    """The phase of the walk a contact came in (a turn in place before any step is the
    turn onto the path from where the scan left the user)."""
    if contact.activity is Activity.WALKING:
        return Phase.WALKING
    if contact.activity is Activity.TURNING:
        return Phase.FIRST_TURN if contact.walked_m == 0.0 else Phase.TURNING
    return Phase.STANDING


def obstacles_by_phase(contacts: list[Contact]) -> dict[str, int]:
    """Each obstacle touched counted once, in the phase of its first contact (the phases
    sum to the obstacles touched, Fig. 7's count)."""
    first: dict[str, Contact] = {}
    for contact in sorted(contacts, key=lambda c: c.t):
        first.setdefault(contact.object_id, contact)
    counts = {str(phase): 0 for phase in Phase}
    for contact in first.values():
        counts[str(contact_phase(contact))] += 1
    return counts


@dataclass
class _Command:
    t: float
    left: float
    right: float
    wait: bool = False  # not a vibration: the user stands and waits for the first code


@dataclass
class WalkState:
    """Where the user is and what they are doing."""

    t: float
    pose: Pose2
    cane: CaneState = field(default_factory=CaneState)
    walking: bool = False
    distance_m: float = 0.0
    activity: Activity = Activity.STANDING


class SimulatedUser:
    """Walks a venue following motor intensities; records contacts; stops at the goal."""

    def __init__(self, venue: Venue, start: Pose2, config: UserConfig | None = None,
                 rng: np.random.Generator | None = None, mount: CaneMount | None = None,
                 goal_id: str | None = None, t0: float = 0.0) -> None:
        self.venue = venue
        self.config = config or UserConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.mount = mount or CaneMount()
        self.goal_id = goal_id
        self.state = WalkState(t=t0, pose=start)
        self.contacts: list[Contact] = []
        self.reached = False
        self.reached_t: float | None = None
        self._commands: deque[_Command] = deque([_Command(-math.inf, 0.0, 0.0)])
        self._guided = False
        self._last_both_t = -math.inf
        self._sweep_phase = float(self.rng.uniform(0, 2 * math.pi))
        self._walk_time = 0.0
        self._last_contact_t: dict[str, float] = {}
        self._build_obstacles()
        # The cane already resting against something where the scan left the user (a wall
        # a metre ahead) is felt before the walk begins: a touch is a contact that starts
        # during the walk, so one in place from the start counts only once it has let go and
        # touched again.
        for object_id in self._cane_touching(CaneState())[1]:  # held ahead, as standing
            self._last_contact_t[object_id] = t0

    # --- obstacles ------------------------------------------------------------------------

    def _build_obstacles(self) -> None:
        ids: list[str] = []
        shapes = []
        for obj in self.venue.objects:
            # Things on the floor, and seated persons (their legs reach past the seat).
            if obj.parent is None or obj.spec.shape.value == "person":
                ids.append(obj.id)
                shapes.append(obj.footprint())
        for drop in self.venue.drops:
            ids.append(f"drop:{drop.id}")
            shapes.append(drop.shape())
        self._obstacle_ids = ids
        self._obstacles = np.array(shapes, dtype=object)
        shapely.prepare(self._obstacles)
        self._walls = self.venue.outline().exterior
        shapely.prepare(self._walls)
        self._inside = self.venue.outline()

    def set_venue(self, venue: Venue) -> None:
        """The venue changed around the user (someone sat down): new obstacles."""
        self.venue = venue
        self._build_obstacles()

    # --- input ----------------------------------------------------------------------------

    def start_guidance(self) -> None:
        """From now on the user follows the codes felt after this call.

        What was felt before is forgotten: the user stands until the first new code reaches
        them.
        """
        self._guided = True
        self._commands = deque([_Command(-math.inf, 0.0, 0.0, wait=True)])
        self._last_both_t = -math.inf

    def stop_guidance(self) -> None:
        self._guided = False

    def feel(self, t: float, left: float, right: float) -> None:
        """The motors change to these intensities (0–1) at time t."""
        if not (math.isfinite(t) and math.isfinite(left) and math.isfinite(right)):
            raise SimError(f"motor command must be finite, got t={t}, left={left}, "
                           f"right={right}")
        self._commands.append(_Command(t, float(np.clip(left, 0, 1)), float(np.clip(right, 0, 1))))

    def _perceived(self, t: float) -> _Command:
        """The command the user acts on at time t: the last one felt a reaction delay ago."""
        cutoff = t - self.config.reaction_delay_s
        while len(self._commands) > 1 and self._commands[1].t <= cutoff:
            self._commands.popleft()
        return self._commands[0]

    # --- motion ---------------------------------------------------------------------------

    @property
    def pose(self) -> Pose2:
        return self.state.pose

    def camera_pose(self) -> np.ndarray:
        return self.mount.camera_pose(self.state.pose, self.state.cane)

    def advance(self, duration: float) -> None:
        """Integrate the walk for ``duration`` seconds."""
        end = self.state.t + duration
        while self.state.t < end - 1e-12 and not self.reached:
            self._step(min(self.config.step_s, end - self.state.t))
        if self.reached:
            self.state.t = max(self.state.t, end)

    def _step(self, dt: float) -> None:
        cfg = self.config
        state = self.state
        t = state.t + dt
        command = self._perceived(t)
        x, y, yaw = state.pose
        state.walking = False
        state.activity = Activity.STANDING
        if command.left > 0 and command.right > 0:
            self._last_both_t = t
        if not self._guided or command.wait or t - self._last_both_t < _SEQUENCE_HOLD_S:
            pass  # standing: waiting to be guided or feeling the start/stop sequence
        elif command.left > command.right:
            state.activity = Activity.TURNING
            yaw += math.radians(cfg.turn_rate_deg_s) * command.left * dt
        elif command.right > command.left:
            state.activity = Activity.TURNING
            yaw -= math.radians(cfg.turn_rate_deg_s) * command.right * dt
        else:
            state.walking = True
            state.activity = Activity.WALKING
            yaw += math.radians(cfg.heading_noise_deg_per_sqrt_s) * math.sqrt(dt) * float(
                self.rng.standard_normal())
            step = cfg.walking_speed_m_s * dt
            nx, ny = x + step * math.cos(yaw), y + step * math.sin(yaw)
            blocker = self._body_blocker(nx, ny)
            if blocker is None:
                x, y = nx, ny
                state.distance_m += step
            else:
                self._touch(t, blocker, "body", (nx, ny))
        yaw = math.remainder(yaw, 2 * math.pi)
        if state.walking:
            self._walk_time += dt
            cane = self.mount.walking_cane(self._walk_time, self._sweep_phase)
        else:
            cane = self.mount.scanning_cane(t, self._sweep_phase)
            cane = CaneState(0.0, cane.pitch, cane.roll)  # held still, pointing ahead
        state.pose = (x, y, yaw)
        state.cane = cane
        state.t = t
        self._cane_contacts(t)

    def _body_blocker(self, x: float, y: float) -> str | None:
        radius = self.config.body_radius_m
        body = Point(x, y)
        if not self._inside.contains(body) or shapely.distance(self._walls, body) < radius:
            return WALL_ID
        if len(self._obstacles) == 0:
            return None
        near = shapely.dwithin(self._obstacles, body, radius)
        if near.any():
            return self._obstacle_ids[int(np.flatnonzero(near)[0])]
        return None

    def _cane_touching(self, cane_state: CaneState) -> tuple[tuple[float, float], list[str]]:
        """Where the cane, held so, has its tip, and what it touches: walls and obstacles,
        by id."""
        hand = self.mount.hand_position(self.state.pose)
        tip = self.mount.cane_tip(self.state.pose, cane_state)
        cane = LineString([(hand[0], hand[1]), tip])
        touching = [WALL_ID] if shapely.intersects(self._walls, cane) else []
        if len(self._obstacles):
            touching += [self._obstacle_ids[int(index)]
                         for index in np.flatnonzero(shapely.intersects(self._obstacles, cane))]
        return tip, touching

    def _cane_contacts(self, t: float) -> None:
        tip, touching = self._cane_touching(self.state.cane)
        for object_id in touching:
            self._touch(t, object_id, "cane", tip)

    def _touch(self, t: float, object_id: str, part: str, position: tuple[float, float]) -> None:
        if object_id == self.goal_id:
            if self._guided and not self.reached:
                self.reached = True
                self.reached_t = t
            return
        last = self._last_contact_t.get(object_id, -math.inf)
        self._last_contact_t[object_id] = t
        if t - last <= self.config.contact_debounce_s:
            return  # the same contact, still going on
        self.contacts.append(Contact(t, object_id, part, (float(position[0]),
                                                           float(position[1])),
                                     self.state.activity, round(self.state.distance_m, 3)))

    @property
    def collisions(self) -> int:
        """Contacts with anything but the goal (the paper's Fig. 7 count)."""
        return len(self.contacts)
