"""Ground-truth maps of a venue: what a perfect occupancy grid and a perfect object map would
hold. Used to test the mapping against, and to score and plan on a venue without mapping it.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from seatcane_common.grid import CellState, GridMap
from sim.venues.model import Venue

# Margin of unknown cells around the outer walls (m).
GRID_MARGIN_M = 0.3


def _fill(mask: np.ndarray, geometry: BaseGeometry, origin: tuple[float, float],
          resolution: float, value: int) -> None:
    polygons = getattr(geometry, "geoms", [geometry])
    for polygon in polygons:
        if not isinstance(polygon, Polygon) or polygon.is_empty:
            continue
        rings = [polygon.exterior, *polygon.interiors]
        pixels = [np.round((np.asarray(ring.coords) - origin) / resolution - 0.5).astype(
            np.int32) for ring in rings]
        # fillPoly with all rings fills the polygon minus its holes (even-odd).
        cv2.fillPoly(mask, pixels, value)


def object_positions(venue: Venue, T_world_venue: NDArray[np.float64]  # noqa: N803
                     ) -> tuple[dict[str, NDArray[np.float64]], list[str]]:
    """Every object's true floor position in a world frame (``T_world_venue`` maps venue
    coordinates into it), and which objects are seats."""
    truth_xy = {obj.id: (T_world_venue @ np.array([obj.x, obj.y, 0.0, 1.0]))[:2]
                for obj in venue.objects}
    return truth_xy, [obj.id for obj in venue.objects if obj.is_seat]


def rasterize_venue(venue: Venue, resolution: float = 0.05) -> GridMap:
    """The venue's true occupancy: walls (with their thickness), everything standing on the
    floor or sitting on a seat, and drops are occupied; the rest of the floor inside the walls
    is free; outside the walls is unknown. Cells are in the venue frame."""
    min_x, min_y, max_x, max_y = venue.bounds()
    margin = venue.wall_thickness + GRID_MARGIN_M
    origin = (min_x - margin, min_y - margin)
    width = math.ceil((max_x - min_x + 2 * margin) / resolution)
    height = math.ceil((max_y - min_y + 2 * margin) / resolution)
    states = np.full((height, width), CellState.UNKNOWN, dtype=np.int8)
    outline = venue.outline()
    _fill(states, outline, origin, resolution, CellState.FREE)
    ring = outline.buffer(venue.wall_thickness, join_style="mitre").difference(outline)
    _fill(states, ring, origin, resolution, CellState.OCCUPIED)
    for obj in venue.objects:
        _fill(states, obj.footprint(), origin, resolution, CellState.OCCUPIED)
    for drop in venue.drops:
        _fill(states, drop.shape(), origin, resolution, CellState.OCCUPIED)
    return GridMap(states, resolution, origin)
