"""Typed configuration of planning and guidance, every default in one place."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from seatcane_common.config_base import FrozenModel


class PlannerKind(StrEnum):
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
    # With a good seat in view, a walk further only where this much is unseen: much of the
    # venue (the far half of a café, where the seats along its back wall are), not a corner.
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



class NavConfig(FrozenModel):
    """Configuration space, planner, approach point and guidance."""

    # The user's body plus the cane's sweep: obstacles are inflated by this (m).
    body_radius_m: float = Field(0.35, gt=0.0, le=2.0)
    unknown_is_obstacle: bool = True   # never plan through space the camera has not seen
    # BIT* is the default: at the same 0.15 s budget it gave the shortest paths of the three
    # (winding course 1.009× the shortest against RRT*'s 1.018×; café 1.120× against 1.128×,
    # experiments/bench/bench_nav.py). RRT*, the paper's planner, stays one setting away.
    planner: PlannerKind = PlannerKind.BIT_STAR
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
    # The clearance a cane user walks comfortably with: the cane's sweep half-width (±22° at
    # 1.1 m ahead: 0.41 m, anchors/CANE.md) and 0.1 m to spare, from the user's centre line.
    # A path that must pass closer is announced ("… with a narrow passage").
    comfortable_clearance_m: float = Field(0.5, gt=0.0)
    waypoint_radius_m: float = Field(0.3, gt=0.0)   # a waypoint is reached within this
    off_path_m: float = Field(0.6, gt=0.0)          # farther off the path: replan
    # The time to go assumes a guided gait (PERF.md 6a); the user's own speed is unknown.
    assumed_walking_speed_m_s: float = Field(0.7, gt=0.0)
    explore: ExploreConfig = Field(default_factory=ExploreConfig)
