"""Typed configuration of planning and guidance, every default in one place."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from seatcane_common.config_base import FrozenModel


class PlannerKind(StrEnum):
    RRT_STAR = "rrtstar"
    INFORMED_RRT_STAR = "informed_rrtstar"
    BIT_STAR = "bitstar"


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
