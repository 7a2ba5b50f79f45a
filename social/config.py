"""Typed configuration of goal selection, every default in one place."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from seatcane_common.config_base import FrozenModel


class WindowMode(StrEnum):
    """Which windows of rays Algorithm 1 counts."""

    PAPER = "paper"        # i = 0 … n_rays − window_size, as printed
    CIRCULAR = "circular"  # every start ray, wrapping past the last ray


class PolicyKind(StrEnum):
    PAPER = "paper"        # score threshold or time-out
    COVERAGE = "coverage"  # also require the surroundings to have been seen


class AnchorConfig(FrozenModel):
    """Algorithm 1's parameters (the paper names them, not their values)."""

    n_rays: int = Field(72, ge=4)              # 5° apart
    window_size: int = Field(9, ge=1)          # 45°: a wall beside a chair fills a window
    ignore_radius_m: float = Field(0.35, ge=0)  # past the chair's own footprint (0.32 m)
    # A mapped seat's own cells reach further: the grid marks a cell occupied for any point
    # in it (half a 5 cm cell past the surface on average, a whole one at worst), and the
    # landmark's mean sits 5–15 cm from the blob the grid holds of it. Its rays begin this
    # much further out. On the map at the choice of café trial r1 and lounge trial r6, its
    # own cells 0.35–0.45 m from the mean made 20–35 of a free-standing chair's 72 rays
    # hit (the ground truth's 5–13); with 0.1 more, the mapped wall counters' mean error
    # against the truth's went from 10.6 to 6.2 and 9.7 to 5.7 windows, and the lounge's
    # armchair no longer outscored the couch against the wall. A seat of the ground truth
    # (no position covariance) keeps ``ignore_radius_m``.
    mapped_seat_margin_m: float = Field(0.1, ge=0)
    ray_cast_radius_m: float = Field(1.2, gt=0)  # "anchored to" means within arm's length
    wall_threshold: float = Field(0.6, ge=0, lt=1)  # a window counts above this hit fraction
    window: WindowMode = WindowMode.PAPER
    # Ray 0 points where a seat faces (Algorithm 1's windows do not wrap: a wall across
    # ray 0 is seen by fewer of them). A mapped seat has no orientation; it faces the table
    # whose centre is within this (a café's chairs stand 0.73 m from theirs, a lounge's
    # armchairs 0.9 m, a classroom's 0.63 m), else its open side on the grid (away from the
    # wall or the row it stands in), else towards the user. With the world's x axis for
    # every mapped seat, as before, the counters turned with the start's heading, and the
    # truth's, which face, were not what the map's were.
    facing_table_m: float = Field(0.95, gt=0)


class ProximityConfig(FrozenModel):
    """Eq. 1 with Table I's constants."""

    c_convenience: float = 1.0
    c_intimacy: float = -6.0
    c_occupied: float = -1.0
    c_success: float = 1.0
    # 1/d and 1/d² blow up at d = 0: distances are floored at a body's radius.
    min_distance_m: float = Field(0.3, gt=0)


class CoverageConfig(FrozenModel):
    """How much of the surroundings the scan has seen (``social.policy.coverage``)."""

    radius_m: float = Field(3.0, gt=0)     # the surroundings: this far around the user
    sectors: int = Field(72, ge=4)         # bearing sectors around the user (5° each)
    # The share of a sector's samples that must be known for the sector to count as seen.
    known_share: float = Field(0.5, gt=0, le=1)
    # Sectors are sampled from this range out (the camera's blind zone, to ~0.6 m, is unknown
    # in a real map and is outvoted by the rest of the sector).
    min_range_m: float = Field(0.3, ge=0)


class SocialConfig(FrozenModel):
    anchor: AnchorConfig = Field(default_factory=AnchorConfig)
    proximity: ProximityConfig = Field(default_factory=ProximityConfig)
    anchor_weight: float = Field(1.0, ge=0)     # the paper sums the two normalised scores 1:1
    proximity_weight: float = Field(1.0, ge=0)
    min_score: float = 0.0                      # a candidate below this is not acceptable
    # Availability: a person or a belonging within this of a seat's centre sits on it.
    taken_radius_m: float = Field(0.35, gt=0)
    # A mapped person's cells (within this of their position) are not anchors.
    person_radius_m: float = Field(0.4, gt=0)
    max_position_sigma_m: float = Field(0.25, gt=0)  # too uncertain to walk to
    # Larger seats are larger targets, and their centre, seen from a part of them, is less
    # certain: a couch 0.4 m off is still the couch (in the lounge venues, couches stayed
    # "too uncertain" when the scan chose).
    max_position_sigma_by_class_m: dict[str, float] = Field(
        default_factory=lambda: {"couch": 0.5, "bench": 0.4})
    min_observations: int = Field(3, ge=1)
    # A seat is chosen only once seen this often, more than a landmark needs to exist: a
    # detector's repeated mistake confirms one at 3 (room 3, choice trial r0: three false
    # "chair" boxes on the wall by the start within 2 s became a chair in the wall, 1.5 m
    # from the user, and it was chosen), while a real chair in view through a scan is seen
    # 20 times or more.
    min_seat_observations: int = Field(6, ge=1)
    policy: PolicyKind = PolicyKind.COVERAGE
    scan_timeout_s: float = Field(20.0, gt=0)   # user-selectable, as the paper suggests
    accept_score: float = 1.0                   # the paper's "satisfactory goal" threshold
    # A seat good on its own terms, not only the best of those seen (``social.policy``): no
    # stranger this near (Hall's personal distance ends at 1.2 m; within 1 m the intimacy
    # term, −6/d², outweighs any convenience: a stranger standing 0.8 m from each of two
    # chairs made the better of them "good" by the relative test), available, and anchored
    # (a wall or a table within arm's length) or this close to the user.
    stranger_clearance_m: float = Field(1.0, ge=0)
    close_enough_m: float = Field(2.0, ge=0)
    min_coverage: float = Field(0.9, ge=0, le=1)  # share of the 360° around the user seen
    # On the way to the seat, another one scored this much higher (on the map as it has
    # grown, from where the choice was made) and good on its own terms is gone to instead:
    # what the scan could not see from the door — a desk in front of a front-row chair,
    # hidden by the row behind — shows on the way, as it does to a sighted person walking
    # in. The margin is a third of what such a desk is worth (classroom trial r6: the
    # front-row chair behind its desk 0.60, the one chosen without it 0.23), well above the
    # 0.05–0.1 a chosen seat's score drifts as the map fills in. None: never (the paper).
    rechoose_margin: float | None = Field(0.2, gt=0)
    coverage: CoverageConfig = Field(default_factory=CoverageConfig)
