"""The paper's seat scores: the anchor score (Algorithm 1) and the proximity score (Eq. 1),
their normalisation, availability, and the choice of a goal.

Pure functions of a map (a :class:`GridMap` and the mapped objects) and the user's pose; they
do not know how the map was built.

Normalisation, which the paper leaves open ("normalised"):
* anchor: each seat's wall counter as a share of all seats' wall counters (Algorithm 1
  normalises over the seats; the share keeps a lone anchored chair from counting as fully
  anchored when its neighbour, taken or not, is just as anchored);
* proximity: a softmax over the candidates — a share that sums to one, keeps the order and
  the size of the differences (a stranger 0.6 m away costs −6/0.36 ≈ −17, which a softmax
  turns into a share of ~0), and never ties two candidates at 0 and 1 whatever they score, as
  min–max scaling would.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from seatcane_common.grid import CellState, GridMap, open_side
from semantics.roles import ClassRole, role_of
from social.config import AnchorConfig, ProximityConfig, SocialConfig, WindowMode


@dataclass(frozen=True)
class MapObject:
    """A mapped object, as goal selection sees it."""

    id: str
    cls: str
    position: tuple[float, float]
    yaw: float | None = None                    # the direction a seat faces, if known
    covariance: NDArray[np.float64] | None = None  # 2×2 position covariance (m²)
    observations: int = 1_000_000               # ground truth: seen "always"
    role: ClassRole | None = None               # None: the default taxonomy's for its class

    @property
    def kind(self) -> ClassRole:
        if self.role is not None:
            return self.role
        return role_of(self.cls) or ClassRole.OBSTACLE


# --- anchor score (Algorithm 1) -------------------------------------------------------------


def ray_hits(grid: GridMap, seats: NDArray[np.floating], yaws: NDArray[np.floating],
             config: AnchorConfig | None = None,
             ignore_radii: NDArray[np.floating] | None = None) -> NDArray[np.bool_]:
    """Which of each seat's rays meet an occupied cell between ``ignore_radius`` (or the
    seat's own of ``ignore_radii``) and ``ray_cast_radius`` (seats × rays). Ray 0 points
    where the seat faces (world x when its orientation is unknown: pass 0), so the count
    turns with the scene."""
    config = config or AnchorConfig()
    seats = np.asarray(seats, dtype=np.float64).reshape(-1, 2)
    angles = np.asarray(yaws, dtype=np.float64).reshape(-1, 1) + \
        2.0 * np.pi * np.arange(config.n_rays) / config.n_rays
    step = grid.resolution / 2.0
    starts = np.full(len(seats), config.ignore_radius_m) if ignore_radii is None else \
        np.asarray(ignore_radii, dtype=np.float64).reshape(-1)
    radii = np.arange(float(starts.min(initial=config.ignore_radius_m)),
                      config.ray_cast_radius_m + 1e-9, step)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)  # seats × rays × 2
    points = seats[:, None, None, :] + radii[None, None, :, None] * directions[:, :, None, :]
    occupied = grid.state_at(points) == CellState.OCCUPIED
    occupied &= (radii[None, :] >= starts[:, None] - 1e-9)[:, None, :]
    return np.asarray(occupied.any(axis=-1))


def seat_facings(grid: GridMap, seats: Sequence[MapObject], tables: NDArray[np.floating],
                 user: NDArray[np.floating], config: AnchorConfig | None = None
                 ) -> NDArray[np.float64]:
    """Where each seat faces (rad), its ray 0: its own yaw when known (the truth's);
    else the nearest table whose centre is within ``facing_table_m``; else its open side on
    the grid (``open_side``); else (free all round, or nowhere) towards the user, who comes
    to it through the free floor. Each is the scene's, not the map frame's: the counters
    turn with the scene."""
    config = config or AnchorConfig()
    tables = np.asarray(tables, dtype=np.float64).reshape(-1, 2)
    facings = np.zeros(len(seats))
    for i, seat in enumerate(seats):
        if seat.yaw is not None:
            facings[i] = seat.yaw
            continue
        here = np.asarray(seat.position, dtype=np.float64)
        if len(tables):
            offsets = tables - here
            distances = np.hypot(offsets[:, 0], offsets[:, 1])
            nearest = int(distances.argmin())
            if distances[nearest] <= config.facing_table_m:
                facings[i] = math.atan2(offsets[nearest, 1], offsets[nearest, 0])
                continue
        side = open_side(grid, here, config.ignore_radius_m)
        if side is None:
            towards = np.asarray(user, dtype=np.float64)[:2] - here
            side = math.atan2(towards[1], towards[0])
        facings[i] = side
    return facings


def ignore_radius(config: AnchorConfig, mapped: bool) -> float:
    """Where a seat's anchor rays begin: past its own cells, further for a mapped seat (one
    with a position covariance) than for the ground truth's (``mapped_seat_margin_m``)."""
    return config.ignore_radius_m + (config.mapped_seat_margin_m if mapped else 0.0)


