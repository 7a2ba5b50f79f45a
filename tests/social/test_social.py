"""Goal selection: Algorithm 1, Eq. 1, availability, normalisation, policy, the paper rooms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seatcane.runners.social_venue import score_venue
from seatcane_common.grid import CellState, GridMap
from sim.groundtruth import rasterize_venue
from sim.venues import load_venue, parse_venue
from social.config import AnchorConfig, CoverageConfig, PolicyKind, SocialConfig, WindowMode
from social.policy import DecisionReason, coverage, decide
from social.scoring import (
    MapObject,
    Verdict,
    availability,
    proximity,
    ray_hits,
    score_seats,
    seat_facings,
    shares,
    softmax,
    wall_counters,
)


def test_fig4_window_counting() -> None:
    # 16 rays, windows of 4, a window counts above half its rays intercepted. A wall covers
    # rays 0–5: windows starting at 0, 1, 2 (all four rays hit) and 3 (three of four) count;
    # the window at 12 sees nothing.
    hits = np.zeros((1, 16), dtype=bool)
    hits[0, :6] = True
    assert wall_counters(hits, 4, 0.5)[0] == 4
    hits[0, 12:14] = True  # two of four at i = 12: not above half
    assert wall_counters(hits, 4, 0.5)[0] == 4


def test_the_papers_window_range_undercounts_a_wall_across_ray_0() -> None:
    straddling = np.zeros((1, 16), dtype=bool)
    straddling[0, [14, 15, 0, 1]] = True
    assert wall_counters(straddling, 4, 0.5, WindowMode.PAPER)[0] == 0
    assert wall_counters(straddling, 4, 0.5, WindowMode.CIRCULAR)[0] == 3
    inside = np.zeros((1, 16), dtype=bool)
    inside[0, 6:10] = True  # the same wall elsewhere: both count it the same
    assert wall_counters(inside, 4, 0.5, WindowMode.PAPER)[0] == \
        wall_counters(inside, 4, 0.5, WindowMode.CIRCULAR)[0] == 3


ROOM = "walls: [[0, 0], [6, 0], [6, 6], [0, 6]]\nstart: {pose: [3, 0.8, 1.57]}\n"


def test_fig3a_a_chair_with_walls_on_two_sides_beats_a_free_standing_one() -> None:
    venue = parse_venue(ROOM + "objects: [{id: corner, class: chair, pose: [0.45, 5.55, -0.785]},"
                        " {id: middle, class: chair, pose: [3.0, 3.6, -1.57]}]\n")
    selection = score_venue(venue, (1.8, 0.8, 1.57))  # about as far from both
    assert selection.chosen == "corner"
    corner, middle = (next(s for s in selection.ranking if s.id == i)
                      for i in ("corner", "middle"))
    assert corner.wall_counter > 0 and middle.wall_counter == 0


def test_fig3b_the_chair_near_a_person_loses() -> None:
    venue = parse_venue(ROOM + "objects: [{id: left, class: chair, pose: [1.5, 4.0, -1.57]},"
                        " {id: right, class: chair, pose: [4.5, 4.0, -1.57]},"
                        " {id: p, class: person, pose: [5.1, 4.0, 3.14]}]\n")
    assert score_venue(venue).chosen == "left"


@pytest.mark.parametrize("room", ["room1", "room2", "room3"])
def test_paper_rooms_choose_their_expected_seat(room: str) -> None:
    venue = load_venue(room)
    rng = np.random.default_rng(0)
    for _ in range(5):  # anywhere in the grey start area, any orientation
        assert score_venue(venue, venue.start.sample(rng)).chosen in venue.expected_preferred


def test_taken_uncertain_and_unseen_seats_are_never_chosen() -> None:
    seat = MapObject("c", "chair", (2.0, 2.0), 0.0)
    bag = MapObject("b", "backpack", (2.1, 2.0))
    person = MapObject("p", "person", (2.0, 2.1))
    assert availability(seat, [seat, bag]) is Verdict.TAKEN_BY_BELONGING
    assert availability(seat, [seat, person]) is Verdict.TAKEN_BY_PERSON
    assert availability(MapObject("c", "chair", (2, 2), covariance=np.eye(2) * 0.25),
                        []) is Verdict.UNCERTAIN
    assert availability(MapObject("c", "chair", (2, 2), observations=1), []) is \
        Verdict.TOO_FEW_SIGHTINGS
    # Three sightings make a landmark, not a seat to walk to: a detector's mistake repeated
    # three times on the same wall did (room 3); six are asked of a seat.
    assert availability(MapObject("c", "chair", (2, 2), observations=5), []) is \
        Verdict.TOO_FEW_SIGHTINGS
    assert availability(MapObject("c", "chair", (2, 2), observations=6), []) is \
        Verdict.AVAILABLE
    grid = rasterize_venue(parse_venue(ROOM + "objects: []\n"))
    # A taken seat loses even when its score would win: a lone chair with a bag on it.
    selection = score_seats(grid, [seat, bag], (3.0, 0.8, 1.57))
    assert selection.chosen is None and selection.ranking[0].score is None


def test_normalisation_edge_cases() -> None:
    assert softmax(np.array([5.0])).tolist() == [1.0]  # a single candidate takes it all
    assert softmax(np.array([2.0, 2.0, 2.0])).tolist() == pytest.approx([1 / 3] * 3)
    assert shares(np.array([0, 0, 0])).tolist() == [0.0, 0.0, 0.0]  # no anchoring anywhere
    assert shares(np.array([3, 1])).tolist() == [0.75, 0.25]
    grid = rasterize_venue(parse_venue(ROOM + "objects: []\n"))
    twins = [MapObject("a", "chair", (2.0, 3.0), 0.0), MapObject("b", "chair", (4.0, 3.0), 0.0)]
    selection = score_seats(grid, twins, (3.0, 1.0, 1.57))  # mirror images: equal scores
    assert selection.ranking[0].score == pytest.approx(selection.ranking[1].score)
    assert selection.chosen == "a"  # ties broken by id, deterministically


def test_the_occupied_term_sums_over_belongings_not_tables() -> None:
    goal, user = np.array([0.0, 0.0]), np.array([3.0, 0.0])
    bag, table = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])
    none = np.zeros((0, 2))
    terms = proximity(goal, user, none, bag, table)
    assert terms.occupied == pytest.approx(-1.0) and terms.success == pytest.approx(1.0)
    assert terms.convenience == pytest.approx(1 / 3)
    close = proximity(goal, user, np.array([[0.0, 0.0]]), none, none)
    assert close.intimacy == pytest.approx(-6.0 / 0.3**2)  # floored at a body's radius


@given(st.floats(0.3, 3.0), st.floats(0.05, 1.0), st.floats(-math.pi, math.pi))
def test_moving_a_human_closer_never_raises_a_seats_score(distance: float, step: float,
                                                           angle: float) -> None:
    seat, other = np.array([2.0, 3.0]), np.array([5.0, 3.0])
    direction = np.array([math.cos(angle), math.sin(angle)])
    if direction @ (other - seat) > 0:
        direction = -direction  # walk the stranger towards this seat, away from the other
    far = seat + direction * (distance + step)
    near = seat + direction * distance
    user, none = np.array([3.5, 0.5]), np.zeros((0, 2))
    before = proximity(seat, user, far[None], none, none).total
    after = proximity(seat, user, near[None], none, none).total
    assert after <= before
    grid = rasterize_venue(parse_venue(ROOM + "objects: []\n"))
    seats = [MapObject("a", "chair", tuple(seat), 0.0), MapObject("b", "chair", tuple(other), 0.0)]

    def score_of_a(human: np.ndarray) -> float:
        person = MapObject("p", "person", tuple(human))
        ranking = score_seats(grid, [*seats, person], (3.5, 0.5, 1.57)).ranking
        return next(s.score for s in ranking if s.id == "a") or 0.0

    assert score_of_a(near) <= score_of_a(far) + 1e-12


@given(st.lists(st.tuples(st.integers(0, 47), st.integers(0, 47)), max_size=60),
       st.lists(st.tuples(st.integers(0, 47), st.integers(0, 47)), min_size=1, max_size=40),
       st.sampled_from(list(WindowMode)))
def test_more_occupied_cells_never_lower_the_anchor(base: list[tuple[int, int]],
                                                    extra: list[tuple[int, int]],
                                                    window: WindowMode) -> None:
    states = np.zeros((48, 48), dtype=np.int8)
    for r, c in base:
        states[r, c] = CellState.OCCUPIED
    grid = GridMap(states, 0.05, (0.0, 0.0))
    more = states.copy()
    for r, c in extra:
        more[r, c] = CellState.OCCUPIED
    config = AnchorConfig(window=window)
    seat = np.array([[1.2, 1.2]])
    counters = [wall_counters(ray_hits(g, seat, np.zeros(1), config), config.window_size,
                              config.wall_threshold, window)[0]
                for g in (grid, GridMap(more, 0.05, (0.0, 0.0)))]
    assert counters[1] >= counters[0]


def _rotate_quarter(point: tuple[float, float], k: int) -> tuple[float, float]:
    x, y = point
    for _ in range(k % 4):
        x, y = -y, x
    return (x, y)


@given(st.integers(1, 3), st.integers(-20, 20), st.integers(-20, 20), st.integers(0, 10_000))
def test_ranking_is_invariant_to_moving_and_turning_the_scene(k: int, dx: int, dy: int,
                                                             seed: int) -> None:
    # A square grid centred on the origin: quarter turns and whole-cell shifts map cells onto
    # cells exactly, so nothing but the scene's placement changes.
    rng = np.random.default_rng(seed)
    size, res = 80, 0.05
    states = np.zeros((size, size), dtype=np.int8)
    states[0, :] = states[-1, :] = states[:, 0] = states[:, -1] = CellState.OCCUPIED
    for _ in range(6):
        r, c = rng.integers(2, size - 6, 2)
        states[r:r + 4, c:c + 4] = CellState.OCCUPIED
    half = size * res / 2
    grid = GridMap(states, res, (-half, -half))
    seats = []
    for i in range(4):
        while True:
            # Off the lattice of ray samples (0.025 m), so no sample sits on a cell border.
            xy = tuple(rng.uniform(-half + 0.5, half - 0.5, 2).round(2) + 0.0123)
            if grid.state_at(np.array([xy]))[0] == CellState.FREE:
                break
        # Half the seats as the map holds them, with no orientation: they face their table
        # or their open side, found on the grid, so they turn with the scene too.
        yaw = float(rng.integers(0, 4)) * math.pi / 2 if i % 2 else None
        seats.append(MapObject(f"s{i}", "chair", xy, yaw))
    human = MapObject("p", "person", tuple(rng.uniform(-1.5, 1.5, 2)))
    table = MapObject("t", "dining table", (seats[0].position[0] + 0.7, seats[0].position[1]))
    user = (0.3, -1.2, 0.0)
    # The paper's windows, which do not wrap: ray 0 must turn with the scene.
    config = SocialConfig(anchor=AnchorConfig(window=WindowMode.PAPER, n_rays=72))

    def ranking(g: GridMap, objects: list[MapObject], pose: tuple[float, float, float]
                ) -> list[tuple[str, float]]:
        return [(s.id, round(s.score or 0.0, 9)) for s in score_seats(g, objects, pose,
                                                                       config).ranking]

    shift = (dx * res, dy * res)
    # np.rot90 turns the array's (row, col) counter-clockwise; with rows along y and columns
    # along x, that is a clockwise quarter turn of the plane: compensate with k → −k.
    turned = GridMap(np.rot90(states, -k).copy(), res, (-half + shift[0], -half + shift[1]))

    def move(xy: tuple[float, float]) -> tuple[float, float]:
        x, y = _rotate_quarter(xy, k)
        return (x + shift[0], y + shift[1])

    moved = [MapObject(s.id, s.cls, move(s.position),
                       None if s.yaw is None else s.yaw + k * math.pi / 2)
             for s in [*seats, human, table]]
    mx, my = move(user[:2])
    assert ranking(turned, moved, (mx, my, user[2] + k * math.pi / 2)) == \
        ranking(grid, [*seats, human, table], user)


def test_a_mapped_seat_faces_its_table_else_its_open_side() -> None:
    """A seat of the map has no orientation: ray 0 points at the table it stands at, else
    away from what it stands against, as a seat of the truth's faces. A chair with a wall
    0.4 m east of it, across the world's x axis: facing west, its counter is the truth's;
    with ray 0 east, in the wall, the paper's windows (which do not wrap) lose the windows
    across it."""
    resolution = 0.05
    cells = np.full((80, 80), CellState.FREE, dtype=np.int8)
    grid = GridMap(cells, resolution, (-2.0, -2.0))
    xs = -2.0 + (np.arange(80) + 0.5) * resolution
    rows_y, cols_x = xs[:, None], xs[None, :]
    cells[(np.abs(rows_y) <= 1.2) & (cols_x >= 0.4) & (cols_x <= 0.5)] = CellState.OCCUPIED
    user = (-1.5, 0.0, 0.0)
    config = SocialConfig()

    def counter(seat: MapObject, *others: MapObject) -> int:
        return score_seats(grid, [seat, *others], user, config).ranking[0].wall_counter

    mapped = MapObject("c", "chair", (0.0123, 0.0123))
    facing_west = MapObject("c", "chair", mapped.position, math.pi)
    facing_wall = MapObject("c", "chair", mapped.position, 0.0)
    at = np.array(user[:2])
    assert seat_facings(grid, [mapped], np.empty((0, 2)), at)[0] == pytest.approx(math.pi,
                                                                                abs=0.05)
    assert counter(mapped) == counter(facing_west) > counter(facing_wall) > 0
    # A table 0.73 m north of it (a café's chair): it faces the table.
    table = MapObject("t", "dining table", (0.0123, 0.7423))
    facing = seat_facings(grid, [mapped], np.array([table.position]), at, config.anchor)[0]
    assert facing == pytest.approx(math.pi / 2)
    assert score_seats(grid, [mapped, table], user, config).ranking[0].facing_rad == \
        pytest.approx(math.pi / 2)
    # Farther than ``facing_table_m``, the table is not its own: the open side again.
    far = np.array([[0.0123, 0.0123 + config.anchor.facing_table_m + 0.05]])
    assert seat_facings(grid, [mapped], far, at, config.anchor)[0] == pytest.approx(math.pi,
                                                                                  abs=0.05)


def test_policies() -> None:
    venue = load_venue("room2")
    selection = score_venue(venue)
    paper = SocialConfig(policy=PolicyKind.PAPER)
    better = SocialConfig(policy=PolicyKind.COVERAGE)
    assert decide(selection, 2.0, 0.3, paper).go  # the paper goes as soon as a seat passes
    assert not decide(selection, 2.0, 0.3, better).go  # ours waits for the surroundings
    assert decide(selection, 2.0, 0.95, better).go
    assert decide(selection, 25.0, 0.3, better).go  # time-out: the best seat so far
    nothing = score_venue(parse_venue(ROOM + "objects: []\n"))
    assert not decide(nothing, 5.0, 1.0, better).go
    assert decide(nothing, 25.0, 1.0, better).reason is DecisionReason.TIMED_OUT_NO_SEAT
    truth = rasterize_venue(venue)
    near = CoverageConfig(radius_m=1.5)
    assert coverage(truth, venue.start.pose, near) == pytest.approx(1.0)
    blank = GridMap(np.full(truth.shape, CellState.UNKNOWN, dtype=np.int8), truth.resolution,
                    truth.origin)
    assert coverage(blank, venue.start.pose, near) == 0.0


def test_the_best_of_poor_seats_is_not_good_enough() -> None:
    """The lounge case: two chairs, a stranger standing 0.8 m from each. The better of them
    (the one in the corner) passes the relative threshold, but not the test of a seat on its
    own terms, so the scan goes on until its time-out even with the surroundings seen; a
    free anchored chair alone is good at once."""
    from social.policy import Shortfall, good_on_its_own

    crowded = parse_venue(ROOM + "objects: [{id: a, class: chair, pose: [0.45, 5.55, -0.785]},"
                          " {id: b, class: chair, pose: [4.5, 4.0, -1.57]},"
                          " {id: p, class: person, pose: [1.25, 5.55, 3.14]},"
                          " {id: q, class: person, pose: [4.5, 4.8, -1.57]}]\n")
    config = SocialConfig(policy=PolicyKind.COVERAGE)
    selection = score_venue(crowded)
    best = selection.ranking[0]
    assert (best.score or 0.0) >= config.accept_score          # the relative test passes
    assert best.nearest_stranger_m == pytest.approx(0.8, abs=1e-6)
    assert good_on_its_own(best, config) is Shortfall.STRANGER_NEAR
    waiting = decide(selection, 5.0, 1.0, config)
    assert not waiting.go and waiting.reason is DecisionReason.ONLY_POOR_SEATS
    assert decide(selection, 25.0, 1.0, config).reason is DecisionReason.TIMED_OUT_BEST_SO_FAR
    assert decide(selection, 5.0, 1.0, SocialConfig(policy=PolicyKind.PAPER)).go  # the paper
    corner = parse_venue(ROOM + "objects: [{id: c, class: chair, pose: [0.45, 5.55, -0.785]}]\n")
    alone = score_venue(corner)
    assert good_on_its_own(alone.ranking[0], config) is None
    assert decide(alone, 5.0, 1.0, config).go
    # Neither anchored nor near: a free-standing chair 3 m off, alone.
    middle = parse_venue(ROOM + "objects: [{id: m, class: chair, pose: [3.0, 4.0, -1.57]}]\n")
    assert good_on_its_own(score_venue(middle).ranking[0], config) \
        is Shortfall.NOT_ANCHORED_AND_FAR


def test_minimum_score_and_explanation() -> None:
    from social.scoring import explain

    venue = load_venue("room3")
    strict = score_venue(venue, config=SocialConfig(min_score=5.0))
    assert strict.chosen is None and "minimum acceptable score" in strict.reason
    selection = score_venue(venue)
    best = selection.ranking[0]
    text = explain(best)
    assert text.startswith("c3: score 1.00") and "strangers -1.39" in text
    taken = next(s for s in selection.ranking if s.id == "c2")
    assert explain(taken) == "c2: taken: a person sits on it"
    assert best.rays.shape == (SocialConfig().anchor.n_rays,)  # the viewer's green/red rays


def test_a_large_seat_may_be_less_certain_than_a_chair() -> None:
    """σ 0.4 m: too uncertain to walk to a chair, not a couch (a 1.8 m target)."""
    covariance = np.eye(2) * 0.4**2
    chair = MapObject("c", "chair", (1.0, 1.0), covariance=covariance, observations=10)
    couch = MapObject("s", "couch", (3.0, 1.0), covariance=covariance, observations=10)
    assert availability(chair, []) is Verdict.UNCERTAIN
    assert availability(couch, []) is Verdict.AVAILABLE
    wide = MapObject("s", "couch", (3.0, 1.0), covariance=np.eye(2) * 0.6**2, observations=10)
    assert availability(wide, []) is Verdict.UNCERTAIN


def test_a_good_seat_among_many_goes_though_it_is_only_a_share_of_the_best() -> None:
    """Scores are shares among the seats seen: four anchored chairs, one in each corner,
    share them, and the best falls short of the paper's threshold. The coverage policy goes
    once the surroundings are seen (the seat is good on its own terms); the paper's rule
    waits for its time-out."""
    from social.policy import good_on_its_own

    corners = parse_venue(ROOM + "objects: [{id: a, class: chair, pose: [0.45, 5.55, -0.785]},"
                          " {id: b, class: chair, pose: [5.55, 5.55, -2.36]},"
                          " {id: c, class: chair, pose: [0.45, 0.45, 0.785]},"
                          " {id: d, class: chair, pose: [5.55, 0.45, 2.36]}]\n")
    selection = score_venue(corners)
    best = selection.chosen_score
    config = SocialConfig(policy=PolicyKind.COVERAGE)
    assert best is not None and (best.score or 0.0) < config.accept_score
    assert good_on_its_own(best, config) is None
    going = decide(selection, 5.0, 1.0, config)
    assert going.go and going.reason is DecisionReason.GOOD_SEAT_SURROUNDINGS_SEEN
    assert not decide(selection, 5.0, 0.5, config).go    # the surroundings not yet seen
    assert not decide(selection, 5.0, 1.0, SocialConfig(policy=PolicyKind.PAPER)).go


def test_a_better_seat_on_the_way_needs_the_margin_and_to_be_good_on_its_own() -> None:
    """Walking to the free-standing chair m, the corner chair a (anchored by two walls)
    comes into view: it scores far above m and is good on its own terms, so it is gone to.
    Not when the margin is larger than the difference, nor when a stranger stands beside
    it, nor when the seat walked to is no longer scored (the taken seat's rule then), nor
    with re-choosing off."""
    from social.policy import better_seat

    venue = parse_venue(ROOM + "objects: [{id: a, class: chair, pose: [0.45, 5.55, -0.785]},"
                        " {id: m, class: chair, pose: [3.0, 4.0, -1.57]}]\n")
    selection = score_venue(venue)
    a, m = (next(s for s in selection.ranking if s.id == i) for i in ("a", "m"))
    assert a.score is not None and m.score is not None
    difference = a.score - m.score
    assert difference > 0.2   # the default margin, with room to spare
    config = SocialConfig()
    assert config.rechoose_margin is not None
    found = better_seat(selection, "m", config)
    assert found is not None and found.id == "a"
    assert better_seat(selection, "a", config) is None          # already the best
    assert better_seat(selection, "m", SocialConfig(rechoose_margin=difference + 0.01)) is None
    assert better_seat(selection, "m", SocialConfig(rechoose_margin=None)) is None
    assert better_seat(selection, "gone", config) is None
    # A stranger 0.8 m from the corner chair a; the chair b, in the opposite corner, is
    # free: a is not gone to, b is (the best good seat, well above m).
    seats = ("objects: [{id: a, class: chair, pose: [0.45, 5.55, -0.785]},"
             " {id: m, class: chair, pose: [3.0, 4.0, -1.57]},"
             " {id: p, class: person, pose: [1.25, 5.55, 3.14]}")
    crowded = score_venue(parse_venue(ROOM + seats + "]\n"))
    assert crowded.ranking[0].nearest_stranger_m < config.stranger_clearance_m
    assert better_seat(crowded, "m", SocialConfig(rechoose_margin=1e-4)) is None
    with_b = score_venue(parse_venue(
        ROOM + seats + ", {id: b, class: chair, pose: [5.55, 5.55, -2.36]}]\n"))
    assert [s.id for s in with_b.ranking[:2]] == ["b", "a"]
    found = better_seat(with_b, "m", config)
    assert found is not None and found.id == "b"


def test_a_mapped_seats_own_blurred_cells_are_not_its_anchor() -> None:
    """A free-standing chair as the grid maps it: its cells reach 0.40 m from its centre
    all round (a disc: one cell past its 0.32 m half-diagonal, as fusion leaves it). As
    the ground truth's seat (no covariance) those cells past 0.35 m are hits all round; as
    a mapped seat (a landmark's covariance) its rays begin 0.1 m further out and find
    nothing. A wall 0.6 m behind it counts either way."""
    resolution = 0.05
    cells = np.full((80, 80), CellState.FREE, dtype=np.int8)
    grid = GridMap(cells, resolution, (-2.0, -2.0))
    xs = -2.0 + (np.arange(80) + 0.5) * resolution
    blob = np.hypot(xs[None, :], xs[:, None]) <= 0.40
    cells[blob] = CellState.OCCUPIED
    truth = MapObject("c", "chair", (0.0, 0.0))
    mapped = MapObject("c", "chair", (0.0, 0.0), covariance=np.eye(2) * 0.05**2,
                       observations=50)
    config = SocialConfig()
    assert score_seats(grid, [truth], (0.0, -1.5, 1.57), config).ranking[0].wall_counter > 0
    assert score_seats(grid, [mapped], (0.0, -1.5, 1.57), config).ranking[0].wall_counter == 0
    cells[:, (xs >= 0.6) & (xs <= 0.7)] = CellState.OCCUPIED    # a wall east of it
    walled = score_seats(grid, [mapped], (0.0, -1.5, 1.57), config).ranking[0]
    assert walled.wall_counter > 0
    off = SocialConfig(anchor=AnchorConfig(mapped_seat_margin_m=0.0))
    assert score_seats(grid, [mapped], (0.0, -1.5, 1.57), off).ranking[0].wall_counter > \
        walled.wall_counter
