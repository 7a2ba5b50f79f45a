"""Venue files: the paper's rooms, user-written files, every validation error, generators."""

from __future__ import annotations

import math
import textwrap
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from sim.errors import VenueError
from sim.venues import Venue, load_venue, parse_venue
from sim.venues.generate import cafe, floor, generate_from_spec, write_venue_yaml

ROOM_W, ROOM_D = 3.66, 5.18  # 12 ft × 17 ft

# The venue of DESIGN.md, as someone else would write it.
DESIGN_EXAMPLE = textwrap.dedent("""\
    name: room2
    walls: [[0, 0], [3.66, 0], [3.66, 5.18], [0, 5.18]]   # closed polygon, metres
    wall_height: 2.5
    objects:
      - {id: c1, class: chair, pose: [0.5, 4.7, -1.57]}      # x, y, yaw
      - {id: t1, class: dining table, pose: [0.6, 4.0, 0], size: [0.8, 0.8, 0.75]}
      - {id: b1, class: box, pose: [2.0, 2.0, 0.3], size: [0.5, 0.4, 0.5]}
      - {id: c2, class: chair, pose: [2.5, 4.6, 3.14]}
      - {id: c3, class: chair, pose: [3.2, 2.5, 3.14]}
      - {id: p1, class: person, pose: [2.5, 4.6, 3.14], posture: seated, parent: c2}
      - {id: k1, class: backpack, parent: c3}                # lies on chair c3
    start: {pose: [1.8, 0.6, 1.57], yaw_jitter: 3.14}      # yaw jitter = random orientation
    expected: {preferred: c1}
    """)


def _counts(venue: Venue) -> tuple[int, int]:
    chairs = sum(1 for o in venue.objects if o.cls == "chair")
    obstacles = sum(1 for o in venue.objects if o.cls in ("box", "bin", "suitcase"))
    return chairs, obstacles


def test_paper_rooms_match_fig6(rooms: dict[str, Venue]) -> None:
    for venue in rooms.values():
        min_x, min_y, max_x, max_y = venue.bounds()
        assert (max_x - min_x, max_y - min_y) == pytest.approx((ROOM_W, ROOM_D), abs=1e-9)
        assert venue.start.yaw_jitter == pytest.approx(math.pi, abs=1e-3)  # random orientation
    assert _counts(rooms["room1"]) == (1, 4)
    assert _counts(rooms["room2"]) == (2, 4)
    assert _counts(rooms["room3"]) == (3, 3)
    assert rooms["room1"].expected_preferred == ("c1",)
    assert rooms["room2"].expected_preferred == ("c1",)
    assert rooms["room3"].expected_preferred == ("c3",)
    assert rooms["room3"].occupied_seats() == {"c2"}


def _wall_distance(venue: Venue, x: float, y: float) -> float:
    return float(venue.outline().exterior.distance(Point(x, y)))


def test_anchored_and_unanchored_chairs_are_what_the_paper_says(
        rooms: dict[str, Venue]) -> None:
    for name in ("room2", "room3"):
        anchored = rooms[name].object("c1")
        # Highly anchored: walls on two sides, within half a metre of its centre.
        xs, ys = anchored.x, anchored.y
        assert xs < 0.5 and ROOM_D - ys < 0.5
    for name, free_id in (("room2", "c2"), ("room3", "c3")):
        venue = rooms[name]
        free = venue.object(free_id)
        assert _wall_distance(venue, free.x, free.y) >= 1.4
        others = [o for o in venue.objects if o.id != free_id and o.parent is None]
        assert min(o.footprint().distance(free.footprint()) for o in others) >= 1.0
    # Room 3: the anchored chair is next to the occupied one, the star is away from the person.
    room3 = rooms["room3"]
    person = room3.object("p1")
    assert math.dist(room3.object("c1").position, person.position) < 0.8
    assert math.dist(room3.object("c3").position, person.position) > 2.0


