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


def capped_covariance(covariance: NDArray[np.float64], max_sd_m: float | None
                      ) -> NDArray[np.float64]:
    """The covariance with no axis wider than ``max_sd_m`` (None: as it is)."""
    if max_sd_m is None:
        return covariance
    values, vectors = np.linalg.eigh(0.5 * (covariance + covariance.T))
    clipped = np.minimum(values, max_sd_m**2)
    return np.asarray((vectors * clipped) @ vectors.T, dtype=np.float64)


def information_fuse(mean_a: NDArray[np.float64], cov_a: NDArray[np.float64],
                     mean_b: NDArray[np.float64], cov_b: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two independent Gaussian estimates of one point, fused (a Kalman update with H = I)."""
    gain = cov_a @ np.linalg.inv(cov_a + cov_b)
    mean = mean_a + gain @ (mean_b - mean_a)
    cov = (np.eye(2) - gain) @ cov_a
    return mean, 0.5 * (cov + cov.T)


def rigid_from_pairs(local_a: NDArray[np.float64], local_b: NDArray[np.float64],
                     world_a: NDArray[np.float64], world_b: NDArray[np.float64]
                     ) -> NDArray[np.float64]:
    """The planar poses that map two points seen locally onto each pair of world points
    (rows of ``world_a`` and ``world_b``): (x, y, yaw) as rows. The local points are one
    pair for every row (shape (2,)) or a pair per row (shape (h, 2))."""
    local_a = np.asarray(local_a, dtype=np.float64)
    local = np.asarray(local_b, dtype=np.float64) - local_a
    world = world_b - world_a
    yaw = np.arctan2(world[:, 1], world[:, 0]) - np.arctan2(local[..., 1], local[..., 0])
    c, s = np.cos(yaw), np.sin(yaw)
    tx = world_a[:, 0] - (c * local_a[..., 0] - s * local_a[..., 1])
    ty = world_a[:, 1] - (s * local_a[..., 0] + c * local_a[..., 1])
    return np.column_stack([tx, ty, np.arctan2(s, c)])


def _pair_hypotheses(local: NDArray[np.float64], local_var: NDArray[np.float64],
                     candidates: list[NDArray[np.intp]], means: NDArray[np.float64],
                     max_hypotheses: int) -> NDArray[np.float64]:
    """The poses that map two observations onto two distinct candidate landmarks as far
    apart as they are (within 3σ of the spacing), the first ``max_hypotheses`` in the order
    of the observation pairs (i < j), then of their candidates.

    Vectorised over the pairs (pair by pair, a loop check of the hall benchmark at 1,000
    keyframes took 3.7 ms a call; so, 1.6 ms): the candidates padded to one width, the
    landmarks' spacings read from one matrix, the pairs taken in chunks that bound the
    memory."""
    n = len(local)
    counts = np.array([len(c) for c in candidates], dtype=np.intp)
    first, second = np.triu_indices(n, k=1)
    separation = np.hypot(*(local[second] - local[first]).T)
    usable = (separation >= 0.3) & (counts[first] > 0) & (counts[second] > 0)
    first, second, separation = first[usable], second[usable], separation[usable]
    if not len(first):
        return np.empty((0, 3))
    spread = 3.0 * np.sqrt(local_var[first] + local_var[second])
    width = int(counts.max())
    padded = np.full((n, width), -1, dtype=np.intp)
    for i, c in enumerate(candidates):
        padded[i, :len(c)] = c
    # The spacings of the landmarks that are someone's candidate, indexed compactly.
    used = np.unique(padded[padded >= 0])
    compact = np.where(padded >= 0, np.searchsorted(used, np.maximum(padded, 0)), 0)
    spacing = np.hypot(*(means[used][:, None, :] - means[used][None, :, :]).transpose(2, 0, 1))
    found: list[NDArray[np.float64]] = []
    room = max_hypotheses
    chunk = max(1, 2_000_000 // (width * width))
    for start in range(0, len(first), chunk):
        i, j = first[start:start + chunk], second[start:start + chunk]
        a, b = padded[i][:, :, None], padded[j][:, None, :]        # pairs × width × width
        near = np.abs(spacing[compact[i][:, :, None], compact[j][:, None, :]]
                      - separation[start:start + chunk, None, None]) \
            <= spread[start:start + chunk, None, None]
        pair, row, column = np.nonzero(near & (a >= 0) & (b >= 0) & (a != b))
        pair, row, column = pair[:room], row[:room], column[:room]
        if len(pair):
            found.append(rigid_from_pairs(local[i[pair]], local[j[pair]],
                                          means[padded[i[pair], row]],
                                          means[padded[j[pair], column]]))
            room -= len(pair)
        if room <= 0:
            break
    return np.concatenate(found) if found else np.empty((0, 3))


def best_pose_hypothesis(local: NDArray[np.float64], local_var: NDArray[np.float64],
                         candidates: list[NDArray[np.intp]], means: NDArray[np.float64],
                         mean_var: NDArray[np.float64], prior: tuple[float, float, float],
                         prior_cov: NDArray[np.float64], gate: float, pose_gate: float,
                         max_hypotheses: int = 400, distinct_m: float = 1.0
                         ) -> tuple[tuple[float, float, float], int, int]:
    """Relocalisation for association under a large pose uncertainty (joint compatibility
    by hypothesis and test, in the spirit of JCBB but linear in the hypotheses tried).

    Each hypothesis is the pose that maps two observations onto two candidate landmarks of
    consistent spacing (or, with one observation, one landmark at the prior's heading); it is
    kept when the prior allows it (χ² ``pose_gate``, 3 dof) and scored by how many
    observations then fall within the tight gate of one of their candidates, the variances
    taken isotropic (``local_var`` per observation, ``mean_var`` per landmark). Returns the
    best pose, its inlier count (0 when no hypothesis passes) and the inlier count of the
    best hypothesis more than ``distinct_m`` away from it (a rival: a row of chairs matches
    itself shifted by one chair).
    """
    n = len(local)
    pairs = _pair_hypotheses(local, local_var, candidates, means, max_hypotheses)
    found: list[NDArray[np.float64]] = [pairs] if len(pairs) else []
    if not found:   # one observation, or no consistent pair: keep the prior's heading
        c, s = np.cos(prior[2]), np.sin(prior[2])
        rot = np.array([[c, -s], [s, c]])
        for i in range(n):
            if len(candidates[i]):
                t = means[candidates[i][:max_hypotheses]] - rot @ local[i]
                found.append(np.column_stack([t, np.full(len(t), prior[2])]))
    if not found:
        return prior, 0, 0
    poses = np.concatenate(found)
    # The prior's gate, in the world frame (the heading error wrapped).
    error = poses - np.array(prior)
    error[:, 2] = np.remainder(error[:, 2] + np.pi, 2 * np.pi) - np.pi
    information = np.linalg.inv(prior_cov + np.diag([1e-6, 1e-6, 1e-8]))
    allowed = np.einsum("hi,ij,hj->h", error, information, error) <= pose_gate
    if not allowed.any():
        return prior, 0, 0
    poses = poses[allowed]
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    world = np.stack([poses[:, None, 0] + c[:, None] * local[None, :, 0]
                      - s[:, None] * local[None, :, 1],
                      poses[:, None, 1] + s[:, None] * local[None, :, 0]
                      + c[:, None] * local[None, :, 1]], axis=-1)    # H × n × 2
    inliers = np.zeros(len(poses), dtype=np.int64)
    for i in range(n):
        if not len(candidates[i]):
            continue
        d2 = np.sum((world[:, i, None, :] - means[candidates[i]][None, :, :]) ** 2, axis=-1)
        d2 /= local_var[i] + mean_var[candidates[i]][None, :]
        inliers += (d2.min(axis=1) <= gate).astype(np.int64)
    best = int(inliers.argmax())
    apart = np.hypot(poses[:, 0] - poses[best, 0], poses[:, 1] - poses[best, 1]) > distinct_m
    rival = int(inliers[apart].max()) if apart.any() else 0
    return (float(poses[best, 0]), float(poses[best, 1]), float(poses[best, 2])), \
        int(inliers[best]), rival