def wall_counters(hits: NDArray[np.bool_], window_size: int, wall_threshold: float,
                  window: WindowMode = WindowMode.PAPER) -> NDArray[np.int64]:
    """Algorithm 1's wall counter per seat: the windows of ``window_size`` consecutive rays
    whose fraction of intercepted rays exceeds ``wall_threshold``.

    PAPER: windows start at rays 0 … n_rays − window_size, as printed; a wall straddling ray 0
    is seen by fewer windows. CIRCULAR: every ray starts a window, wrapping around.
    """
    counts = np.asarray(hits, dtype=np.int64)
    counts = counts.reshape(counts.shape[0] if counts.ndim > 1 else 1, -1)
    n_rays = counts.shape[1]
    if window_size > n_rays:
        raise ValueError(f"window_size {window_size} exceeds n_rays {n_rays}")
    if window is WindowMode.CIRCULAR:
        counts = np.concatenate([counts, counts[:, :window_size - 1]], axis=1)
        starts = n_rays
    else:
        starts = n_rays - window_size + 1
    cumulative = np.concatenate([np.zeros((counts.shape[0], 1), dtype=np.int64),
                                 np.cumsum(counts, axis=1)], axis=1)
    sums = cumulative[:, window_size:window_size + starts] - cumulative[:, :starts]
    return np.count_nonzero(sums / window_size > wall_threshold, axis=1)


def shares(values: NDArray[np.floating] | NDArray[np.integer]) -> NDArray[np.float64]:
    """Non-negative values as shares of their sum (all zero: all zero)."""
    values = np.asarray(values, dtype=np.float64)
    total = values.sum()
    return values / total if total > 0 else np.zeros_like(values)


# --- proximity score (Eq. 1) ----------------------------------------------------------------


@dataclass(frozen=True)
class ProximityTerms:
    convenience: float
    intimacy: float
    occupied: float
    success: float

    @property
    def total(self) -> float:
        return self.convenience + self.intimacy + self.occupied + self.success


def proximity(goal: NDArray[np.floating], user: NDArray[np.floating],
              humans: NDArray[np.floating], occupied: NDArray[np.floating],
              success: NDArray[np.floating], config: ProximityConfig | None = None
              ) -> ProximityTerms:
    """Eq. 1 for one goal. The printed equation sums the occupied term over D_success; that is
    a typo (the text defines C_occupied for objects correlated with occupancy): we sum it over
    D_occupied."""
    config = config or ProximityConfig()
    goal = np.asarray(goal, dtype=np.float64)[:2]
    floor = config.min_distance_m

    def inverse_square(points: NDArray[np.floating]) -> float:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(points) == 0:
            return 0.0
        distance = np.maximum(np.linalg.norm(points - goal, axis=1), floor)
        return float(np.sum(1.0 / distance**2))

    to_user = max(float(np.linalg.norm(np.asarray(user, dtype=np.float64)[:2] - goal)), floor)
    return ProximityTerms(
        convenience=config.c_convenience / to_user,
        intimacy=config.c_intimacy * inverse_square(humans),
        occupied=config.c_occupied * inverse_square(occupied),
        success=config.c_success * inverse_square(success),
    )


def softmax(values: NDArray[np.floating]) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.size == 0:
        return array
    exponent = np.exp(array - array.max())
    return np.asarray(exponent / exponent.sum(), dtype=np.float64)


# --- availability and the choice ------------------------------------------------------------


class Verdict(StrEnum):
    AVAILABLE = "available"
    TAKEN_BY_PERSON = "taken: a person sits on it"
    TAKEN_BY_BELONGING = "taken: a belonging lies on it"
    UNCERTAIN = "not yet: its position is too uncertain"
    TOO_FEW_SIGHTINGS = "not yet: seen too few times"


