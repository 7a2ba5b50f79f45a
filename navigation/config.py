"""Typed configuration of planning and guidance, every default in one place."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from seatcane_common.config_base import FrozenModel


class PlannerKind(StrEnum):
    # Dijkstra over the configuration space's cells with a clearance-weighted cost
    # (``navigation.clearance``): the only one of these that keeps a comfortable clearance.
    CLEARANCE = "clearance"
    RRT_STAR = "rrtstar"
    INFORMED_RRT_STAR = "informed_rrtstar"
    BIT_STAR = "bitstar"

class ExploreConfig(FrozenModel):
    """Walking further to look when the seats in view are poor (``navigation.frontiers``;
    the session decides when, ``social.policy.wants_to_look_further``)."""

    # Off: the paper's behaviour (scan in place, then go to the best seat seen).
    enabled: bool = True
    # A stretch of frontier shorter than this is a gap between chair legs, not a way on.
    min_frontier_cells: int = Field(8, ge=1)
    # The user stands within this of the frontier to look past it (the body cannot stand on
    # it: unseen space is an obstacle to the body's clearance).
    look_from_m: float = Field(1.0, gt=0.0)
    # The detector's objects are placed out to this range (``semantics.projection``).
    view_range_m: float = Field(5.0, gt=0.0)
    rays: int = Field(72, ge=8)
    # Gaps this many cells wide in a mapped wall are closed before the rays are cast.
    wall_gap_cells: int = Field(2, ge=0)
    # Rays pass through a mapped table this far round its landmark (a café table's
    # half-diagonal).
    see_through_radius_m: float = Field(0.6, gt=0.0)
    # Less unseen floor than this in view of a frontier is not worth the walk (a chair's
    # shadow is ~0.5 m², a table's ~1.5 m²).
    min_gain_m2: float = Field(3.0, ge=0.0)
    # With a good seat in view, a walk further only while this much of the venue is unseen:
    # inside the hull of what was seen (``frontiers.unseen_interior_m2``; the far side of a
    # café or a classroom, 10–30 m² after the first scan, where the seats along its back
    # wall are, not the shadows behind a room's furniture, 2–3 m²), or in view of one
    # frontier onto open space (the far end of a hall, outside all that was seen).
    unseen_venue_m2: float = Field(8.0, ge=0.0)
    # No frontier farther than this walk (the way back counts against the 2.5 min too), and
    # none nearer than this: unseen space at the user's feet after a full turn is the
    # camera's blind zone (to ~0.6 m: a wall right beside the user is mapped with holes),
    # which a step reveals no better.
    max_distance_m: float = Field(10.0, gt=0.0)
    min_distance_m: float = Field(1.0, ge=0.0)
    # The turn in place made at the frontier costs as much as walking this far.
    turn_allowance_m: float = Field(1.5, ge=0.0)
    # Start from the nearest cell the body fits in within this, as the planner does.
    start_snap_m: float = Field(0.6, gt=0.0)
    # Walks to a frontier per session.
    max_trips: int = Field(3, ge=0)
    # Explore only while this much of the 2.5 min cut-off would be left after the walk there,
    # the look around and the walk back (at the assumed walking speed).
    reserve_s: float = Field(20.0, ge=0.0)
    # A scan (the first, or a look round at a frontier) is over once it has turned this far
    # (a full turn, less the camera's field of view's overlap) or timed out: only then is a
    # walk further decided on.
    look_turn_deg: float = Field(360.0, gt=0.0)


class TurningConfig(FrozenModel):
    """Turn codes fitted to the user's reactions (``navigation.turning``)."""

    # Off: the code follows the bearing error as it is (the paper's).
    enabled: bool = True
    # Before any response is seen: a slow reaction (PERF.md 6d: 0.2–1 s; the heading turning
    # in place is averaged over 0.15 s only, ``session.standing_heading_window_s``), on the
    # slow side because a turn stopped early only pauses while one stopped late swings the
    # cane past the mark; and a hard code's full-speed turn and a soft one's half.
    prior_delay_s: float = Field(0.9, ge=0.0, le=3.0)
    prior_hard_rate_deg_s: float = Field(60.0, gt=0.0)
    prior_soft_rate_deg_s: float = Field(30.0, gt=0.0)
    # The heading's rate is measured over this window (the odometry's yaw is noisy frame to
    # frame).
    rate_window_s: float = Field(0.2, gt=0.0)
    # A measured rate moves the estimate by this share (a few turns settle it).
    rate_smoothing: float = Field(0.1, gt=0.0, le=1.0)
    # The delay is the median of this many responses seen (one odd response does not move
    # it), and a response later than max_delay_s is none (the user paused).
    delay_samples: int = Field(5, ge=1)
    max_delay_s: float = Field(2.5, gt=0.0)
    history_s: float = Field(4.0, gt=0.0)   # codes and headings kept this long
    # Walking: the body moves faster than this (a turn in place shuffles a few cm/s); its
    # speed before any is measured is a guided gait's (PERF.md 6a).
    walking_m_s: float = Field(0.15, gt=0.0)
    prior_walking_speed_m_s: float = Field(0.7, gt=0.0)
    # From a turn code given while walking to the body standing, before any is seen: the
    # reaction alone (the position is not averaged as the heading is).
    prior_stop_delay_s: float = Field(0.5, ge=0.0, le=3.0)
    # A turn code, once on, ends when the error anticipated is within this (the code's own
    # hysteresis would leave it at 10°: with the turn still to come known, it can aim at
    # the waypoint itself).
    stop_within_deg: float = Field(3.0, gt=0.0)
    # A turn in place sweeps the held cane round (``NavConfig.turn_sweep_reach_m``): where
    # the short way's comes onto more things than the long way's, the user is turned the
    # long way, when that turns at most this much more (120°: turns of 120° or more, none
    # past 240°, 3 s at 80°/s: a long turn a user told "left" still follows; 0: always the
    # short way, the paper's).
    long_way_max_extra_deg: float = Field(120.0, ge=0.0, le=360.0)
    # Which way is roomier counts the things the held cane comes onto; one it leaves and
    # comes back onto within this much of the turn is the same contact still going on (the
    # two walls of a corner the tip slides round, 0.7 s at 60°/s), not a second: a user set
    # down beside a wall who turns away along it, round the corner and on, touches the wall
    # once — less than the box the short way sweeps.
    same_contact_deg: float = Field(40.0, ge=0.0, le=360.0)

