"""Data association as pure functions: class compatibility, Mahalanobis gating, and a joint
assignment per frame (two detections of one frame never go to one landmark)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

SEAT_ROLE = "seat"
# A gated-out pair costs this much: the assignment never picks it over leaving both free.
_FORBIDDEN = 1e9


def compatible(observed_cls: str, observed_role: str, landmark_cls: str, landmark_role: str,
               seats_interchangeable: bool = True) -> bool:
    """May an observation of this class be the landmark of that class?"""
    if observed_cls == landmark_cls:
        return True
    return seats_interchangeable and observed_role == landmark_role == SEAT_ROLE


def mahalanobis2(innovation: NDArray[np.float64], covariance: NDArray[np.float64]) -> float:
    """νᵀ S⁻¹ ν for a 2-D innovation (closed form: this runs for every gated pair)."""
    a, b, d = float(covariance[0, 0]), float(covariance[0, 1]), float(covariance[1, 1])
    det = a * d - b * b
    if det <= 0.0:
        return float("inf")
    x, y = float(innovation[0]), float(innovation[1])
    return (d * x * x - 2.0 * b * x * y + a * y * y) / det


def assign(costs: NDArray[np.float64], gate: float) -> list[tuple[int, int]]:
    """The pairs (row, column) of least total cost with every pair inside the gate.

    ``costs`` holds the squared Mahalanobis distance of each observation (row) to each
    candidate (column), ``inf`` where incompatible. Rows left out are new objects.
    """
    if costs.size == 0:
        return []
    finite = np.where(costs <= gate, costs, _FORBIDDEN)
    rows, cols = linear_sum_assignment(finite)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if finite[r, c] <= gate]


def information_fuse(mean_a: NDArray[np.float64], cov_a: NDArray[np.float64],
                     mean_b: NDArray[np.float64], cov_b: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two independent Gaussian estimates of one point, fused (a Kalman update with H = I)."""
    gain = cov_a @ np.linalg.inv(cov_a + cov_b)
    mean = mean_a + gain @ (mean_b - mean_a)
    cov = (np.eye(2) - gain) @ cov_a
    return mean, 0.5 * (cov + cov.T)
