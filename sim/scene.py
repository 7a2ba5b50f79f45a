"""Triangle meshes of a venue and the Open3D ``RaycastingScene`` that holds them.

Objects are drawn with their real shape, because the camera, the detector's masks and the
occupancy grid all see shape: a chair is a seat on four legs with a back (the side the user
must not approach from), a table is a top on legs (the floor shows between them), a person
sits or stands. Walls are slabs with thickness outside the venue's outline, the floor and the
ceiling are the outline's polygon, and a drop is a pit in the floor with vertical sides.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

from seatcane_common.open3d_loader import o3d
from sim.venues.classes import STRUCTURE_COLORS, Shape, class_names
from sim.venues.model import Venue, VenueObject

# Open3D reports a ray that hits nothing with this geometry id.
INVALID_ID = 4294967295
# Facets used for cylinders and spheres: enough for a 5 cm grid and a 848×480 mask at room scale.
ROUND_RESOLUTION = 16

Mesh = Any  # open3d.geometry.TriangleMesh (Open3D ships no type stubs)


class Structure(Enum):
    """Parts of the venue that are not objects."""

    FLOOR = "floor"
    WALLS = "walls"
    CEILING = "ceiling"
    DROP = "drop"


# Label table used by the class image: the venue classes, then the structure parts.
LABELS: tuple[str, ...] = (*class_names(), *(s.value for s in Structure))
LABEL_INDEX: dict[str, int] = {name: i for i, name in enumerate(LABELS)}


def _box(
    length_x: float, width_y: float, height: float, center: tuple[float, float, float]
) -> Mesh:
    """Axis-aligned box in a local frame, given its size and the centre of its base."""
    box = o3d.geometry.TriangleMesh.create_box(length_x, width_y, height)
    box.translate((center[0] - length_x / 2, center[1] - width_y / 2, center[2]))
    return box


def _cylinder(radius_x: float, radius_y: float, height: float,
              center: tuple[float, float, float]) -> Mesh:
    cylinder = o3d.geometry.TriangleMesh.create_cylinder(
        radius=1.0, height=height, resolution=ROUND_RESOLUTION, split=1
    )
    vertices = np.asarray(cylinder.vertices)
    vertices[:, 0] *= radius_x
    vertices[:, 1] *= radius_y
    vertices[:, 2] += height / 2 + center[2]
    vertices[:, 0] += center[0]
    vertices[:, 1] += center[1]
    cylinder.vertices = o3d.utility.Vector3dVector(vertices)
    return cylinder


def _sphere(radius: float, center: tuple[float, float, float]) -> Mesh:
    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=radius,
                                                     resolution=ROUND_RESOLUTION // 2)
    sphere.translate(center)
    return sphere


def _merge(parts: list[Mesh]) -> Mesh:
    mesh = o3d.geometry.TriangleMesh()
    for part in parts:
        mesh += part
    return mesh


def _chair_parts(w: float, d: float, h: float) -> list[Mesh]:
    # Local frame: +x is where the seat faces, the back stands at −x.
    seat_top = 0.5 * h  # a 0.90 m chair has its seat at 0.45 m
    seat_thickness = 0.04 * h / 0.9
    leg = 0.04
    parts = [_box(d, w, seat_thickness, (0.0, 0.0, seat_top - seat_thickness))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_box(leg, leg, seat_top - seat_thickness,
                              (sx * (d / 2 - leg / 2), sy * (w / 2 - leg / 2), 0.0)))
    back_thickness = 0.05
    parts.append(_box(back_thickness, w, h - seat_top,
                      (-d / 2 + back_thickness / 2, 0.0, seat_top)))
    return parts


def _couch_parts(w: float, d: float, h: float) -> list[Mesh]:
    seat_top = 0.49 * h
    back_depth = 0.22 * d
    arm = min(0.18, 0.1 * w)
    return [
        _box(d, w, seat_top, (0.0, 0.0, 0.0)),
        _box(back_depth, w, h - seat_top, (-d / 2 + back_depth / 2, 0.0, seat_top)),
        _box(d - back_depth, arm, 0.2 * h, (back_depth / 2, w / 2 - arm / 2, seat_top)),
        _box(d - back_depth, arm, 0.2 * h, (back_depth / 2, -w / 2 + arm / 2, seat_top)),
    ]


def _bench_parts(w: float, d: float, h: float) -> list[Mesh]:
    top = 0.05
    leg = 0.06
    return [
        _box(d, w, top, (0.0, 0.0, h - top)),
        _box(d, leg, h - top, (0.0, w / 2 - 0.1, 0.0)),
        _box(d, leg, h - top, (0.0, -w / 2 + 0.1, 0.0)),
    ]


def _table_parts(w: float, d: float, h: float) -> list[Mesh]:
    top = 0.04
    leg = 0.05
    parts = [_box(d, w, top, (0.0, 0.0, h - top))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(_box(leg, leg, h - top,
                              (sx * (d / 2 - leg), sy * (w / 2 - leg), 0.0)))
    return parts


def _standing_person_parts(w: float, d: float, h: float) -> list[Mesh]:
    leg_height = 0.5 * h
    torso_height = 0.33 * h
    head_radius = 0.065 * h
    return [
        _cylinder(0.3 * d, 0.2 * w, leg_height, (0.0, 0.12 * w, 0.0)),
        _cylinder(0.3 * d, 0.2 * w, leg_height, (0.0, -0.12 * w, 0.0)),
        _cylinder(0.5 * d, 0.5 * w, torso_height, (0.0, 0.0, leg_height)),
        _sphere(head_radius, (0.0, 0.0, leg_height + torso_height + head_radius)),
    ]


def _seated_person_parts(w: float, d: float, h: float, seat_height: float) -> list[Mesh]:
    # Hips over the seat's centre, thighs forward over the seat front, shins down to the floor.
    thigh = 0.15
    torso_height = 0.45 * (h / 1.3)
    head_radius = 0.085 * (h / 1.3)
    hip_x = -0.1 * d
    knee_x = 0.42 * d
    return [
        _box(knee_x - hip_x, 0.85 * w, thigh, ((knee_x + hip_x) / 2, 0.0, seat_height)),
        _box(0.12, 0.7 * w, seat_height, (knee_x - 0.04, 0.0, 0.0)),
        _cylinder(0.22 * d, 0.45 * w, torso_height, (hip_x - 0.05, 0.0, seat_height + thigh)),
        _sphere(head_radius, (hip_x - 0.05, 0.0,
                              seat_height + thigh + torso_height + head_radius)),
    ]


def _laptop_parts(w: float, d: float, h: float) -> list[Mesh]:
    base = 0.02
    screen = _box(0.01, w, h - base, (-d / 2 + 0.005, 0.0, base))
    screen.rotate(_rotation_y(-0.25), center=(-d / 2, 0.0, base))  # screen leaned back 14°
    return [_box(d, w, base, (0.0, 0.0, 0.0)), screen]


def _rotation_y(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rotation_z(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def object_parts(obj: VenueObject, seat_height: float = 0.45) -> list[Mesh]:
    """The parts of one object's mesh (seat, legs, back…), in the venue frame."""
    w, d, h = obj.size
    shape = obj.spec.shape
    if shape is Shape.CHAIR:
        parts = _chair_parts(w, d, h)
    elif shape is Shape.COUCH:
        parts = _couch_parts(w, d, h)
    elif shape is Shape.BENCH:
        parts = _bench_parts(w, d, h)
    elif shape is Shape.TABLE:
        parts = _table_parts(w, d, h)
    elif shape is Shape.PERSON:
        if obj.posture == "seated":
            parts = _seated_person_parts(w, d, h, seat_height)
        else:
            parts = _standing_person_parts(w, d, h)
    elif shape is Shape.CYLINDER:
        parts = [_cylinder(d / 2, w / 2, h, (0.0, 0.0, 0.0))]
    elif shape is Shape.LAPTOP:
        parts = _laptop_parts(w, d, h)
    elif shape is Shape.WALL:
        parts = [_box(w, d, h, (0.0, 0.0, 0.0))]  # walls: length along yaw, thickness across
    else:
        parts = [_box(d, w, h, (0.0, 0.0, 0.0))]
    for part in parts:
        part.rotate(_rotation_z(obj.yaw), center=(0.0, 0.0, 0.0))
        part.translate((obj.x, obj.y, obj.base_z))
    return parts


