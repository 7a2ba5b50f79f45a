"""The in-memory venue: walls, objects with their resolved placement, the start area and the
expected seat. Built by ``sim.venues.loader`` (from YAML) or ``sim.venues.generate``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon

from sim.venues.classes import CLASSES, SEATED_PERSON_SIZE, ClassSpec, Shape

# Segments used to approximate circles and ellipses in footprints (a 32-gon is within 0.5 % of
# the circle's radius, far below the 5 cm grid the maps use).
CIRCLE_SEGMENTS = 8


@dataclass(frozen=True)
class VenueObject:
    """One object of a venue, with its placement resolved (children sit on their parent)."""

    id: str
    cls: str
    x: float
    y: float
    yaw: float  # the direction a seat faces, radians counter-clockwise from venue x
    size: tuple[float, float, float]  # width, depth, height (m)
    posture: str | None = None  # persons only: "seated" or "standing"
    parent: str | None = None
    base_z: float = 0.0  # height of the object's base above the floor (a bag on a seat: 0.45)
    line: int | None = None  # line in the venue file, for messages

    @property
    def spec(self) -> ClassSpec:
        return CLASSES[self.cls]

    @property
    def is_seat(self) -> bool:
        return self.spec.is_seat

    @property
    def top_z(self) -> float:
        return self.base_z + self.size[2]

    @property
    def position(self) -> tuple[float, float]:
        return (self.x, self.y)

    def footprint(self) -> Polygon:
        """The object's outline on the floor plane (venue frame)."""
        width, depth, _ = self.size
        shape = self.spec.shape
        if shape is Shape.CYLINDER or (shape is Shape.PERSON and self.posture != "seated"):
            outline = Point(0.0, 0.0).buffer(0.5, quad_segs=CIRCLE_SEGMENTS)
            outline = affinity.scale(outline, xfact=depth, yfact=width, origin=(0, 0))
        elif shape is Shape.WALL:
            # A wall's size is [length along its yaw, thickness, height].
            outline = shapely.box(-width / 2, -depth / 2, width / 2, depth / 2)
        else:
            # Local frame: x along the facing direction (depth), y across (width).
            outline = shapely.box(-depth / 2, -width / 2, depth / 2, width / 2)
        outline = affinity.rotate(outline, self.yaw, origin=(0, 0), use_radians=True)
        return affinity.translate(outline, self.x, self.y)

    def footprint_radius(self) -> float:
        """Radius of the circle around the centre that holds the footprint."""
        return 0.5 * math.hypot(self.size[0], self.size[1])


@dataclass(frozen=True)
class StartArea:
    """Where the user starts: a pose, a random yaw range and an optional area to start in."""

    x: float
    y: float
    yaw: float
    yaw_jitter: float = 0.0  # the start yaw is drawn uniformly in yaw ± yaw_jitter
    size: tuple[float, float] = (0.0, 0.0)  # width (across yaw) and depth of the grey area

    def sample(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """Draw a start pose (x, y, yaw) in the venue frame."""
        along = rng.uniform(-0.5, 0.5) * self.size[1]
        across = rng.uniform(-0.5, 0.5) * self.size[0]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        yaw = self.yaw + rng.uniform(-self.yaw_jitter, self.yaw_jitter)
        yaw = math.remainder(yaw, 2.0 * math.pi)
        return (self.x + c * along - s * across, self.y + s * along + c * across, yaw)

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)


@dataclass(frozen=True)
class Drop:
    """A part of the floor that lies lower than the rest (a step down, a sunken area)."""

    id: str
    polygon: tuple[tuple[float, float], ...]
    depth: float  # how far below the main floor (m)
    line: int | None = None

    def shape(self) -> Polygon:
        return Polygon(self.polygon)


@dataclass(frozen=True)
class Venue:
    """A room or floor the simulator can render, walk and score."""

    name: str
    walls: tuple[tuple[float, float], ...]  # closed polygon, counter-clockwise, metres
    wall_height: float
    objects: tuple[VenueObject, ...]
    start: StartArea
    expected_preferred: tuple[str, ...] = ()
    drops: tuple[Drop, ...] = ()
    wall_thickness: float = 0.10
    description: str = ""
    route: tuple[tuple[float, float], ...] = ()  # optional walking route (studies, loops)
    source: Path | None = field(default=None, compare=False)

    def outline(self) -> Polygon:
        return Polygon(self.walls)

    def bounds(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) of the walls' inner outline."""
        xs = [p[0] for p in self.walls]
        ys = [p[1] for p in self.walls]
        return (min(xs), min(ys), max(xs), max(ys))

    def with_person_seated(self, seat_id: str, person_id: str = "newcomer") -> Venue:
        """The venue after someone sits down on the seat (the session's seat-taken path)."""
        seat = self.object(seat_id)
        if not seat.is_seat:
            raise KeyError(f"{seat_id} is a {seat.cls}, not a seat")
        person = VenueObject(person_id, "person", seat.x, seat.y, seat.yaw, SEATED_PERSON_SIZE,
                             posture="seated", parent=seat.id)
        return replace(self, objects=(*self.objects, person))

    def with_person_standing(self, person_id: str, x: float, y: float, yaw: float) -> Venue:
        """The venue after someone steps in and stands at (x, y)."""
        person = VenueObject(person_id, "person", x, y, yaw, CLASSES["person"].size,
                             posture="standing")
        return replace(self, objects=(*self.objects, person))

    def without(self, object_id: str) -> Venue:
        """The venue after an object (a person who leaves) is gone."""
        self.object(object_id)   # a KeyError for an id the venue does not have
        return replace(self, objects=tuple(o for o in self.objects if o.id != object_id))

    def object(self, object_id: str) -> VenueObject:
        for obj in self.objects:
            if obj.id == object_id:
                return obj
        raise KeyError(object_id)

    def seats(self) -> list[VenueObject]:
        return [obj for obj in self.objects if obj.is_seat]

    def children_of(self, object_id: str) -> list[VenueObject]:
        return [obj for obj in self.objects if obj.parent == object_id]

    def occupied_seats(self) -> set[str]:
        """Seats with a person or a belonging on them (what a sighted person sees as taken)."""
        return {obj.parent for obj in self.objects if obj.parent is not None} & {
            seat.id for seat in self.seats()
        }
