"""Seeded generators of larger venues, valid by construction (and validated all the same).

* ``cafe``: tables with chairs around them, seats along a wall, people seated and standing,
  backpacks on some chairs, laptops and cups on some tables — the crowded place where the
  paper's users most want help, and where chairs of one group sit close together.
* ``floor``: rooms on both sides of a corridor that loops around a central core, with a
  walking ``route`` around the loop — the venue for loop closure.

Each returns plain data in the venue-file format; :func:`generate_from_spec` validates it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry

from sim.errors import VenueError
from sim.venues.families import classroom, lounge, row
from sim.venues.loader import load_venue_file, venue_from_dict
from sim.venues.model import Venue, VenueObject

VenueData = dict[str, Any]

# Café layout (m): each table has a cell of this size, aisles included.
CAFE_CELL_M = 2.6
CAFE_MARGIN_M = 1.2       # free band along the walls (the start area is in it)
WALL_SEAT_PITCH_M = 0.9   # chairs along the back wall
STANDING_CLEARANCE_M = 0.35
# A table per cell: below 2.3 m the chairs of neighbouring tables (0.95 m from their table's
# centre, tables jittered ±0.15 m) can touch; above 4 m a café is a hall.
CAFE_MIN_CELL_M = 2.3
CAFE_MAX_CELL_M = 4.0
ROUTE_CLEARANCE_M = 0.5   # nobody stands this close to a walking route

# Floor layout (m).
ROOM_WIDTH_M = 4.0
ROOM_DEPTH_M = 4.0
CORRIDOR_M = 2.0
CORE_DEPTH_M = 4.0
DOOR_M = 1.0
WALL_THICKNESS_M = 0.12


def _r(value: float) -> float:
    return round(float(value), 3)


def _chairs_around(table_id: str, x: float, y: float, table_size: float, sides: list[int],
                   prefix: str) -> list[dict[str, Any]]:
    chairs = []
    reach = table_size / 2 + 0.1 + 0.225
    for k, side in enumerate(sides):
        angle = side * math.pi / 2
        cx, cy = x + reach * math.cos(angle), y + reach * math.sin(angle)
        chairs.append({"id": f"{prefix}{k}", "class": "chair",
                       "pose": [_r(cx), _r(cy), _r(math.remainder(angle + math.pi, 2 * math.pi))]})
    return chairs


def cafe(size: int = 8, seed: int = 0, *, cell: float = CAFE_CELL_M, loop: bool = False,
         seated_probability: float = 0.3, standing_people: int | None = None,
         backpack_probability: float = 0.15, table_item_probability: float = 0.4) -> VenueData:
    """A café with ``size`` tables, one per ``cell`` × ``cell`` metres (the chair density's
    knob); with ``loop``, a walking route around the room along the walls (for loop closure)."""
    if size < 1:
        raise VenueError("a café needs at least one table", key="size")
    if not CAFE_MIN_CELL_M <= cell <= CAFE_MAX_CELL_M:
        raise VenueError(f"a café's table cell must be {CAFE_MIN_CELL_M}–{CAFE_MAX_CELL_M} m "
                         f"(chairs of neighbouring tables would overlap below), got {cell}",
                         key="cell")
    rng = np.random.default_rng(seed)
    cols = max(1, math.ceil(math.sqrt(size * 1.4)))
    rows = math.ceil(size / cols)
    width = cols * cell + 2 * CAFE_MARGIN_M
    depth = rows * cell + 2 * CAFE_MARGIN_M + 0.6  # + a row of seats along the back
    objects: list[dict[str, Any]] = []
    seats: list[str] = []
    for index in range(size):
        r, c = divmod(index, cols)
        x = CAFE_MARGIN_M + (c + 0.5) * cell + rng.uniform(-0.15, 0.15)
        y = CAFE_MARGIN_M + (r + 0.5) * cell + rng.uniform(-0.15, 0.15)
        table_id = f"t{index}"
        objects.append({"id": table_id, "class": "dining table",
                        "pose": [_r(x), _r(y), 0.0], "size": [0.8, 0.8, 0.75]})
        count = int(rng.integers(2, 5))
        sides = sorted(rng.choice(4, size=count, replace=False).tolist())
        chairs = _chairs_around(table_id, x, y, 0.8, sides, f"c{index}_")
        objects.extend(chairs)
        seats.extend(chair["id"] for chair in chairs)
        if rng.random() < table_item_probability:
            item = "laptop" if rng.random() < 0.6 else "cup"
            objects.append({"id": f"{table_id}_{item}", "class": item, "parent": table_id,
                            "pose": [_r(x + rng.uniform(-0.15, 0.15)),
                                     _r(y + rng.uniform(-0.15, 0.15)),
                                     _r(rng.uniform(-math.pi, math.pi))]})
    # Seats along the back wall: the anchored ones.
    back_y = depth - 0.3
    count = int((width - 2 * CAFE_MARGIN_M) // WALL_SEAT_PITCH_M)
    for k in range(count):
        x = CAFE_MARGIN_M + (k + 0.5) * WALL_SEAT_PITCH_M
        chair_id = f"w{k}"
        objects.append({"id": chair_id, "class": "chair", "pose": [_r(x), _r(back_y), -1.5708]})
        seats.append(chair_id)
    # People and belongings on seats.
    for seat_id in seats:
        draw = rng.random()
        if draw < seated_probability:
            objects.append({"id": f"p_{seat_id}", "class": "person", "posture": "seated",
                            "parent": seat_id})
        elif draw < seated_probability + backpack_probability:
            objects.append({"id": f"bag_{seat_id}", "class": "backpack", "parent": seat_id})
    start = {"pose": [_r(width / 2), 0.6, 1.5708], "yaw_jitter": 3.1416, "size": [1.0, 0.5]}
    spacing = "" if cell == CAFE_CELL_M else f"_cell{cell:g}"
    data: VenueData = {
        "name": f"cafe_{size}_s{seed}{spacing}{'_loop' if loop else ''}",
        "description": f"generated café, {size} tables at {cell:g} m, seed {seed}",
        "walls": [[0, 0], [_r(width), 0], [_r(width), _r(depth)], [0, _r(depth)]],
        "wall_height": 3.0,
        "objects": objects,
        "start": start,
    }
    if loop:
        # Along the walls in the free band: the front and sides at half the band, the back in
        # front of the wall seats (their fronts are 0.53 m off the wall).
        front, back = CAFE_MARGIN_M / 2, depth - 0.6 - CAFE_MARGIN_M / 2
        left, right = CAFE_MARGIN_M / 2, width - CAFE_MARGIN_M / 2
        data["route"] = [[_r(x), _r(y)] for x, y in (
            (width / 2, front), (right, front), (right, back), (left, back), (left, front),
            (width / 2, front))]
    # Standing people in the aisles, placed where nothing else stands (nor on the route).
    wanted = standing_people if standing_people is not None else max(1, size // 3)
    _place_standing(data, wanted, rng)
    return data


def _place_standing(data: VenueData, wanted: int, rng: np.random.Generator) -> None:
    venue = venue_from_dict(data)
    taken: list[BaseGeometry] = [obj.footprint().buffer(STANDING_CLEARANCE_M)
                                 for obj in venue.objects]
    taken.append(Point(venue.start.x, venue.start.y).buffer(1.0))
    if venue.route:
        taken.append(LineString(venue.route).buffer(ROUTE_CLEARANCE_M))
    inner = venue.outline().buffer(-0.5)
    min_x, min_y, max_x, max_y = inner.bounds
    placed = 0
    for _ in range(200 * max(wanted, 1)):
        if placed >= wanted:
            break
        x, y = rng.uniform(min_x, max_x), rng.uniform(min_y, max_y)
        body = Point(x, y).buffer(0.3)
        if not inner.contains(body) or any(body.intersects(t) for t in taken):
            continue
        data["objects"].append({"id": f"standing{placed}", "class": "person",
                                "posture": "standing",
                                "pose": [_r(x), _r(y), _r(rng.uniform(-math.pi, math.pi))]})
        taken.append(body.buffer(STANDING_CLEARANCE_M))
        placed += 1


def _wall(wall_id: str, x0: float, y0: float, x1: float, y1: float) -> dict[str, Any]:
    length = math.hypot(x1 - x0, y1 - y0)
    return {"id": wall_id, "class": "wall",
            "pose": [_r((x0 + x1) / 2), _r((y0 + y1) / 2), _r(math.atan2(y1 - y0, x1 - x0))],
            "size": [_r(length), WALL_THICKNESS_M, 2.5]}


def floor(size: int = 3, seed: int = 0) -> VenueData:
    """A floor with ``size`` rooms on each side of a corridor loop around a central core."""
    if size < 1:
        raise VenueError("a floor needs at least one room per side", key="size")
    rng = np.random.default_rng(seed)
    width = size * ROOM_WIDTH_M + 2 * CORRIDOR_M
    height = 2 * ROOM_DEPTH_M + 2 * CORRIDOR_M + CORE_DEPTH_M
    t = WALL_THICKNESS_M / 2
    objects: list[dict[str, Any]] = []
    x_left, x_right = CORRIDOR_M, width - CORRIDOR_M
    bands = {"s": (0.0, ROOM_DEPTH_M, ROOM_DEPTH_M), "n": (height - ROOM_DEPTH_M, height,
                                                           height - ROOM_DEPTH_M)}
    wall_count = 0

    def add_wall(x0: float, y0: float, x1: float, y1: float) -> None:
        nonlocal wall_count
        objects.append(_wall(f"wall{wall_count}", x0, y0, x1, y1))
        wall_count += 1

    for side, (y_low, y_high, y_door) in bands.items():
        # Partitions between rooms (and at both ends of the band).
        for k in range(size + 1):
            x = x_left + k * ROOM_WIDTH_M
            add_wall(x, y_low + (t if side == "s" else 0.0), x, y_high - (t if side == "n"
                                                                           else 0.0))
        # The corridor-side wall, with one door per room.
        for k in range(size):
            x0 = x_left + k * ROOM_WIDTH_M
            door = x0 + ROOM_WIDTH_M / 2 + rng.uniform(-0.8, 0.8)
            add_wall(x0 + t, y_door, door - DOOR_M / 2, y_door)
            add_wall(door + DOOR_M / 2, y_door, x0 + ROOM_WIDTH_M - t, y_door)
            _furnish_room(objects, f"{side}{k}", x0, y_low, y_high, side, rng)
    # The core the corridor loops around.
    core_low = ROOM_DEPTH_M + CORRIDOR_M
    core_high = core_low + CORE_DEPTH_M
    add_wall(x_left, core_low, x_right, core_low)
    add_wall(x_left, core_high, x_right, core_high)
    add_wall(x_left, core_low + t, x_left, core_high - t)
    add_wall(x_right, core_low + t, x_right, core_high - t)
    _corridor_seats(objects, x_left, x_right, core_low, core_high, rng)
    mid_low = ROOM_DEPTH_M + CORRIDOR_M / 2
    mid_high = height - ROOM_DEPTH_M - CORRIDOR_M / 2
    route = [[CORRIDOR_M / 2, mid_low], [width - CORRIDOR_M / 2, mid_low],
             [width - CORRIDOR_M / 2, mid_high], [CORRIDOR_M / 2, mid_high],
             [CORRIDOR_M / 2, mid_low]]
    return {
        "name": f"floor_{size}_s{seed}",
        "description": f"generated floor, {size} rooms per side, corridor loop, seed {seed}",
        "walls": [[0, 0], [_r(width), 0], [_r(width), _r(height)], [0, _r(height)]],
        "wall_height": 2.5,
        "objects": objects,
        "start": {"pose": [_r(CORRIDOR_M / 2 + 0.5), _r(mid_low), 0.0], "yaw_jitter": 0.0},
        "route": [[_r(x), _r(y)] for x, y in route],
    }


def _corridor_seats(objects: list[dict[str, Any]], x_left: float, x_right: float,
                    core_low: float, core_high: float, rng: np.random.Generator) -> None:
    """Waiting chairs against the core's walls, every 2.5–3.5 m, facing the corridor: what a
    walker sees all along the loop (and what lets a map recognise where the loop closes)."""
    offset = WALL_THICKNESS_M / 2 + 0.25 + 0.02   # the chair's back 2 cm off the wall
    faces = [  # (start, end, fixed coordinate, along x?, yaw)
        (x_left + 0.6, x_right - 0.6, core_low - offset, True, -math.pi / 2),
        (x_left + 0.6, x_right - 0.6, core_high + offset, True, math.pi / 2),
        (core_low + 0.6, core_high - 0.6, x_left - offset, False, math.pi),
        (core_low + 0.6, core_high - 0.6, x_right + offset, False, 0.0),
    ]
    count = 0
    for start, end, fixed, along_x, yaw in faces:
        position = start + rng.uniform(0.0, 1.0)
        while position <= end:
            x, y = (position, fixed) if along_x else (fixed, position)
            objects.append({"id": f"corridor_c{count}", "class": "chair",
                            "pose": [_r(x), _r(y), _r(yaw)]})
            count += 1
            position += rng.uniform(2.5, 3.5)


def _furnish_room(objects: list[dict[str, Any]], room: str, x0: float, y_low: float,
                  y_high: float, side: str, rng: np.random.Generator) -> None:
    """A table with two chairs away from the door wall, sometimes a person on one of them."""
    cx = x0 + ROOM_WIDTH_M / 2 + rng.uniform(-0.6, 0.6)
    # Keep the furniture in the half of the room away from the corridor (and its door).
    cy = (y_low + 1.3) if side == "s" else (y_high - 1.3)
    objects.append({"id": f"{room}_t", "class": "dining table", "pose": [_r(cx), _r(cy), 0.0],
                    "size": [0.8, 0.8, 0.75]})
    chairs = _chairs_around(f"{room}_t", cx, cy, 0.8, [0, 2], f"{room}_c")
    objects.extend(chairs)
    if rng.random() < 0.4:
        objects.append({"id": f"{room}_p", "class": "person", "posture": "seated",
                        "parent": chairs[int(rng.integers(0, 2))]["id"]})
    if rng.random() < 0.5:
        box_x = x0 + (0.5 if rng.random() < 0.5 else ROOM_WIDTH_M - 0.5)
        box_y = y_low + 0.5 if side == "s" else y_high - 0.5
        objects.append({"id": f"{room}_b", "class": "box", "pose": [_r(box_x), _r(box_y), 0.0],
                        "size": [0.5, 0.5, 0.5]})


GENERATORS: dict[str, Callable[..., VenueData]] = {
    "cafe": cafe, "floor": floor, "row": row, "lounge": lounge, "classroom": classroom}
# What a spec may set, and as what: ``cafe:size=12,seed=3,cell=3.2,loop=1``.
GENERATOR_PARAMETERS: dict[str, dict[str, type]] = {
    "cafe": {"size": int, "seed": int, "cell": float, "loop": bool},
    "floor": {"size": int, "seed": int},
    "row": {"size": int, "seed": int},
    "lounge": {"size": int, "seed": int},
    "classroom": {"size": int, "seed": int},
}


def generate_from_spec(spec: str) -> Venue:
    """``cafe`` / ``floor`` / ``cafe:size=12,seed=3,cell=3,loop=1`` → a validated venue."""
    name, _, args = spec.partition(":")
    if name not in GENERATORS:
        raise VenueError(f"unknown generator {name!r} (known: {', '.join(GENERATORS)})")
    known = GENERATOR_PARAMETERS[name]
    params: dict[str, int | float | bool] = {}
    for part in filter(None, args.split(",")):
        key, sep, value = part.partition("=")
        key = "size" if key in ("tables", "rooms") else key
        if not sep or key not in known:
            raise VenueError(f"bad generator parameter {part!r} (the {name} takes "
                             f"{', '.join(f'{k}=N' for k in known)})", path=spec)
        kind = known[key]
        try:
            number = float(value) if kind is float else int(value)
        except ValueError:
            what = "a number" if kind is float else "an integer"
            raise VenueError(f"generator parameter {key} must be {what}, got {value!r}",
                             path=spec) from None
        params[key] = bool(number) if kind is bool else number
    return venue_from_dict(GENERATORS[name](**params), path=Path(f"<{spec}>"))


def write_venue_yaml(data: VenueData, path: Path) -> Venue:
    """Write generated venue data as a YAML file and return it loaded back (validated)."""
    venue_from_dict(data)  # refuse to write an invalid venue
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    except OSError as exc:
        raise VenueError(f"cannot write: {exc}", path=path) from exc
    return load_venue_file(path)


__all__ = ["GENERATORS", "VenueObject", "cafe", "classroom", "floor", "generate_from_spec",
           "lounge", "row", "write_venue_yaml"]