def availability(seat: MapObject, objects: Sequence[MapObject],
                 config: SocialConfig | None = None) -> Verdict:
    """Beyond the paper: a seat with a person or a belonging on it is never chosen."""
    config = config or SocialConfig()
    here = np.array(seat.position)
    for obj in objects:
        if obj.id == seat.id or obj.kind not in (ClassRole.HUMAN, ClassRole.OCCUPIED):
            continue
        if np.linalg.norm(np.array(obj.position) - here) <= config.taken_radius_m:
            return Verdict.TAKEN_BY_PERSON if obj.kind is ClassRole.HUMAN else \
                Verdict.TAKEN_BY_BELONGING
    if seat.observations < max(config.min_observations, config.min_seat_observations):
        return Verdict.TOO_FEW_SIGHTINGS
    if seat.covariance is not None:
        sigma = float(np.sqrt(np.max(np.linalg.eigvalsh(np.asarray(seat.covariance)))))
        if sigma > config.max_position_sigma_by_class_m.get(seat.cls,
                                                          config.max_position_sigma_m):
            return Verdict.UNCERTAIN
    return Verdict.AVAILABLE


@dataclass
class SeatScore:
    """One seat's score and why (for the viewer, the log and a spoken "why")."""

    id: str
    verdict: Verdict
    wall_counter: int
    anchor: float                 # share of all seats' wall counters
    terms: ProximityTerms
    proximity: float | None       # softmax share among the candidates (None: not one)
    score: float | None           # anchor_weight·anchor + proximity_weight·proximity
    rays: NDArray[np.bool_] = field(repr=False)  # the green/red rays of Fig. 3
    to_user_m: float = float("inf")
    nearest_stranger_m: float = float("inf")   # the nearest mapped person (inf: none)
    facing_rad: float = 0.0       # where ray 0 points: the seat's facing (``seat_facings``)

    @property
    def available(self) -> bool:
        return self.verdict is Verdict.AVAILABLE


@dataclass
class Selection:
    chosen: str | None
    ranking: list[SeatScore]      # candidates best first, then the rest
    reason: str = ""

    @property
    def chosen_score(self) -> SeatScore | None:
        """The chosen seat's score, when a seat is chosen."""
        return next((s for s in self.ranking if s.id == self.chosen), None)


def _near(seat: MapObject, objects: Sequence[MapObject], radius: float) -> list[MapObject]:
    """The objects within ``radius`` of the seat (a vectorised pre-filter for availability)."""
    if not objects:
        return []
    positions = np.array([obj.position for obj in objects])
    close = np.linalg.norm(positions - np.array(seat.position), axis=1) <= radius
    return [obj for obj, near in zip(objects, close, strict=True) if near]


def _without_people(grid: GridMap, objects: Sequence[MapObject], config: SocialConfig
                    ) -> GridMap:
    """The grid with the mapped people's cells cleared, for the anchor rays: a stranger is a
    reason not to sit there (the intimacy term), never an anchor that gives privacy, as a
    wall or a table does. (Beyond the paper, whose anchor rays see people as obstacles.)"""
    people = [obj.position for obj in objects if obj.kind is ClassRole.HUMAN]
    if not people:
        return grid
    states = grid.states.copy()
    states[grid.near(np.array(people), config.person_radius_m)
           & (states == CellState.OCCUPIED)] = CellState.FREE
    return GridMap(states, grid.resolution, grid.origin)


def score_seats(grid: GridMap, objects: Sequence[MapObject], user: tuple[float, float, float],
                config: SocialConfig | None = None) -> Selection:
    """Score every seat of the map and choose the best available one."""
    config = config or SocialConfig()
    seats = [obj for obj in objects if obj.kind is ClassRole.SEAT]
    if not seats:
        return Selection(None, [], "no seat in the map")
    positions = np.array([seat.position for seat in seats])

    def of(role: ClassRole) -> NDArray[np.float64]:
        points = [obj.position for obj in objects if obj.kind is role]
        return np.array(points, dtype=np.float64).reshape(-1, 2)

    humans, belongings, tables = of(ClassRole.HUMAN), of(ClassRole.OCCUPIED), of(ClassRole.SUCCESS)
    user_xy = np.array(user[:2])
    anchor_grid = _without_people(grid, objects, config)
    yaws = seat_facings(anchor_grid, seats, tables, user_xy, config.anchor)
    hits = ray_hits(anchor_grid, positions, yaws, config.anchor,
                    np.array([ignore_radius(config.anchor, seat.covariance is not None)
                              for seat in seats]))
    counters = wall_counters(hits, config.anchor.window_size, config.anchor.wall_threshold,
                             config.anchor.window)
    anchors = shares(counters)
    sitters = [obj for obj in objects if obj.kind in (ClassRole.HUMAN, ClassRole.OCCUPIED)]
    verdicts = [availability(seat, _near(seat, sitters, config.taken_radius_m), config)
                for seat in seats]
    terms = [proximity(np.array(seat.position), user_xy, humans, belongings, tables,
                       config.proximity) for seat in seats]
    candidates = [i for i, verdict in enumerate(verdicts) if verdict is Verdict.AVAILABLE]
    proximity_share = softmax(np.array([terms[i].total for i in candidates]))
    scores: list[SeatScore] = []
    for i, seat in enumerate(seats):
        share = None
        total = None
        if i in candidates:
            share = float(proximity_share[candidates.index(i)])
            total = config.anchor_weight * float(anchors[i]) + config.proximity_weight * share
        here = np.array(seat.position)
        scores.append(SeatScore(seat.id, verdicts[i], int(counters[i]), float(anchors[i]),
                                terms[i], share, total, hits[i],
                                float(np.linalg.norm(here - user_xy)),
                                float(np.linalg.norm(humans - here, axis=1).min())
                                if len(humans) else float("inf"), float(yaws[i])))
    ranked = sorted((s for s in scores if s.score is not None),
                    key=lambda s: (-(s.score or 0.0), s.id))
    rest = [s for s in scores if s.score is None]
    acceptable = [s for s in ranked if (s.score or 0.0) >= config.min_score]
    if not acceptable:
        reason = "every seat is taken or not yet certain" if not ranked else \
            "no seat reaches the minimum acceptable score"
        return Selection(None, ranked + rest, reason)
    return Selection(acceptable[0].id, ranked + rest, "best score")