def _reachable(venue: Venue, goal: tuple[float, float], radius: float,
               cell: float = 0.05) -> bool:
    """Breadth-first search on a grid of cells whose centre keeps ``radius`` from solids."""
    min_x, min_y, max_x, max_y = venue.bounds()
    nx, ny = int((max_x - min_x) / cell), int((max_y - min_y) / cell)
    solids = [o.footprint() for o in venue.objects if o.parent is None or o.cls == "person"]
    walls = venue.outline().exterior
    free = np.zeros((nx, ny), dtype=bool)
    for i in range(nx):
        for j in range(ny):
            p = Point(min_x + (i + 0.5) * cell, min_y + (j + 0.5) * cell)
            free[i, j] = walls.distance(p) >= radius and all(s.distance(p) >= radius
                                                             for s in solids)
    def index(xy: tuple[float, float]) -> tuple[int, int]:
        return int((xy[0] - min_x) / cell), int((xy[1] - min_y) / cell)
    start, target = index(venue.start.pose[:2]), index(goal)
    seen = {start}
    queue = deque([start])
    while queue:
        i, j = queue.popleft()
        if (i, j) == target:
            return True
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (i + di, j + dj)
            if 0 <= n[0] < nx and 0 <= n[1] < ny and free[n] and n not in seen:
                seen.add(n)
                queue.append(n)
    return False


def test_every_paper_seat_can_be_reached_by_a_cane_user(rooms: dict[str, Venue]) -> None:
    # 0.30 m keeps body and cane clear; the point 0.55 m in front of each seat is where a cane
    # user stands to touch it. A seat with a person on it is not to be walked to.
    for venue in rooms.values():
        for seat in venue.seats():
            if seat.id in venue.occupied_seats():
                continue
            front = (seat.x + 0.55 * math.cos(seat.yaw), seat.y + 0.55 * math.sin(seat.yaw))
            assert _reachable(venue, front, 0.30), (venue.name, seat.id)


def test_design_example_loads_and_resolves_children() -> None:
    venue = parse_venue(DESIGN_EXAMPLE, path=Path("example.yaml"))
    assert [o.id for o in venue.objects] == ["c1", "t1", "b1", "c2", "c3", "p1", "k1"]
    backpack = venue.object("k1")
    chair = venue.object("c3")
    assert backpack.position == chair.position
    assert backpack.base_z == pytest.approx(0.45)  # on the seat
    assert venue.object("p1").posture == "seated"
    assert venue.occupied_seats() == {"c2", "c3"}