def _polygon_mesh(polygon: Polygon, z: float, facing_up: bool) -> Mesh:
    """Triangulate a polygon (holes allowed) at height z."""
    triangles = shapely.constrained_delaunay_triangles(polygon)
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    for triangle in triangles.geoms:
        coords = list(triangle.exterior.coords)[:3]
        base = len(vertices)
        vertices.extend((x, y, z) for x, y in coords)
        ccw = shapely.Polygon(coords).exterior.is_ccw
        order = (0, 1, 2) if ccw == facing_up else (0, 2, 1)
        faces.append((base + order[0], base + order[1], base + order[2]))
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(vertices, dtype=np.float64)),
        o3d.utility.Vector3iVector(np.asarray(faces, dtype=np.int32)),
    )
    return mesh


def _extrude(polygon: Polygon, z0: float, z1: float) -> Mesh:
    """A prism: the polygon (holes allowed) from height z0 to z1, with its side faces."""
    mesh = _polygon_mesh(polygon, z1, facing_up=True)
    mesh += _polygon_mesh(polygon, z0, facing_up=False)
    rings = [polygon.exterior, *polygon.interiors]
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    for ring in rings:
        coords = list(ring.coords)
        for (x0, y0), (x1, y1) in itertools.pairwise(coords):
            base = len(vertices)
            vertices += [[x0, y0, z0], [x1, y1, z0], [x1, y1, z1], [x0, y0, z1]]
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    mesh += o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.asarray(vertices, dtype=np.float64)),
        o3d.utility.Vector3iVector(np.asarray(faces, dtype=np.int32)),
    )
    return mesh


