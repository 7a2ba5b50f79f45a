"""When to stop scanning and go: the paper's rule, and one that also asks how much of the
surroundings has been seen.

The paper keeps scanning until a candidate passes a score threshold or a time-out, then takes
the best available seat; in 2 of its 12 trials a poor scan ended in a local optimum. The
coverage rule requires instead that the camera has seen most of the 360° around the user
(known cells in each bearing sector), so a quick, partial turn does not settle for the first
chair, and that the best seat is good on its own terms (``good_on_its_own``), not only the
best of those seen, which the paper's relative score threshold cannot tell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from seatcane_common.grid import CellState, GridMap
from social.config import CoverageConfig, PolicyKind, SocialConfig
from social.scoring import SeatScore, Selection


def coverage(grid: GridMap, user: tuple[float, float, float],
             config: CoverageConfig | None = None) -> float:
    """Share of the bearing sectors around the user seen out to ``config.radius_m``."""
    config = config or CoverageConfig()
    angles = 2 * math.pi * (np.arange(config.sectors) + 0.5) / config.sectors
    ranges = np.arange(config.min_range_m, max(config.radius_m, config.min_range_m) + 1e-9,
                       grid.resolution)
    points = np.array(user[:2])[None, None, :] + ranges[None, :, None] * np.stack(
        [np.cos(angles), np.sin(angles)], axis=-1)[:, None, :]
    states = grid.state_at(points)
    # A sector is seen when an obstacle was seen in it (what is behind a wall cannot be), or
    # when most of it is known.
    seen = (states == CellState.OCCUPIED).any(axis=1) | \
        ((states != CellState.UNKNOWN).mean(axis=1) >= config.known_share)
    return float(np.mean(seen))


class DecisionReason(StrEnum):
    """Why the policy keeps scanning or goes."""

    NO_SEAT_YET = "no seat yet"
    TIMED_OUT_NO_SEAT = "time-out: no seat found"
    GOOD_SEAT = "a seat passes the score threshold"
    ONLY_POOR_SEATS = "scanning: the best seat so far is poor on its own terms"
    GOOD_SEAT_SURROUNDINGS_SEEN = "a seat good on its own terms, and the surroundings seen"
    TIMED_OUT_BEST_SO_FAR = "time-out: the best seat so far"
    LOOKING_FOR_BETTER = "scanning for a better seat"
    SURROUNDINGS_UNSEEN = "scanning: the surroundings not yet seen"


@dataclass(frozen=True)
class Decision:
    go: bool
    reason: DecisionReason

    @property
    def timed_out(self) -> bool:
        return self.reason in (DecisionReason.TIMED_OUT_NO_SEAT,
                               DecisionReason.TIMED_OUT_BEST_SO_FAR)


class Shortfall(StrEnum):
    """Why a seat is not good on its own terms (``good_on_its_own``)."""

    NOT_AVAILABLE = "taken or not yet certain"
    STRANGER_NEAR = "a stranger within personal distance"
    NOT_ANCHORED_AND_FAR = "neither anchored nor near"


def good_on_its_own(score: SeatScore, config: SocialConfig | None = None
                    ) -> Shortfall | None:
    """None when the seat is good on its own terms — available, no stranger within
    ``stranger_clearance_m``, and anchored or within ``close_enough_m`` of the user —
    else what it lacks. The score threshold judges a seat against the others seen; this
    judges it alone, so that the better of two poor seats is not taken for a good one."""
    config = config or SocialConfig()
    if not score.available:
        return Shortfall.NOT_AVAILABLE
    if score.nearest_stranger_m < config.stranger_clearance_m:
        return Shortfall.STRANGER_NEAR
    if score.wall_counter == 0 and score.to_user_m > config.close_enough_m:
        return Shortfall.NOT_ANCHORED_AND_FAR
    return None


def wants_to_look_further(selection: Selection, elapsed_s: float, seen: float,
                          config: SocialConfig | None = None) -> bool:
    """Whether the scan here is over and no seat seen is good on its own terms: the
    surroundings seen (or the scan timed out), and no seat chosen, or the best one short of
    ``good_on_its_own``. Then a session that may explore walks further to look rather than
    settle (beyond the paper, which scans in place only). The score threshold plays no part:
    scores are shares among the seats seen, and with more than a handful of seats the best
    rarely reaches it, however good it is."""
    config = config or SocialConfig()
    if seen < config.min_coverage and elapsed_s < config.scan_timeout_s:
        return False
    chosen = selection.chosen_score
    return chosen is None or good_on_its_own(chosen, config) is not None


def decide(selection: Selection, elapsed_s: float, seen: float,
           config: SocialConfig | None = None) -> Decision:
    """Keep scanning, or go to ``selection.chosen``."""
    config = config or SocialConfig()
    chosen = selection.chosen_score
    timed_out = elapsed_s >= config.scan_timeout_s
    reason = DecisionReason
    if chosen is None:
        return Decision(False, reason.TIMED_OUT_NO_SEAT if timed_out else reason.NO_SEAT_YET)
    good = chosen.score is not None and chosen.score >= config.accept_score
    if config.policy is PolicyKind.PAPER:
        if good:
            return Decision(True, reason.GOOD_SEAT)
        return Decision(timed_out, reason.TIMED_OUT_BEST_SO_FAR if timed_out
                        else reason.LOOKING_FOR_BETTER)
    if seen >= config.min_coverage:
        # The surroundings seen: the best seat goes if it is good on its own terms. The
        # score threshold is not asked: scores are shares among the seats seen, and with
        # more than a handful of seats the best rarely reaches it however good it is (the
        # scans of cafés and classrooms ran to the time-out on it).
        if good_on_its_own(chosen, config) is None:
            return Decision(True, reason.GOOD_SEAT_SURROUNDINGS_SEEN)
        # The best of poor seats: the turn goes on, and the camera's range with it, until
        # the time-out (beyond the paper, which would stop here).
        return Decision(timed_out, reason.TIMED_OUT_BEST_SO_FAR if timed_out
                        else reason.ONLY_POOR_SEATS)
    if timed_out:
        return Decision(True, reason.TIMED_OUT_BEST_SO_FAR)
    return Decision(False, reason.SURROUNDINGS_UNSEEN)


def better_seat(selection: Selection, current_id: str, config: SocialConfig | None = None
                ) -> SeatScore | None:
    """On the way to ``current_id``: the seat to go to instead, or None. The best-scored
    other seat, when it scores ``config.rechoose_margin`` or more above the current one and
    is good on its own terms (``good_on_its_own``). None as well when the current seat is
    no longer scored (taken, or merged into another landmark): what happens then is the
    taken seat's rule, not this one."""
    config = config or SocialConfig()
    if config.rechoose_margin is None:
        return None
    current = next((s for s in selection.ranking if s.id == current_id), None)
    if current is None or current.score is None:
        return None
    for seat in selection.ranking:   # best first; unscored ones last
        if seat.id == current_id:
            continue
        if seat.score is None or seat.score - current.score < config.rechoose_margin:
            return None
        if good_on_its_own(seat, config) is None:
            return seat
    return None