class ReactiveConfig(FrozenModel):
    """The reactive stop (``navigation.reactive``): something the map did not have, right
    ahead of the walking user, in the latest depth frame."""

    enabled: bool = True
    # The corridor checked: this far beyond the body's front, the body's width. Not 0.5 m:
    # the cane's camera, pitched down, sees the floor from 0.6–0.8 m ahead of the body
    # (room 2's frames), so half a metre would see nothing; a metre is about the cane's tip
    # (1.1 m from the body's centre), where the user is stopped before the cane strikes.
    ahead_m: float = Field(1.0, gt=0.0)
    # An obstacle's height band (the grid's: above the floor's noise, below a door frame).
    min_height_m: float = Field(0.1, ge=0.0)
    max_height_m: float = Field(1.9, gt=0.0)
    # Fewer points than this is depth noise (the grid's stride 4 leaves ~40 points on a
    # person's legs at 0.8 m).
    min_points: int = Field(15, ge=1)
    map_margin_cells: int = Field(2, ge=1)   # the map's own obstacles, grown (its edges)
    # Clear for this long: the user goes on; blocked this long: the frame goes into the map
    # and the path is planned round it.
    clear_s: float = Field(0.5, ge=0.0)
    replan_after_s: float = Field(3.0, gt=0.0)


