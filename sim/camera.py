"""A RealSense D455-like RGB-D camera rendered by ray casting a venue.

Outputs depth in metres (float32, 0 = invalid) with the D455's failure modes (noise growing
with z², 1 mm quantisation, no depth beyond range, a left band without depth, dropped pixels at
depth edges and at random), a shaded colour image, and per-pixel instance and class labels
(ground truth, for the simulated detector and for evaluation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import Intrinsics
from sim.config import CameraConfig, RenderMode
from sim.errors import SimError
from sim.scene import LABELS, VenueScene, incidence

# Bounding boxes closer to the camera plane than this (m) are clipped there before projection.
_NEAR_PLANE_M = 0.01
# Extra pixels around each projected box: float32 rays must not slip past its edge.
_BOX_MARGIN_PX = 2
# Light levels of the shading table.
_LIGHT_LEVELS = 256
# The 12 edges of a box whose corners are listed x-major, then y, then z (scene._aabb_corners).
_BOX_EDGES = np.array([(a, b) for a in range(8) for b in range(a + 1, 8)
                       if bin(a ^ b).count("1") == 1])

# Noise is drawn from a bank of standard normals at a random offset per frame: drawing 400k
# fresh normals costs about 4 ms here, a slice costs 0.2 ms, and frames still get noise that is
# uncorrelated with the previous frame's (the offsets differ).
_NOISE_BANK_FACTOR = 4


@dataclass
class CameraImage:
    """One rendered RGB-D frame with its ground truth."""

    t: float
    depth: NDArray[np.float32]          # H×W metres, 0 = invalid
    color: NDArray[np.uint8] | None     # H×W×3 RGB
    instance: NDArray[np.int32]         # H×W index into venue.objects, −1 = structure or miss
    label: NDArray[np.int16]            # H×W index into sim.scene.LABELS, −1 = miss
    depth_true: NDArray[np.float32]     # H×W noise-free z-depth, inf on a miss
    T_venue_camera: NDArray[np.float64]  # 4×4, optical frame
    intrinsics: Intrinsics
    object_ids: tuple[str, ...] = field(default=())  # venue object id of each instance index

    def visible_objects(self) -> dict[str, int]:
        """Object id → number of pixels where it is the first surface hit."""
        counts = np.bincount(self.instance[self.instance >= 0].ravel(),
                             minlength=len(self.object_ids))
        return {self.object_ids[i]: int(c) for i, c in enumerate(counts) if c > 0}


class SimCamera:
    """Renders a :class:`VenueScene` from a 6-DoF optical-frame pose."""

    def __init__(self, scene: VenueScene, config: CameraConfig | None = None,
                 rng: np.random.Generator | None = None, nthreads: int = 0) -> None:
        self.config = config or CameraConfig()
        self.intrinsics = Intrinsics.from_fov(self.config.width, self.config.height,
                                              self.config.hfov_deg)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.nthreads = nthreads
        self._rays_cam = self.intrinsics.pixel_rays().reshape(-1, 3)
        self._inverse_ray_norm = (1.0 / np.linalg.norm(self._rays_cam, axis=1)).astype(np.float32)
        self.scene = scene
        pixels = self.config.width * self.config.height
        self._noise_bank = self.rng.standard_normal(pixels * _NOISE_BANK_FACTOR,
                                                    dtype=np.float32)
        self._uniform_bank = self.rng.random(pixels * _NOISE_BANK_FACTOR, dtype=np.float32)
        self._columns = np.broadcast_to(
            np.arange(self.config.width, dtype=np.float32)[None, :],
            (self.config.height, self.config.width))

    @property
    def scene(self) -> VenueScene:
        return self._scene

    @scene.setter
    def scene(self, scene: VenueScene) -> None:
        """A new scene (someone sat down, stepped in, left): its colours and object ids too
        (kept from the old scene, a new object's pixels would name nobody)."""
        self._scene = scene
        levels = np.arange(_LIGHT_LEVELS, dtype=np.float32) / (_LIGHT_LEVELS - 1)
        self._shade_table = (np.clip(scene.color_of_geometry, 0, 255)[:, None, :]
                             * levels[None, :, None]).astype(np.uint8).reshape(-1, 3)
        self._object_ids = tuple(obj.id for obj in scene.venue.objects)

    def _bank_slice(self, bank: NDArray[np.float32]) -> NDArray[np.float32]:
        pixels = self.config.width * self.config.height
        offset = int(self.rng.integers(0, bank.size - pixels))
        return bank[offset:offset + pixels]

    def render(self, T_venue_camera: NDArray[np.floating], t: float = 0.0) -> CameraImage:  # noqa: N803
        cfg = self.config
        height, width = cfg.height, cfg.width
        pose = np.asarray(T_venue_camera, dtype=np.float64)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise SimError(f"camera pose must be a finite 4×4 transform, got {pose.tolist()}")
        rotation = pose[:3, :3].astype(np.float32)
        directions = self._rays_cam @ rotation.T
        if cfg.renderer is RenderMode.HYBRID and self.scene.contains_viewpoint(pose[:3, 3]):
            t_hit, geometry_flat, cosine = self._cast_hybrid(pose, directions)
        else:
            hit = self.scene.cast(_rays(pose, directions), nthreads=self.nthreads)
            t_hit, geometry_flat = hit["t_hit"], hit["geometry"]
            cosine = incidence(hit["normals"], directions)
        z_true = t_hit.reshape(height, width)  # t along a z=1 ray is the z-depth
        geometry = geometry_flat.reshape(height, width)
        depth = self._noisy_depth(z_true)
        color = None
        if cfg.render_color:
            color = self._shade(geometry, cosine, z_true)
        return CameraImage(
            t=t,
            depth=depth,
            color=color,
            instance=self.scene.object_index_of_geometry[geometry],
            label=self.scene.label_of_geometry[geometry],
            depth_true=z_true,
            T_venue_camera=pose,
            intrinsics=self.intrinsics,
            object_ids=self._object_ids,
        )

    def _cast_hybrid(self, pose: NDArray[np.float64], directions: NDArray[np.float32]
                     ) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]]:
        """The empty room analytically, then objects only where their boxes project."""
        t_hit, geometry, cosine = self.scene.structure_hits(pose[:3, 3], directions)
        object_region = self._box_region(pose, self.scene.object_boxes)
        index = np.flatnonzero(object_region)
        if index.size:
            subset = _rays(pose, directions[index])
            hit = self.scene.cast_objects(subset, nthreads=self.nthreads)
            nearer = hit["t_hit"] < t_hit[index]
            chosen = index[nearer]
            t_hit[chosen] = hit["t_hit"][nearer]
            geometry[chosen] = hit["geometry"][nearer]
            cosine[chosen] = incidence(hit["normals"][nearer], subset[nearer, 3:])
        if len(self.scene.drop_boxes):
            # The floor has holes there: cast those pixels against the full scene.
            index = np.flatnonzero(self._box_region(pose, self.scene.drop_boxes))
            if index.size:
                subset = _rays(pose, directions[index])
                hit = self.scene.cast(subset, nthreads=self.nthreads)
                t_hit[index] = hit["t_hit"]
                geometry[index] = hit["geometry"]
                cosine[index] = incidence(hit["normals"], subset[:, 3:])
        return t_hit, geometry, cosine

    def _box_region(self, pose: NDArray[np.float64], boxes: NDArray[np.float64]
                    ) -> NDArray[np.bool_]:
        """Pixels whose rays may meet any of the boxes (M×8×3 corners, venue frame)."""
        k = self.intrinsics
        region = np.zeros((k.height, k.width), dtype=bool)
        if len(boxes) == 0:
            return region
        corners = (boxes - pose[:3, 3]) @ pose[:3, :3]  # venue → camera: Rᵀ(p − t)
        z = corners[..., 2]
        in_front = z >= _NEAR_PLANE_M
        rects: list[tuple[float, float, float, float]] = []
        whole = in_front.all(axis=1)
        if whole.any():
            c = corners[whole]
            u = c[..., 0] / c[..., 2] * k.fx + k.ppx
            v = c[..., 1] / c[..., 2] * k.fy + k.ppy
            rects.extend(zip(u.min(axis=1), u.max(axis=1), v.min(axis=1), v.max(axis=1),
                             strict=True))
        for box in np.flatnonzero(in_front.any(axis=1) & ~whole):
            # The box crosses the near plane: its visible part is bounded by its corners in
            # front and by where its edges cross the plane.
            points = [corners[box][in_front[box]]]
            for a, b in _BOX_EDGES:
                za, zb = z[box, a], z[box, b]
                if (za >= _NEAR_PLANE_M) != (zb >= _NEAR_PLANE_M):
                    s = (_NEAR_PLANE_M - za) / (zb - za)
                    points.append((corners[box, a] + s * (corners[box, b] - corners[box, a]))
                                  [None, :])
            p = np.vstack(points)
            u = p[:, 0] / p[:, 2] * k.fx + k.ppx
            v = p[:, 1] / p[:, 2] * k.fy + k.ppy
            rects.append((u.min(), u.max(), v.min(), v.max()))
        for u0, u1, v0, v1 in rects:
            c0 = max(int(np.floor(u0)) - _BOX_MARGIN_PX, 0)
            c1 = min(int(np.ceil(u1)) + _BOX_MARGIN_PX + 1, k.width)
            r0 = max(int(np.floor(v0)) - _BOX_MARGIN_PX, 0)
            r1 = min(int(np.ceil(v1)) + _BOX_MARGIN_PX + 1, k.height)
            if c1 > c0 and r1 > r0:
                region[r0:r1, c0:c1] = True
        return region

    def _noisy_depth(self, z_true: NDArray[np.float32]) -> NDArray[np.float32]:
        cfg = self.config
        finite = np.isfinite(z_true)
        z = np.where(finite, z_true, 0.0).astype(np.float32)
        noise = self._bank_slice(self._noise_bank).reshape(z.shape)
        depth = z + (cfg.depth_noise_k * z * z) * noise
        depth = np.round(depth / cfg.depth_unit_m) * cfg.depth_unit_m
        valid = finite & (depth >= cfg.min_range_m) & (depth <= cfg.max_range_m)
        if cfg.baseline_m > 0:
            # The left imager sees a band the right one does not: no stereo match there.
            band = self.intrinsics.fx * cfg.baseline_m / np.maximum(z, 1e-3)
            valid &= self._columns >= band
        uniform = self._bank_slice(self._uniform_bank).reshape(z.shape)
        if cfg.edge_jump_fraction > 0 and cfg.edge_invalid_probability > 0:
            edges = _depth_edges(z, cfg.edge_jump_fraction)
            valid &= ~(edges & (uniform < cfg.edge_invalid_probability))
        if cfg.dropout_fraction > 0:
            # A different slice of the same uniforms: 1 − u is independent of the edge test
            # only where the edge test did not fire, which is everywhere but at edges.
            valid &= (1.0 - uniform) >= cfg.dropout_fraction
        depth[~valid] = 0.0
        return depth.astype(np.float32, copy=False)

    def _shade(self, geometry: NDArray[np.int32], cosine: NDArray[np.float32],
               z_true: NDArray[np.float32]) -> NDArray[np.uint8]:
        """Lambertian shading under a light at the camera, plus ambient; far surfaces dim."""
        height, width = geometry.shape
        light = cosine * self._inverse_ray_norm
        light *= np.float32(0.65)
        light += np.float32(0.35)
        distance = np.nan_to_num(z_true.ravel(), posinf=10.0)
        light /= np.float32(1.0) + np.float32(0.03) * distance
        np.clip(light, 0.0, 1.0, out=light)
        # Colour = base colour × light, looked up in a table of 256 light levels per geometry
        # (np.take on a flat index is 5× faster than the float product here).
        index = (light * np.float32(255.0)).astype(np.int32)
        index += geometry.ravel() * np.int32(_LIGHT_LEVELS)
        return np.take(self._shade_table, index, axis=0).reshape(height, width, 3)


def _rays(pose: NDArray[np.float64], directions: NDArray[np.float32]) -> NDArray[np.float32]:
    """Open3D's ray layout: origin and direction per row (N×6, float32)."""
    rays = np.empty((directions.shape[0], 6), dtype=np.float32)
    rays[:, :3] = pose[:3, 3].astype(np.float32)
    rays[:, 3:] = directions
    return rays


def _depth_edges(z: NDArray[np.float32], fraction: float) -> NDArray[np.bool_]:
    """Pixels whose 4-neighbour differs in depth by more than ``fraction`` of their own."""
    edges = np.zeros(z.shape, dtype=bool)
    threshold = fraction * z
    dx = np.abs(np.diff(z, axis=1))
    dy = np.abs(np.diff(z, axis=0))
    edges[:, :-1] |= dx > threshold[:, :-1]
    edges[:, 1:] |= dx > threshold[:, 1:]
    edges[:-1, :] |= dy > threshold[:-1, :]
    edges[1:, :] |= dy > threshold[1:, :]
    return edges


__all__ = ["LABELS", "CameraImage", "SimCamera"]
