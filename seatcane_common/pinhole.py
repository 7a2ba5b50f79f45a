"""Pinhole intrinsics, one type for every stage: :class:`Intrinsics` (the fields of
pyrealsense2's ``rs.intrinsics``: ``ppx``/``ppy`` for the principal point) and the protocol
:class:`PinholeLike` that a real camera's own intrinsics object also satisfies.

Pixel (u, v) = (column, row) has its centre at integer coordinates, as in librealsense's
``rs2_project_point_to_pixel``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class PinholeLike(Protocol):
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def ppx(self) -> float: ...
    @property
    def ppy(self) -> float: ...


def camera_matrix(intrinsics: PinholeLike) -> NDArray[np.float64]:
    """The 3×3 camera matrix K."""
    return np.array([[intrinsics.fx, 0.0, intrinsics.ppx], [0.0, intrinsics.fy, intrinsics.ppy],
                     [0.0, 0.0, 1.0]])


def deproject(intrinsics: PinholeLike, u: NDArray[np.number], v: NDArray[np.number],
              z: NDArray[np.floating]) -> NDArray[np.float64]:
    """Pixel columns u, rows v (centres at integers) and z-depths → camera-frame points N×3."""
    z = np.asarray(z, dtype=np.float64)
    return np.column_stack([(np.asarray(u, dtype=np.float64) - intrinsics.ppx) / intrinsics.fx * z,
                            (np.asarray(v, dtype=np.float64) - intrinsics.ppy) / intrinsics.fy * z,
                            z])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics with the fields of pyrealsense2's ``rs.intrinsics``."""

    width: int
    height: int
    fx: float
    fy: float
    ppx: float
    ppy: float
    model: str = "none"  # rs.distortion: frames are used as if undistorted
    coeffs: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        """Square pixels, the principal point at the image centre."""
        focal = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, focal, focal, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def of(cls, intrinsics: PinholeLike) -> Intrinsics:
        """A copy of any pinhole-like object (a camera's ``rs.intrinsics``, say)."""
        return cls(int(intrinsics.width), int(intrinsics.height), float(intrinsics.fx),
                   float(intrinsics.fy), float(intrinsics.ppx), float(intrinsics.ppy))

    @property
    def K(self) -> NDArray[np.float64]:  # noqa: N802 - the usual name of the camera matrix
        return camera_matrix(self)

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.width / 2 / self.fx))

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2 * math.atan(self.height / 2 / self.fy))

    def project(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """Camera-frame points (N×3, z forward) → pixel coordinates (N×2)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        z = points[:, 2]
        return np.stack([points[:, 0] / z * self.fx + self.ppx,
                         points[:, 1] / z * self.fy + self.ppy], axis=1)

    def deproject(self, pixels: NDArray[np.floating], depth: NDArray[np.floating]
                  ) -> NDArray[np.float64]:
        """Pixel coordinates (N×2) and z-depths (N) → camera-frame points (N×3)."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        return deproject(self, pixels[:, 0], pixels[:, 1], np.asarray(depth).reshape(-1))

    def pixel_rays(self) -> NDArray[np.float32]:
        """Ray direction of every pixel in the camera frame, with z = 1 (H×W×3, float32)."""
        u = (np.arange(self.width, dtype=np.float64) - self.ppx) / self.fx
        v = (np.arange(self.height, dtype=np.float64) - self.ppy) / self.fy
        rays = np.empty((self.height, self.width, 3), dtype=np.float32)
        rays[:, :, 0] = u[None, :]
        rays[:, :, 1] = v[:, None]
        rays[:, :, 2] = 1.0
        return rays

    def to_json(self) -> dict[str, float | int]:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "ppx": self.ppx, "ppy": self.ppy}