def test_user_written_file_loads_from_disk(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text(DESIGN_EXAMPLE)
    venue = load_venue(path)
    assert venue.source == path and venue.name == "room2"


_BASE = {
    "walls": "[[0, 0], [4, 0], [4, 4], [0, 4]]",
    "objects": "\n  - {id: c1, class: chair, pose: [1, 1, 0]}",
    "start": "{pose: [3, 3, 0]}",
}


def _venue_text(**parts: str) -> str:
    fields = {**_BASE, **parts}
    return "".join(f"{k}: {v}\n" for k, v in fields.items() if v is not None)


BAD_VENUES = [
    # (description, text, key named, object named, line)
    ("unknown class", _venue_text(objects="\n  - {id: c1, class: sofa, pose: [1, 1, 0]}"),
     "class", "c1", 3),
    ("object outside the walls",
     _venue_text(objects="\n  - {id: c1, class: chair, pose: [3.9, 1, 0]}"), "pose", "c1", 3),
    ("overlapping solids", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: b1, class: box, pose: [1.2, 1.1, 0]}")), "pose", "b1", 4),
    ("parent names no object", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: k1, class: backpack, parent: c9}")), "parent", "k1", 4),
    ("'on' instead of parent", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: k1, class: backpack, on: c1}")), "True", "k1", 4),
    ("unknown object key", _venue_text(objects="\n  - {id: c1, class: chair, pose: [1, 1, 0], "
                                               "colour: red}"), "colour", "c1", 3),
    ("missing pose", _venue_text(objects="\n  - {id: c1, class: chair}"), "pose", "c1", 3),
    ("short pose", _venue_text(objects="\n  - {id: c1, class: chair, pose: [1, 1]}"),
     "pose", "c1", 3),
    ("pose not a number", _venue_text(objects="\n  - {id: c1, class: chair, pose: [1, x, 0]}"),
     "pose", "c1", 3),
    ("negative size", _venue_text(objects="\n  - {id: c1, class: box, pose: [1, 1, 0], "
                                          "size: [0.5, -1, 0.5]}"), "size", "c1", 3),
    ("duplicate id", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: c1, class: chair, pose: [2.5, 1, 0]}")), "id", "c1", 4),
    ("posture on a chair", _venue_text(objects="\n  - {id: c1, class: chair, pose: [1, 1, 0], "
                                               "posture: seated}"), "posture", "c1", 3),
    ("person on a box", _venue_text(objects=(
        "\n  - {id: b1, class: box, pose: [1, 1, 0]}"
        "\n  - {id: p1, class: person, parent: b1}")), "parent", "p1", 4),
    ("child not on its parent", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: k1, class: backpack, pose: [3, 3, 0], parent: c1}")), "pose", "k1", 4),
    ("taller than the ceiling", _venue_text(objects="\n  - {id: b1, class: box, "
                                                    "pose: [1, 1, 0], size: [1, 1, 3]}"),
     "size", "b1", 3),
    ("unknown top-level key", _venue_text() + "lights: 3\n", "lights", None, 5),
    ("walls cross", _venue_text(walls="[[0, 0], [4, 4], [4, 0], [0, 4]]"), "walls", None, 1),
    ("start inside a chair", _venue_text(start="{pose: [1, 1, 0]}"), "pose", None, 4),
    ("start outside", _venue_text(start="{pose: [9, 9, 0]}"), "pose", None, 4),
    ("expected names no object", _venue_text() + "expected: {preferred: c7}\n", "preferred",
     None, 5),
    ("expected is not a seat", _venue_text(objects=(
        "\n  - {id: c1, class: chair, pose: [1, 1, 0]}"
        "\n  - {id: b1, class: box, pose: [2.5, 1, 0]}")) + "expected: {preferred: b1}\n",
     "preferred", None, 6),
    ("missing walls", _venue_text(walls=None), "walls", None, None),
    ("wall height not a number", _venue_text() + "wall_height: tall\n", "wall_height", None, 5),
    ("duplicate key", _venue_text() + "walls: [[0, 0], [1, 0], [1, 1]]\n", None, None, 5),
    ("drop outside the walls", _venue_text() + (
        "drops: [{id: d1, polygon: [[3, 3], [5, 3], [5, 5]], depth: 0.2}]\n"), "polygon", "d1",
     5),
    ("object over a drop", _venue_text() + (
        "drops: [{id: d1, polygon: [[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]], "
        "depth: 0.2}]\n"), "pose", "c1", 3),
    ("route outside", _venue_text() + "route: [[1, 3], [7, 3]]\n", "route", None, 5),
    ("not a mapping", "- just\n- a list\n", None, None, 1),
    ("broken YAML", "walls: [[0, 0], [4, 0]\nobjects: [\n", None, None, None),
]


@pytest.mark.parametrize(("description", "text", "key", "object_id", "line"), BAD_VENUES,
                         ids=[b[0] for b in BAD_VENUES])
def test_every_validation_error_names_file_line_object_and_key(
        description: str, text: str, key: str | None, object_id: str | None,
        line: int | None) -> None:
    with pytest.raises(VenueError) as info:
        parse_venue(text, path=Path("bad.yaml"))
    error = info.value
    message = str(error)
    assert message.startswith("bad.yaml"), message
    if key is not None:
        assert error.key == key and f"key '{key}'" in message, message
    if object_id is not None:
        assert error.object_id == object_id and f"object '{object_id}'" in message, message
    if line is not None:
        assert error.line == line and f"bad.yaml:{line}:" in message, message


def test_missing_file_and_unknown_venue_name() -> None:
    with pytest.raises(VenueError, match="no such venue file"):
        load_venue("room9")


def test_generated_venues_are_valid_and_seeded(tmp_path: Path) -> None:
    for seed in range(4):
        for size in (1, 6, 15):
            venue = generate_from_spec(f"cafe:size={size},seed={seed}")
            tables = [o for o in venue.objects if o.cls == "dining table"]
            assert len(tables) == size
            assert len(venue.seats()) >= 2 * size
        hall = generate_from_spec(f"floor:size=3,seed={seed}")
        assert len(hall.route) == 5 and hall.route[0] == hall.route[-1]  # a closed loop
    assert cafe(8, seed=3) == cafe(8, seed=3)
    assert cafe(8, seed=3) != cafe(8, seed=4)
    big = cafe(12, seed=1)
    venue = write_venue_yaml(big, tmp_path / "cafe.yaml")
    again = load_venue(tmp_path / "cafe.yaml")
    assert [o.id for o in venue.objects] == [o.id for o in again.objects]
    people = [o for o in venue.objects if o.cls == "person"]
    assert any(p.posture == "seated" for p in people)
    assert any(p.posture == "standing" for p in people)
    assert venue.occupied_seats()


def test_floor_route_runs_in_free_corridor() -> None:
    data = floor(3, seed=0)
    venue = generate_from_spec("floor:size=3,seed=0")
    solids = [o.footprint() for o in venue.objects if o.parent is None]
    for (x0, y0), (x1, y1) in zip(venue.route[:-1], venue.route[1:], strict=True):
        for s in np.linspace(0, 1, 50):
            p = Point(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
            # Waiting chairs line the core: the route passes them at 0.4 m or more (a
            # walker's shoulder half-width is about 0.25 m).
            assert min(solid.distance(p) for solid in solids) > 0.4
    assert data["name"] == venue.name


def test_bad_generator_spec() -> None:
    with pytest.raises(VenueError, match="bad generator parameter"):
        generate_from_spec("cafe:tables")
    with pytest.raises(VenueError, match="must be an integer"):
        generate_from_spec("cafe:size=many")
    with pytest.raises(VenueError, match="must be a number"):
        generate_from_spec("cafe:cell=wide")
    with pytest.raises(VenueError, match="the floor takes size=N, seed=N"):
        generate_from_spec("floor:cell=3")   # a café's knob
    with pytest.raises(VenueError, match=r"table cell must be 2\.3–4\.0 m"):
        generate_from_spec("cafe:size=4,cell=1.5")


def test_cafe_spacing_sets_the_chair_density() -> None:
    def density(cell: float) -> float:
        venue = generate_from_spec(f"cafe:size=9,seed=2,cell={cell}")
        return len(venue.seats()) / venue.outline().area

    sparse, default, dense = density(4.0), density(2.6), density(2.3)
    assert sparse < default < dense
    assert dense > 1.5 * sparse   # the knob spans a real range of densities


def test_cafe_loop_walks_the_free_band_along_the_walls() -> None:
    venue = generate_from_spec("cafe:size=8,seed=1,loop=1")
    assert venue.route[0] == venue.route[-1]            # a closed loop ...
    assert math.dist(venue.route[0], (venue.start.x, venue.start.y)) < 0.5  # ... from the start
    route = LineString(venue.route)
    inside = venue.outline().buffer(-0.4)
    assert inside.contains(route)
    for obj in venue.objects:
        if obj.parent is None:
            # Nobody stands on the route and no chair is in the way: 0.4 m leaves a walker's
            # shoulder half-width (0.25 m) with room to spare.
            assert obj.footprint().distance(route) > 0.4, obj.id
    assert not generate_from_spec("cafe:size=8,seed=1").route   # opt-in: scans stay scans


@pytest.mark.parametrize("family", ["row", "lounge", "classroom"])
def test_the_new_families_are_valid_and_seeded_for_every_seed(family: str) -> None:
    """Valid by construction: every seed and size loads (the loader checks overlaps, walls,
    parents); the same seed gives the same venue, another seed another."""
    from sim.venues.families import classroom, lounge, row

    make = {"row": row, "lounge": lounge, "classroom": classroom}[family]
    sizes = (3, 8, 14) if family == "row" else (1, 2, 4)
    for size in sizes:
        for seed in range(12):
            venue = generate_from_spec(f"{family}:size={size},seed={seed}")
            assert len(venue.seats()) >= 3
            free = [s for s in venue.seats() if s.id not in venue.occupied_seats()]
            assert len(free) >= 2, (family, size, seed)
    assert make(seed=5) == make(seed=5) and make(seed=5) != make(seed=6)


@pytest.mark.parametrize("spec", ["cafe:size=4", "row:size=8", "lounge:size=1",
                                  "lounge:size=2", "lounge:size=3", "classroom:size=2"])
def test_every_generated_seat_can_be_walked_to_from_the_start(spec: str) -> None:
    """A venue a cane user cannot cross is not a venue to study seat choice in: on the ground
    truth, every seat has an approach point that a 0.35 m body (the planner's) reaches from
    the start area's centre. (The lounge's middle groups once walled off its back couch.)"""
    from navigation.config import NavConfig
    from navigation.cspace import ConfigurationSpace
    from navigation.goal import approach_candidates
    from seatcane.config import SessionConfig
    from sim.groundtruth import rasterize_venue

    body = NavConfig().body_radius_m
    session = SessionConfig()
    for seed in range(8):
        venue = generate_from_spec(f"{spec},seed={seed}")
        cspace = ConfigurationSpace(rasterize_venue(venue, 0.05), body)
        start = np.array(venue.start.pose[:2])
        for seat in venue.seats():
            assert approach_candidates(cspace, np.array(seat.position),
                                       session.seat_radius(seat.cls), start,
                                       NavConfig().seat_reach_m), (spec, seed, seat.id)


def test_a_row_has_its_strangers_together_at_one_end() -> None:
    for seed in range(20):
        venue = generate_from_spec(f"row:size=8,seed={seed}")
        order = [s.id for s in sorted(venue.seats(), key=lambda s: s.x)]
        people = sorted(order.index(o.parent) for o in venue.objects if o.cls == "person")
        assert 1 <= len(people) <= 3
        assert people == list(range(len(people))) or people == list(range(8 - len(people), 8))


def test_lounge_strangers_stand_right_beside_an_armchair() -> None:
    for seed in range(10):
        venue = generate_from_spec(f"lounge:size=2,seed={seed}")
        standing = [o for o in venue.objects if o.cls == "person" and o.posture == "standing"]
        chairs = [o for o in venue.objects if o.cls == "chair"]
        assert standing
        for person in standing:
            nearest = min(math.hypot(person.x - c.x, person.y - c.y) for c in chairs)
            assert 0.6 - 1e-6 <= nearest <= 0.8 + 1e-6


def test_a_classroom_has_two_chairs_behind_every_desk_facing_the_front() -> None:
    venue = generate_from_spec("classroom:size=3,seed=1")
    desks = [o for o in venue.objects if o.cls == "dining table"]
    chairs = [o for o in venue.objects if o.cls == "chair"]
    assert len(desks) == 9 and len(chairs) == 18
    for desk in desks:
        behind = [c for c in chairs if abs(c.y - desk.y - 0.55) < 1e-6
                  and abs(c.x - desk.x) <= 0.3 + 1e-6]
        assert len(behind) == 2
        assert all(abs(c.yaw + math.pi / 2) < 1e-3 for c in behind)   # facing the front