def _wall_slabs(outline: tuple[tuple[float, float], ...], thickness: float, height: float
                ) -> Mesh:
    """The walls: a ring of the given thickness just outside the outline, mitred at corners."""
    inner = Polygon(outline)
    ring = inner.buffer(thickness, join_style="mitre", mitre_limit=10.0).difference(inner)
    return _extrude(ring, 0.0, height)


def _drop_sides(polygon: tuple[tuple[float, float], ...], depth: float) -> Mesh:
    parts = []
    n = len(polygon)
    for i in range(n):
        (x0, y0), (x1, y1) = polygon[i], polygon[(i + 1) % n]
        vertices = np.array([[x0, y0, 0.0], [x1, y1, 0.0], [x1, y1, -depth], [x0, y0, -depth]])
        faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
        parts.append(o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices),
                                               o3d.utility.Vector3iVector(faces)))
    return _merge(parts)


def incidence(normals: NDArray[np.float32], directions: NDArray[np.float32]
              ) -> NDArray[np.float32]:
    """|n·d| per ray: how squarely each ray meets the surface it hits."""
    return np.abs(np.einsum("ij,ij->i", normals, directions)).astype(np.float32, copy=False)


def _aabb_corners(mesh: Mesh) -> NDArray[np.float64]:
    """The 8 corners of a mesh's axis-aligned bounding box."""
    vertices = np.asarray(mesh.vertices)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                     for z in (low[2], high[2])])


@dataclass(frozen=True)
class GeometryInfo:
    """What a geometry id of the raycasting scene stands for."""

    label: str               # class name or structure part
    object_index: int        # index into venue.objects, or −1 for structure
    color: tuple[int, int, int]


