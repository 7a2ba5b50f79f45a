"""More kinds of venue than the paper's rooms and the café, seeded and valid by construction
(validated all the same, by ``generate_from_spec``):

* ``row``: a waiting or lecture room — a row of chairs along the back wall, strangers seated
  at one end, a bag on a chair; the seats away from them are the ones to take.
* ``lounge``: couches against the walls, armchairs round coffee tables in the middle, people
  standing about (some right beside a seat).
* ``classroom``: rows of desks, two chairs behind each, students seated at some.

Plain data in the venue-file format, as ``sim.venues.generate``'s generators return.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from shapely.geometry import Point

from sim.errors import VenueError
from sim.venues.loader import venue_from_dict

VenueData = dict[str, Any]
CHAIR_PITCH_M = 0.6        # chairs of a row, centre to centre (a 0.45 m chair, a hand apart)
ROW_MARGIN_M = 1.0
FACING_SOUTH = -math.pi / 2
FACING_NORTH = math.pi / 2


def _r(value: float) -> float:
    return round(float(value), 3)


def _seated(objects: list[dict[str, Any]], seat_id: str) -> None:
    objects.append({"id": f"p_{seat_id}", "class": "person", "posture": "seated",
                    "parent": seat_id})


def _room(name: str, description: str, width: float, depth: float,
          objects: list[dict[str, Any]], start: dict[str, Any]) -> VenueData:
    return {"name": name, "description": description,
            "walls": [[0, 0], [_r(width), 0], [_r(width), _r(depth)], [0, _r(depth)]],
            "wall_height": 3.0, "objects": objects, "start": start}


def row(size: int = 8, seed: int = 0) -> VenueData:
    """``size`` chairs along the back wall of a room 4.5 m deep; one to three strangers
    seated together at one end, a backpack on a chair somewhere; two chairs always free."""
    if size < 3:
        raise VenueError("a row needs at least three chairs", key="size")
    rng = np.random.default_rng(seed)
    width = size * CHAIR_PITCH_M + 2 * ROW_MARGIN_M
    depth = 4.5
    objects: list[dict[str, Any]] = []
    for k in range(size):
        objects.append({"id": f"r{k}", "class": "chair",
                        "pose": [_r(ROW_MARGIN_M + (k + 0.5) * CHAIR_PITCH_M), _r(depth - 0.3),
                                 FACING_SOUTH]})
    strangers = int(rng.integers(1, min(3, size - 2) + 1))   # two chairs always free
    at_left = bool(rng.random() < 0.5)
    taken = list(range(strangers)) if at_left else list(range(size - strangers, size))
    for k in taken:
        _seated(objects, f"r{k}")
    free = [k for k in range(size) if k not in taken]
    if len(free) > 2:   # a bag where it still leaves two chairs free
        bag = int(rng.choice(free))
        objects.append({"id": f"bag_r{bag}", "class": "backpack", "parent": f"r{bag}"})
    start = {"pose": [_r(width / 2 + rng.uniform(-0.5, 0.5)), 0.7, FACING_NORTH],
             "yaw_jitter": 3.1416, "size": [1.0, 0.4]}
    return _room(f"row_{size}_s{seed}", f"generated row of {size} chairs along a wall, "
                 f"seed {seed}", width, depth, objects, start)


def lounge(size: int = 2, seed: int = 0) -> VenueData:
    """``size`` groups of two armchairs round a coffee table in the middle, a couch against
    each side wall and the back wall, and people standing about."""
    if size < 1:
        raise VenueError("a lounge needs at least one group", key="size")
    rng = np.random.default_rng(seed)
    # Aisles a cane user walks: a group (two 0.45 m armchairs 1.8 m apart) spans 2.25 m, so
    # 3.5 m apart, moved by at most 0.1 m, the groups leave at least 1.05 m between them, and
    # 1.1 m to the side couches' fronts. (With 3 m and 0.2 m, the back couch was walled off
    # for a 0.7 m body in 6 of 20 lounges.)
    group_m, jitter, aisle_m = 3.5, 0.1, 1.1
    couch_front_m = 0.5 + 0.85 / 2
    width = max(7.0, (size - 1) * group_m + 2 * (couch_front_m + aisle_m + 1.125 + jitter))
    depth = 7.0
    objects: list[dict[str, Any]] = [
        {"id": "couch_back", "class": "couch",
         "pose": [_r(width / 2), _r(depth - 0.5), FACING_SOUTH]},
        {"id": "couch_left", "class": "couch", "pose": [0.5, _r(depth / 2 + 0.5), 0.0]},
        {"id": "couch_right", "class": "couch",
         "pose": [_r(width - 0.5), _r(depth / 2 + 0.5), math.pi]}]
    seats = ["couch_back", "couch_left", "couch_right"]
    for g in range(size):
        x = (width - size * group_m) / 2 + (g + 0.5) * group_m + rng.uniform(-jitter, jitter)
        y = 3.6 + rng.uniform(-0.2, 0.2)
        objects.append({"id": f"ct{g}", "class": "dining table", "pose": [_r(x), _r(y), 0.0],
                        "size": [0.9, 0.5, 0.45]})
        for side, dx in (("a", -0.9), ("b", 0.9)):
            objects.append({"id": f"arm{g}{side}", "class": "chair",
                            "pose": [_r(x + dx), _r(y), 0.0 if dx < 0 else math.pi]})
            seats.append(f"arm{g}{side}")
    # Strangers: some seated, some standing right beside a seat (within 0.6–0.9 m of it).
    for seat_id in seats:
        if rng.random() < 0.25:
            _seated(objects, seat_id)
    data = _room(f"lounge_{size}_s{seed}", f"generated lounge of {size} groups, seed {seed}",
                 width, depth, objects, {"pose": [_r(width / 2), 0.7, FACING_NORTH],
                                         "yaw_jitter": 3.1416, "size": [1.0, 0.4]})
    standing = 0
    by_id = {obj["id"]: obj for obj in objects}
    for seat_id in rng.permutation([s for s in seats if s.startswith("arm")]).tolist():
        if standing >= max(1, size):
            break
        sx, sy, _ = by_id[seat_id]["pose"]
        # Beside the armchair (its left or right, 0.6–0.8 m off), where nothing stands.
        offsets = [(0.0, sign * rng.uniform(0.6, 0.8)) for sign in rng.permutation([-1, 1])]
        spot = _free_spot(data, [(sx + dx, sy + dy) for dx, dy in offsets])
        if spot is not None:
            objects.append({"id": f"standing{standing}", "class": "person",
                            "posture": "standing",
                            "pose": [_r(spot[0]), _r(spot[1]),
                                     _r(rng.uniform(-math.pi, math.pi))]})
            standing += 1
    return data


def _free_spot(data: VenueData, candidates: list[tuple[float, float]]
               ) -> tuple[float, float] | None:
    """The first candidate where a standing person (0.3 m round) touches nothing and stays
    inside the walls, or None."""
    venue = venue_from_dict(data)
    taken = [obj.footprint().buffer(0.05) for obj in venue.objects]
    inner = venue.outline().buffer(-0.35)
    for x, y in candidates:
        body = Point(x, y).buffer(0.3)
        if inner.contains(body) and not any(body.intersects(t) for t in taken):
            return (x, y)
    return None


def classroom(size: int = 3, seed: int = 0) -> VenueData:
    """``size`` rows of three desks (1.2 × 0.5 m), two chairs behind each, facing the front
    wall; students seated at some; the user enters at the back."""
    if size < 1:
        raise VenueError("a classroom needs at least one row", key="size")
    rng = np.random.default_rng(seed)
    desks, pitch_x, pitch_y = 3, 2.0, 1.6
    width = desks * pitch_x + 1.6
    depth = size * pitch_y + 3.2
    objects: list[dict[str, Any]] = []
    seats = []
    for r in range(size):
        y = 1.6 + r * pitch_y
        for d in range(desks):
            x = 0.8 + (d + 0.5) * pitch_x
            # Facing the students (north): its 1.2 m width runs across the room.
            objects.append({"id": f"d{r}_{d}", "class": "dining table",
                            "pose": [_r(x), _r(y), FACING_NORTH], "size": [1.2, 0.5, 0.75]})
            for side, dx in (("l", -0.3), ("r", 0.3)):
                chair = f"c{r}_{d}{side}"
                objects.append({"id": chair, "class": "chair",
                                "pose": [_r(x + dx), _r(y + 0.55), FACING_SOUTH]})
                seats.append(chair)
    for seat_id in seats:
        if rng.random() < 0.35:
            _seated(objects, seat_id)
    start = {"pose": [_r(width / 2 + rng.uniform(-0.5, 0.5)), _r(depth - 0.6), FACING_SOUTH],
             "yaw_jitter": 3.1416, "size": [1.0, 0.4]}
    return _room(f"classroom_{size}_s{seed}", f"generated classroom of {size} rows, seed "
                 f"{seed}", width, depth, objects, start)
