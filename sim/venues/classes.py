"""What may stand in a venue: the COCO classes a detector can name and the plain obstacles it
cannot, each with a default size, the height a child sits at when placed on it, and a colour
for the simulated camera.

Sizes are [width, depth, height] in metres: width across the object's front, depth along the
direction it faces (its yaw), height from its base. They follow ordinary furniture (a dining
chair's seat is about 0.45 m high and 0.45 m wide; a café table about 0.75 m high).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Shape(Enum):
    """How the geometry builder draws a class (see ``sim/scene.py``)."""

    CHAIR = "chair"
    COUCH = "couch"
    BENCH = "bench"
    TABLE = "table"
    PERSON = "person"
    BOX = "box"
    CYLINDER = "cylinder"
    LAPTOP = "laptop"
    WALL = "wall"


@dataclass(frozen=True)
class ClassSpec:
    """Static facts about one venue class."""

    name: str
    shape: Shape
    size: tuple[float, float, float]
    detectable: bool          # a COCO detector has a label for it
    color: tuple[int, int, int]  # RGB used by the simulated colour camera
    surface_height: float | None = None  # where a child placed on it rests (seat, table top)
    is_seat: bool = False


_CLASSES: tuple[ClassSpec, ...] = (
    ClassSpec("chair", Shape.CHAIR, (0.45, 0.45, 0.90), True, (150, 90, 40), 0.45, True),
    ClassSpec("couch", Shape.COUCH, (1.80, 0.85, 0.85), True, (70, 90, 150), 0.42, True),
    ClassSpec("bench", Shape.BENCH, (1.20, 0.40, 0.45), True, (120, 100, 70), 0.45, True),
    ClassSpec("dining table", Shape.TABLE, (0.80, 0.80, 0.75), True, (180, 150, 110), 0.75),
    ClassSpec("person", Shape.PERSON, (0.50, 0.30, 1.70), True, (200, 160, 130)),
    ClassSpec("backpack", Shape.BOX, (0.30, 0.20, 0.45), True, (40, 120, 60)),
    ClassSpec("handbag", Shape.BOX, (0.30, 0.12, 0.25), True, (140, 30, 40)),
    ClassSpec("suitcase", Shape.BOX, (0.45, 0.25, 0.65), True, (50, 50, 60)),
    ClassSpec("laptop", Shape.LAPTOP, (0.33, 0.23, 0.22), True, (170, 170, 175)),
    ClassSpec("cell phone", Shape.BOX, (0.07, 0.15, 0.01), True, (20, 20, 20)),
    ClassSpec("cup", Shape.CYLINDER, (0.08, 0.08, 0.10), True, (230, 230, 220)),
    ClassSpec("book", Shape.BOX, (0.15, 0.22, 0.03), True, (160, 40, 120)),
    ClassSpec("box", Shape.BOX, (0.50, 0.50, 0.50), False, (190, 150, 90)),
    ClassSpec("bin", Shape.CYLINDER, (0.35, 0.35, 0.60), False, (90, 90, 100)),
    ClassSpec("pillar", Shape.BOX, (0.40, 0.40, 2.50), False, (200, 200, 195)),
    ClassSpec("wall", Shape.WALL, (1.00, 0.10, 2.50), False, (215, 210, 200)),
)

CLASSES: dict[str, ClassSpec] = {spec.name: spec for spec in _CLASSES}

# A seated person is shorter and reaches forward over the seat front (thighs and lower legs).
SEATED_PERSON_SIZE: tuple[float, float, float] = (0.50, 0.60, 1.30)

POSTURES = ("seated", "standing")

# Colours of the room's structure, for the colour camera.
STRUCTURE_COLORS: dict[str, tuple[int, int, int]] = {
    "floor": (120, 110, 100),
    "walls": (225, 220, 210),
    "ceiling": (240, 240, 240),
    "drop": (90, 85, 80),
}


def class_names() -> list[str]:
    """Every class a venue may use, in catalogue order."""
    return [spec.name for spec in _CLASSES]