class VenueScene:
    """A venue's meshes in an Open3D ``RaycastingScene`` (venue frame, z up).

    Each object is one geometry, so a ray's geometry id names the object it hit; the walls, the
    floor, the ceiling and the drops are one geometry each.
    """

    def __init__(self, venue: Venue, *, with_ceiling: bool = True) -> None:
        self.venue = venue
        self.with_ceiling = with_ceiling
        self.scene = o3d.t.geometry.RaycastingScene()
        # The objects alone: the hybrid renderer computes the room's prism analytically and
        # casts rays only where an object may be (see :meth:`structure_hits`).
        self.object_scene = o3d.t.geometry.RaycastingScene()
        self.meshes: list[Mesh] = []
        self.info: list[GeometryInfo] = []
        seat_heights = {
            obj.id: obj.size[2] * 0.5 for obj in venue.objects if obj.is_seat
        }
        boxes: list[NDArray[np.float64]] = []
        for index, obj in enumerate(venue.objects):
            seat_height = seat_heights.get(obj.parent or "", 0.45)
            parts = object_parts(obj, seat_height)
            mesh = _merge(parts)
            self._add(mesh, GeometryInfo(obj.cls, index, obj.spec.color))
            object_id = self.object_scene.add_triangles(
                o3d.t.geometry.TriangleMesh.from_legacy(mesh))
            assert object_id == index
            # One box per part: a chair's legs and back bound far fewer pixels than its box.
            boxes.extend(_aabb_corners(part) for part in parts)
        outline = venue.outline()
        floor = outline
        for drop in venue.drops:
            floor = floor.difference(drop.shape())
        self.floor_id = self._add(_polygon_mesh(floor, 0.0, facing_up=True),
                                  GeometryInfo(Structure.FLOOR.value, -1,
                                               STRUCTURE_COLORS["floor"]))
        self.walls_id = self._add(_wall_slabs(venue.walls, venue.wall_thickness,
                                              venue.wall_height),
                                  GeometryInfo(Structure.WALLS.value, -1,
                                               STRUCTURE_COLORS["walls"]))
        self.ceiling_id: int | None = None
        if with_ceiling:
            self.ceiling_id = self._add(
                _polygon_mesh(outline, venue.wall_height, facing_up=False),
                GeometryInfo(Structure.CEILING.value, -1, STRUCTURE_COLORS["ceiling"]))
        drop_boxes = []
        for drop in venue.drops:
            pit = _polygon_mesh(drop.shape(), -drop.depth, facing_up=True)
            pit += _drop_sides(drop.polygon, drop.depth)
            self._add(pit, GeometryInfo(Structure.DROP.value, -1, STRUCTURE_COLORS["drop"]))
            drop_boxes.append(_aabb_corners(pit))
        self.object_boxes = np.array(boxes, dtype=np.float64).reshape(-1, 8, 3)
        self.drop_boxes = np.array(drop_boxes, dtype=np.float64).reshape(-1, 8, 3)
        # The room's prism for the analytic structure: its edges and their inward normals.
        walls = np.asarray(venue.walls, dtype=np.float64)
        self._edge_start = walls
        self._edge_vector = np.roll(walls, -1, axis=0) - walls
        lengths = np.linalg.norm(self._edge_vector, axis=1)
        # Counter-clockwise outline: the inside is to the left of each edge.
        self._edge_normal = np.column_stack([-self._edge_vector[:, 1], self._edge_vector[:, 0],
                                             np.zeros(len(walls))]) / lengths[:, None]
        self._outline = outline
        # The fast path numbers faces in int8: rooms with more walls take the general path.
        self._convex = bool(outline.convex_hull.area - outline.area < 1e-9
                            and len(venue.walls) <= 120)
        # Lookup tables indexed by geometry id (the last entry stands for a miss).
        count = len(self.info)
        self.object_index_of_geometry = np.array(
            [g.object_index for g in self.info] + [-1], dtype=np.int32)
        self.label_of_geometry = np.array(
            [LABEL_INDEX[g.label] for g in self.info] + [-1], dtype=np.int16)
        self.color_of_geometry = np.array(
            [g.color for g in self.info] + [(0, 0, 0)], dtype=np.float32)
        self.miss_index = count

    def _add(self, mesh: Mesh, info: GeometryInfo) -> int:
        mesh.compute_triangle_normals()
        geometry_id = self.scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
        assert geometry_id == len(self.info)
        self.meshes.append(mesh)
        self.info.append(info)
        return int(geometry_id)

    def contains_viewpoint(self, origin: NDArray[np.floating]) -> bool:
        """Whether the analytic structure applies: the origin is inside the room's prism."""
        return bool(0.0 < origin[2] < self.venue.wall_height
                    and self._outline.contains(shapely.Point(float(origin[0]),
                                                             float(origin[1]))))

    def structure_hits(self, origin: NDArray[np.floating], directions: NDArray[np.float32]
                       ) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]]:
        """First hit of each ray with the empty room (floor, walls, ceiling), analytically.

        The room is a prism: its outline extruded from the floor to the wall height. Seen from
        inside, a ray leaves it through the nearest of the floor plane, the ceiling plane and
        the outline's edges, so no mesh is needed. Drops are not handled here (their pixels are
        ray cast against the full scene). Returns (t, geometry id, unit normal) per ray; t is
        in units of the direction's length, as Open3D's. The third array is |n·d|, the
        incidence of each ray on the surface it hits (for shading).
        """
        ox, oy, oz = (float(v) for v in origin)
        if self._convex:
            return self._convex_structure_hits(ox, oy, oz, directions)
        dx = np.ascontiguousarray(directions[:, 0])
        dy = np.ascontiguousarray(directions[:, 1])
        dz = np.ascontiguousarray(directions[:, 2])
        inf = np.float32(np.inf)
        count = dz.size
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse_dz = np.float32(1.0) / dz
            best = np.float32(-oz) * inverse_dz
            best[dz >= 0] = inf
            part = np.full(count, self.floor_id, dtype=np.int32)
            if self.ceiling_id is not None:
                ceiling = np.float32(self.venue.wall_height - oz) * inverse_dz
                nearer = (dz > 0) & (ceiling < best)
                np.copyto(best, ceiling, where=nearer)
                part[nearer] = self.ceiling_id
            edge = np.full(count, -1, dtype=np.int64)
            for k in range(len(self._edge_start)):
                ex, ey = (np.float32(v) for v in self._edge_vector[k])
                wx = np.float32(self._edge_start[k, 0] - ox)
                wy = np.float32(self._edge_start[k, 1] - oy)
                denominator = dx * ey - dy * ex
                t = (wx * ey - wy * ex) / denominator
                along = (wx * dy - wy * dx) / denominator
                hit = (t > 0) & (along >= 0) & (along <= 1) & (t < best)
                np.copyto(best, t, where=hit)
                np.copyto(edge, k, where=hit)
        normals = np.zeros((count, 3), dtype=np.float32)
        normals[:, 2] = np.where(part == self.floor_id, 1.0, -1.0)
        on_wall = edge >= 0
        normals[on_wall] = self._edge_normal[edge[on_wall]]
        part[on_wall] = self.walls_id
        return best, part, incidence(normals, directions)

    def _convex_structure_hits(self, ox: float, oy: float, oz: float,
                               directions: NDArray[np.float32]
                               ) -> tuple[NDArray[np.float32], NDArray[np.int32],
                                          NDArray[np.float32]]:
        """The convex room: the exit face is the one approached fastest.

        For each face, r = (rate of approach along the ray) / (distance to the face); a ray
        leaves a convex prism through the face with the largest r, at t = 1 / r. One small
        matrix product and a running maximum, no masked operations.
        """
        distance = ((ox - self._edge_start[:, 0]) * self._edge_normal[:, 0]
                    + (oy - self._edge_start[:, 1]) * self._edge_normal[:, 1])
        rates = [-self._edge_normal[k] / distance[k] for k in range(len(distance))]
        rates.append(np.array([0.0, 0.0, -1.0 / oz]))  # the floor
        if self.ceiling_id is not None:
            rates.append(np.array([0.0, 0.0, 1.0 / (self.venue.wall_height - oz)]))
        matrix = np.asarray(rates, dtype=np.float32)
        approach = matrix @ np.ascontiguousarray(directions.T)
        fastest = approach.max(axis=0)
        # The first face reaching the maximum (a ray through a corner ties two faces).
        face = np.zeros(fastest.size, dtype=np.int8)
        found = approach[0] == fastest
        for k in range(1, len(rates)):
            first = (approach[k] == fastest) & ~found
            face += first.view(np.int8) * np.int8(k)
            found |= first
        with np.errstate(divide="ignore"):
            t_hit = np.float32(1.0) / fastest
        geometry_table = np.array([self.walls_id] * len(distance) + [self.floor_id]
                                  + ([self.ceiling_id] if self.ceiling_id is not None else []),
                                  dtype=np.int32)
        # |n·d| = rate × distance to the face: the shading term, without per-pixel normals.
        face_distance = np.concatenate([distance, [oz, self.venue.wall_height - oz]])
        incidence = fastest * face_distance[: len(rates)].astype(np.float32)[face]
        return t_hit, geometry_table[face], incidence

    def cast_objects(self, rays: NDArray[np.float32], nthreads: int = 0
                     ) -> dict[str, NDArray[Any]]:
        """Like :meth:`cast`, against the objects only (geometry ids are the same)."""
        return self._cast(self.object_scene, rays, nthreads)

    def cast(self, rays: NDArray[np.float32], nthreads: int = 0) -> dict[str, NDArray[Any]]:
        """Cast rays (N×6 float32: origin, direction) and return numpy arrays.

        ``t_hit`` is in units of each direction's length (inf on a miss); ``geometry`` is the
        geometry id with misses mapped to :attr:`miss_index`; ``normals`` are unit normals.
        """
        return self._cast(self.scene, rays, nthreads)

    def _cast(self, scene: Any, rays: NDArray[np.float32], nthreads: int
              ) -> dict[str, NDArray[Any]]:
        result = scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays)),
                                 nthreads=nthreads)
        geometry = result["geometry_ids"].numpy().astype(np.int32)
        geometry[geometry == np.int32(-1)] = self.miss_index  # INVALID_ID as int32
        return {
            "t_hit": result["t_hit"].numpy(),
            "geometry": geometry,
            "normals": result["primitive_normals"].numpy(),
        }