def explain(score: SeatScore) -> str:
    """One sentence on why a seat scored as it did (for the log and a spoken "why")."""
    if score.score is None:
        return f"{score.id}: {score.verdict.value}"
    terms = score.terms
    return (f"{score.id}: score {score.score:.2f} — anchoring {score.anchor:.0%} of the "
            f"room's, proximity share {score.proximity or 0.0:.0%} (near the user "
            f"{terms.convenience:+.2f}, strangers {terms.intimacy:+.2f}, belongings "
            f"{terms.occupied:+.2f}, tables {terms.success:+.2f})")


def ranking_rows(selection: Selection, rays: bool = False) -> list[dict[str, object]]:
    """Every candidate of a selection as a plain row — its verdict, score and each term — for
    ``run.json``, ``seatcane social score --json`` and the viewer; with ``rays``, the anchor
    rays that hit (Fig. 3's green and red)."""
    rows: list[dict[str, object]] = []
    for rank, seat in enumerate(selection.ranking, start=1):
        terms = seat.terms
        row: dict[str, object] = {
            "rank": rank, "id": seat.id, "chosen": seat.id == selection.chosen,
            "verdict": seat.verdict.value, "available": seat.available, "score": seat.score,
            "anchor": seat.anchor, "wall_counter": seat.wall_counter,
            "proximity": seat.proximity,
            "terms": {"convenience": terms.convenience, "intimacy": terms.intimacy,
                      "occupied": terms.occupied, "success": terms.success,
                      "total": terms.total},
            "to_user_m": seat.to_user_m,
            "nearest_stranger_m": None if not np.isfinite(seat.nearest_stranger_m)
            else seat.nearest_stranger_m}
        if rays:
            row["rays_from_rad"] = seat.facing_rad   # ray k points facing + 2πk / n_rays
            row["rays_hit"] = [bool(v) for v in seat.rays]
        rows.append(row)
    return rows


def explain_choice(selection: Selection, people: int, belongings: int, tables: int) -> str:
    """One sentence: why this seat (or why none), from the selection's ranking and what the
    map held (``people``, ``belongings``, ``tables`` counted)."""
    counted = (f"{people} {'person' if people == 1 else 'people'}, {belongings} "
               f"belonging{'' if belongings == 1 else 's'} and {tables} "
               f"table{'' if tables == 1 else 's'} mapped")
    chosen = selection.chosen_score
    if chosen is None:
        return f"No seat chosen ({selection.reason}); {counted}."
    anchored = f"anchored (wall counter {chosen.wall_counter}, {chosen.anchor:.0%} of the " \
               f"seats' anchoring)" if chosen.wall_counter > 0 else "not anchored"
    stranger = "no stranger mapped" if not np.isfinite(chosen.nearest_stranger_m) else \
        f"the nearest stranger {chosen.nearest_stranger_m:.1f} m away"
    others = [s for s in selection.ranking if s.id != chosen.id]
    runner = ""
    if others:
        second = others[0]
        why = second.verdict.value if second.score is None else f"score {second.score:.2f}"
        runner = f"; next, {second.id}: {why}"
    return (f"Chose {chosen.id} (score {chosen.score or 0.0:.2f}): {anchored}, "
            f"{chosen.to_user_m:.1f} m from the user, {stranger}; {counted}{runner}.")