class NavConfig(FrozenModel):
    """Configuration space, planner, approach point and guidance."""

    # The user's body plus the cane's sweep: obstacles are inflated by this (m).
    body_radius_m: float = Field(0.35, gt=0.0, le=2.0)
    unknown_is_obstacle: bool = True   # never plan through space the camera has not seen
    # ... but for pockets of it up to this size seen round on every side (the floor in a low
    # box's shadow: room 2's box hid 0.8 m² from the start, and five of six walks went round
    # the far side of the room past three obstacles instead); 0: none.
    walkable_pocket_m2: float = Field(1.5, ge=0.0)
    # The clearance-weighted grid path is the default: OMPL's planners here minimise length
    # only (its Python bindings lack the clearance objectives), and length alone pulls every
    # segment against the corners passed, where the swept cane touches them. Of OMPL's,
    # BIT* gave the shortest paths at a 0.15 s budget (winding course 1.009× the shortest
    # against RRT*'s 1.018×, experiments/bench/bench_nav.py); RRT*, the paper's planner, is
    # one setting away.
    planner: PlannerKind = PlannerKind.CLEARANCE
    # The clearance-weighted cost: a metre walked at the body's limit costs 1 + this, at the
    # comfortable clearance or more 1 (so a detour of up to this many metres per metre of
    # brushing past an obstacle is taken).
    clearance_weight: float = Field(4.0, ge=0.0)
    time_budget_s: float = Field(0.15, gt=0.0, le=30.0)
    max_iterations: int | None = Field(None, ge=1)  # with a seed: reproducible plans
    seed: int = 1
    # The approach point lies within this of the seat's edge, so that the cane, swept from
    # there, touches the seat; guidance declares arrival within it. (The cane's full reach,
    # hand to tip, is ``seatcane_common.cane.CaneGeometry.tip_reach_m``.)
    seat_reach_m: float = Field(0.6, gt=0.0)
    # Where no approach point lies that close (a chair tucked in between a desk's end and a
    # seated person, as in the real TUM office), one within this of the seat's edge: the
    # user stops there and the cane, swept, finds the seat (the cane's reach, hand to tip,
    # ``CaneGeometry.tip_reach_m``). None: such a seat has no path.
    cane_reach_m: float | None = Field(1.1, gt=0.0)
    # The clearance a cane user walks comfortably with, from the user's centre line: the
    # cane's sweep half-width (0.25–0.33 m, anchors/CANE.md; the simulated ±15° at 1.1 m
    # ahead: 0.29 m) and about 0.2 m for the veer between two codes.
    # A path that must pass closer is announced ("… with a narrow passage").
    comfortable_clearance_m: float = Field(0.5, gt=0.0)
    # The last stretch comes straight at the seat's front: when the path would come in
    # more than this off the seat's approach line, it first goes to a point this far out
    # on that line (0: no lead-in).
    approach_lead_in_m: float = Field(0.6, ge=0.0)
    approach_straight_deg: float = Field(30.0, ge=0.0, le=180.0)
    # A turn in place sweeps the cane, held ahead, round to this reach (hand to tip,
    # ``CaneGeometry.tip_reach_m``, on from the hand 0.3 m ahead of the body): each turn is
    # slid up to turn_slide_m along the path to where the cane touches least (0: turns
    # where pruning left them) — that sweep, and the walking cane's past the turn on the
    # way in: a fan from the body out to the tip this far to each side (at the tip ±0.48 m:
    # the simulated ±15° about the hand, 0.29 m, the hand 0.12 m right of the centre line,
    # and the veer; 0: not counted).
    turn_sweep_reach_m: float = Field(1.1, gt=0.0)
    turn_slide_m: float = Field(0.6, ge=0.0)
    walk_sweep_half_angle_deg: float = Field(20.0, ge=0.0, le=90.0)
    waypoint_radius_m: float = Field(0.3, gt=0.0)   # a waypoint is reached within this
    # Told to walk straight this long, the body moved less than this: stuck against
    # something the map lacks; the frame goes into the map and the path is planned again.
    stuck_s: float = Field(3.0, gt=0.0)
    stuck_progress_m: float = Field(0.2, gt=0.0)
    # The user is steered at a point this far on along the segment walked (not at its end):
    # a veer is corrected back onto the line. (0: at the waypoint, as the paper.)
    lookahead_m: float = Field(1.0, ge=0.0)
    off_path_m: float = Field(0.6, gt=0.0)          # farther off the path: replan
    # The time to go assumes a guided gait (PERF.md 6a); the user's own speed is unknown.
    assumed_walking_speed_m_s: float = Field(0.7, gt=0.0)
    explore: ExploreConfig = Field(default_factory=ExploreConfig)
    turning: TurningConfig = Field(default_factory=TurningConfig)
    reactive: ReactiveConfig = Field(default_factory=ReactiveConfig)
