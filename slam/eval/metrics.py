"""Honest metrics of a landmark map against ground truth.

Trajectory error (ATE, RPE) through ``evo``; landmark position error after matching each true
object to its landmark; association precision and recall per observation; duplicate and
missed landmarks. Observations carry the true object they came from (``None`` for a false
detection), so every figure counts observations, not guesses.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D
from numpy.typing import NDArray

from slam.landmarks.planar import Pose2


@dataclass(frozen=True)
class MappedObject:
    """One landmark as the metrics see it: where it is, and which true objects fed it."""

    mean: NDArray[np.float64]
    true_ids: Counter[str | None]


@dataclass(frozen=True)
class AssociationScore:
    precision: float
    recall: float
    duplicates: int
    duplicate_seats: int
    missed: int
    seat_rmse_m: float
    landmark_rmse_m: float
    matched: dict[str, int]  # true object → index of its landmark


def _trajectory(poses: Sequence[tuple[float, Pose2]]) -> PoseTrajectory3D:
    stamps = np.array([t for t, _ in poses], dtype=float)
    xyz = np.array([[p[0], p[1], 0.0] for _, p in poses], dtype=float)
    quat = np.array([[math.cos(p[2] / 2), 0.0, 0.0, math.sin(p[2] / 2)] for _, p in poses])
    return PoseTrajectory3D(positions_xyz=xyz, orientations_quat_wxyz=quat, timestamps=stamps)


def ate_rmse(estimate: Sequence[tuple[float, Pose2]], truth: Sequence[tuple[float, Pose2]]
             ) -> float:
    """Absolute trajectory error (translation RMSE, m), both in the same world frame: the
    world is the start pose, so no alignment is done (aligning would hide the drift)."""
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((_trajectory(truth), _trajectory(estimate)))
    return float(ape.get_statistic(evo_metrics.StatisticsType.rmse))


def rpe_rmse(estimate: Sequence[tuple[float, Pose2]], truth: Sequence[tuple[float, Pose2]],
             delta: int = 1) -> float:
    """Relative pose error between consecutive poses (translation RMSE, m)."""
    rpe = evo_metrics.RPE(evo_metrics.PoseRelation.translation_part, delta=delta,
                          delta_unit=evo_metrics.Unit.frames, all_pairs=False)
    rpe.process_data((_trajectory(truth), _trajectory(estimate)))
    return float(rpe.get_statistic(evo_metrics.StatisticsType.rmse))


def score_association(mapped: Sequence[MappedObject], lost: Counter[str | None],
                      truth: Mapping[str, NDArray[np.float64]], seats: Iterable[str],
                      min_observations: int = 3) -> AssociationScore:
    """Per-observation precision and recall of the association, and the map's errors.

    ``mapped``: every landmark; ``lost``: observations that never reached one (expired
    tentatives, rejected measurements); ``truth``: true object positions in the map's frame;
    ``seats``: which true objects are seats. An object counts as missed when it was observed
    at least ``min_observations`` times and no landmark has it as its majority.
    """
    seat_set = set(seats)
    majority = [lm.true_ids.most_common(1)[0][0] if lm.true_ids else None for lm in mapped]
    in_landmarks = sum(sum(lm.true_ids.values()) for lm in mapped)
    correct = sum(lm.true_ids[m] for lm, m in zip(mapped, majority, strict=True)
                  if m is not None)
    seen: Counter[str | None] = Counter(lost)
    for lm in mapped:
        seen.update(lm.true_ids)
    matched: dict[str, int] = {}
    for index, (lm, m) in enumerate(zip(mapped, majority, strict=True)):
        if m is None:
            continue
        if m not in matched or lm.true_ids[m] > mapped[matched[m]].true_ids[m]:
            matched[m] = index
    recalled = sum(mapped[i].true_ids[o] for o, i in matched.items())
    real = sum(n for o, n in seen.items() if o is not None)
    owners = Counter(m for m in majority if m is not None)
    duplicates = sum(n - 1 for n in owners.values())
    duplicate_seats = sum(n - 1 for o, n in owners.items() if o in seat_set)
    missed = sum(1 for o, n in seen.items()
                 if o is not None and n >= min_observations and o not in matched)

    def rmse(ids: Iterable[str]) -> float:
        errors = [float(np.linalg.norm(mapped[matched[o]].mean - truth[o]))
                  for o in ids if o in matched and o in truth]
        return float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")

    return AssociationScore(
        precision=correct / in_landmarks if in_landmarks else 1.0,
        recall=recalled / real if real else 1.0,
        duplicates=duplicates, duplicate_seats=duplicate_seats, missed=missed,
        seat_rmse_m=rmse(o for o in matched if o in seat_set),
        landmark_rmse_m=rmse(matched), matched=matched)


def pairwise_agreement(predicted: Sequence[int], reference: Sequence[int]
                       ) -> tuple[float, float, float]:
    """Adjusted Rand index and pairwise precision / recall of two labellings of the same
    observations (e.g. our landmark ids against a dataset's), from their contingency table."""
    if len(predicted) != len(reference):
        raise ValueError("both labellings must cover the same observations")
    _, pred = np.unique(np.asarray(predicted), return_inverse=True)
    _, ref = np.unique(np.asarray(reference), return_inverse=True)
    table = np.zeros((pred.max() + 1, ref.max() + 1), dtype=np.int64)
    np.add.at(table, (pred, ref), 1)

    def pairs(counts: NDArray[np.int64]) -> float:
        return float(np.sum(counts * (counts - 1)) / 2)

    together_both = pairs(table.ravel())
    together_pred = pairs(table.sum(axis=1))
    together_ref = pairs(table.sum(axis=0))
    total = len(predicted) * (len(predicted) - 1) / 2
    expected = together_pred * together_ref / total if total else 0.0
    top = 0.5 * (together_pred + together_ref) - expected
    ari = (together_both - expected) / top if top else 1.0
    precision = together_both / together_pred if together_pred else 1.0
    recall = together_both / together_ref if together_ref else 1.0
    return float(ari), precision, recall
