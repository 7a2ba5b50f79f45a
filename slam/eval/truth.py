"""Ground truth joined to an estimated map by observation id.

The backend holds no ground truth: each measurement keeps the id of the observation it came
from (``slam.landmarks.planar.observation_id``), and whoever fed the frames keeps what it
knows of each observation — in simulation, the true object a detection came from, ``None``
for a false positive. This module joins the two: which true objects fed each landmark, the
observations that reached no landmark, the association's scores.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import NDArray

from slam.eval.metrics import AssociationScore, MappedObject, score_association
from slam.landmarks.baseline_ekf import EkfObjectMap
from slam.landmarks.object_slam import ObjectSlam

# Observation id → the true object it came from (None: a false detection).
TruthTable = Mapping[int, str | None]


def landmark_sources(slam: ObjectSlam, truth: TruthTable) -> dict[int, Counter[str | None]]:
    """Per live landmark, the true objects of the measurements it holds (a merged landmark's
    with the one it became); an observation the table does not know counts as None."""
    sources: dict[int, Counter[str | None]] = {lm.id: Counter() for lm in slam.live_landmarks()}
    for record in slam.graph.measurements:
        if record.removed or record.landmark < 0 or record.landmark not in slam.landmarks:
            continue
        owner = slam.resolve(record.landmark)
        if owner in sources:
            sources[owner][truth.get(record.observation_id)] += 1
    return sources


def landmark_owner(slam: ObjectSlam, truth: TruthTable, landmark_id: int) -> str | None:
    """The true object most of a landmark's measurements came from (None for none)."""
    counts = landmark_sources(slam, truth).get(slam.resolve(landmark_id))
    return counts.most_common(1)[0][0] if counts else None


def lost_sources(slam: ObjectSlam, truth: TruthTable) -> Counter[str | None]:
    """The true objects of observations that reached no landmark: tentatives that expired
    and measurements removed as wrong."""
    lost: Counter[str | None] = Counter(truth.get(r.observation_id)
                                        for r in slam.expired_records)
    for record in slam.graph.measurements:
        if record.removed:
            lost[truth.get(record.observation_id)] += 1
    return lost


def score_slam(slam: ObjectSlam, truth: TruthTable, truth_xy: Mapping[str, NDArray[np.float64]],
               seats: Iterable[str]) -> AssociationScore:
    """Our backend's association against the truth: the observations of tentatives that
    expired and of measurements removed count as lost."""
    sources = landmark_sources(slam, truth)
    mapped = [MappedObject(lm.mean, sources[lm.id]) for lm in slam.live_landmarks()]
    return score_association(mapped, lost_sources(slam, truth), truth_xy, seats,
                             slam.config.association.confirm_hits)


def score_ekf(ekf: EkfObjectMap, truth: TruthTable, truth_xy: Mapping[str, NDArray[np.float64]],
              seats: Iterable[str], min_observations: int) -> AssociationScore:
    """The paper's EKF map against the same truth (it loses no observation)."""
    mapped = [MappedObject(o.mean, Counter(truth.get(i) for i in o.observation_ids))
              for o in ekf.objects]
    return score_association(mapped, Counter(), truth_xy, seats, min_observations)
