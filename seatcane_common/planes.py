"""Planes: a RANSAC fit (NumPy, every hypothesis scored at once, drawing from the caller's
seeded generator), and the floor as seen from a camera."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class FloorPlane:
    """The floor in a camera's optical frame: a camera-frame point ``p`` lies
    ``normal · p + height_m`` above it (``normal``: the unit up vector in the camera frame;
    ``height_m``: the camera's height above the floor)."""

    normal: tuple[float, float, float]
    height_m: float

    @classmethod
    def from_pose(cls, T_world_camera: NDArray[np.float64],  # noqa: N803
                  floor_z: float = 0.0) -> FloorPlane:
        """The floor z = ``floor_z`` of a z-up world, seen from the camera at that pose."""
        up = np.asarray(T_world_camera, dtype=float)[2, :3]
        return cls((float(up[0]), float(up[1]), float(up[2])),
                   float(T_world_camera[2, 3]) - floor_z)

    def height(self, point: NDArray[np.floating]) -> float:
        """The height above the floor of one camera-frame point."""
        return float(np.dot(self.normal, point)) + self.height_m

    def heights(self, x: NDArray[np.floating], y: NDArray[np.floating],
                z: NDArray[np.floating]) -> NDArray[np.floating]:
        """Heights above the floor of camera-frame points given by coordinate arrays."""
        a, b, c = self.normal
        return a * x + b * y + c * z + self.height_m


def fit_plane(points: NDArray[np.float64], distance_m: float, iterations: int,
              rng: np.random.Generator
              ) -> tuple[tuple[float, float, float, float], NDArray[np.intp]] | None:
    """RANSAC: the plane ax + by + cz + d = 0 (unit normal) through three points that most
    points lie within ``distance_m`` of, and those points' indices; None when every sample
    is degenerate. All hypotheses are scored at once."""
    if len(points) < 3:
        return None
    picks = np.stack([rng.choice(len(points), 3, replace=False) for _ in range(iterations)])
    a, b, c = points[picks[:, 0]], points[picks[:, 1]], points[picks[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    usable = norms > 1e-9
    if not usable.any():
        return None
    normals = normals[usable] / norms[usable, None]
    offsets = -np.einsum("ij,ij->i", normals, a[usable])
    # (hypotheses × points) distances in chunks: bounded memory for large clouds.
    best_count, best = -1, 0
    for start in range(0, len(normals), 64):
        chunk = slice(start, start + 64)
        distances = np.abs(normals[chunk] @ points.T + offsets[chunk, None])
        counts = (distances <= distance_m).sum(axis=1)
        top = int(np.argmax(counts))
        if counts[top] > best_count:
            best_count, best = int(counts[top]), start + top
    normal, offset = normals[best], float(offsets[best])
    inliers = np.flatnonzero(np.abs(points @ normal + offset) <= distance_m)
    return (float(normal[0]), float(normal[1]), float(normal[2]), offset), inliers
