"""The mapped landmarks beside the graph that estimates them: their tallies (classes, the
frames that saw them), ties between landmarks found to be one object, and the removal of
measurements the optimised map proves wrong.

A landmark holds no ground truth: each measurement record keeps its observation's id, and
evaluation joins the truth to those ids (``slam.eval.truth``).
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from slam.landmarks.association import mahalanobis2
from slam.landmarks.config import SlamConfig
from slam.landmarks.graph import LandmarkGraph, MeasurementRecord
from slam.landmarks.planar import Pose2, rotation

log = logging.getLogger(__name__)


@dataclass
class Landmark:
    id: int
    role: str
    classes: Counter[str] = field(default_factory=Counter)
    frames: set[int] = field(default_factory=set)
    mean: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    covariance: NDArray[np.float64] = field(default_factory=lambda: np.eye(2))
    covariance_keyframe: int = -1
    # Whether ``covariance`` is iSAM2's marginal (a newly confirmed landmark's is its
    # tentative's, the measurements alone: no drift in it).
    covariance_from_graph: bool = False
    merged_into: int | None = None
    last_keyframe: int = 0       # the latest keyframe that saw it
    first_keyframe: int = 0      # the earliest keyframe that saw it
    departed_t: float | None = None   # a person seen gone at this time (``departures``)
    # Its uncertainty relative to the poses that saw it (their measurements fused), for
    # gating while the chain of odometry since then is short.
    local_covariance: NDArray[np.float64] = field(default_factory=lambda: np.eye(2))

    @property
    def cls(self) -> str:
        return self.classes.most_common(1)[0][0]

    @property
    def observations(self) -> int:
        return sum(self.classes.values())


@dataclass(frozen=True)
class RefusedMerge:
    """A pair ``merge`` refused after their joint marginal: at ``keyframe``, not asked again
    for ``wait`` keyframes (``ties``: the map's count of ties then, which sets the next wait
    of a pair refused as rivalled).

    A tie made since does not make a rivalled pair due at once. It did (e4051b3), and on
    Victoria Park with its ids stripped, where some 1,500 ties are made, the rivalled pairs
    were then asked at nearly every tie: 197 landmarks for the file's 151 (ARI 0.960)
    against 160 (0.971) with the wait alone."""

    keyframe: int
    wait: int
    ties: int
    rivalled: bool = False

    def due(self, keyframe: int) -> bool:
        return keyframe - self.keyframe >= self.wait

    def next_rivalled_wait(self, ties: int, refresh: int, longest: int) -> int:
        """The wait after this pair is refused as rivalled again: twice this one's while
        nothing was tied since, else twice the marginal refresh; at most ``longest``."""
        last = self.wait if self.rivalled and self.ties == ties else refresh
        return min(2 * last, longest)


@dataclass
class SlamStats:
    frames: int = 0
    keyframes: int = 0
    associated: int = 0
    tentative_hits: int = 0
    confirmed: int = 0
    expired: int = 0
    expired_observations: int = 0
    absorbed: int = 0        # expired tentatives whose measurements joined a landmark
    confirmed_late: int = 0  # landmarks made when the map was settled, of expired tentatives
    rejected: int = 0
    merged: int = 0
    dropped: int = 0         # landmarks whose every measurement was proven wrong
    loop_closures: int = 0
    place_matches: int = 0   # loop closures from point-cloud registration
    place_registrations: int = 0   # registrations asked of the worker
    place_wait_s: float = 0.0      # how long the frame loop waited on the worker's answers


class LandmarkMap:
    """Landmarks by id, next to the graph; ``landmarks`` keeps the merged ones too (a merged
    landmark points at the one it became)."""

    def __init__(self, config: SlamConfig, graph: LandmarkGraph, stats: SlamStats) -> None:
        self.config = config
        self.graph = graph
        self.stats = stats
        self.landmarks: dict[int, Landmark] = {}
        # Landmarks whose estimate changed since the merge test last looked at them.
        self.dirty: set[int] = set()
        # Pairs seen far apart in time that ``merge`` refused after their joint marginal
        # (milliseconds each): not asked again for a while.
        self.refused_merges: dict[tuple[int, int], RefusedMerge] = {}
        # Ties made so far (merges, map-matched loop closures) and place-recognition
        # closures: what can settle a rivalled pair.
        self.ties = 0

    def live(self) -> list[Landmark]:
        return [lm for lm in self.landmarks.values()
                if lm.merged_into is None and lm.departed_t is None]

    def resolve(self, landmark_id: int) -> int:
        """The landmark a (possibly merged) landmark id now stands for."""
        while (merged := self.landmarks[landmark_id].merged_into) is not None:
            landmark_id = merged
        return landmark_id

    def refresh_means(self, ids: set[int] | None = None) -> None:
        """Means from the graph's estimate, for ``ids`` (default: every live landmark)."""
        for landmark in self.live() if ids is None else (self.landmarks[i] for i in ids):
            landmark.mean = self.graph.landmark(landmark.id)

    def covariance(self, landmark: Landmark) -> NDArray[np.float64]:
        """The landmark's marginal, refreshed from iSAM2 at most every
        ``marginal_refresh_keyframes`` (an old landmark's marginal costs milliseconds in a
        large graph; the cached one only shrinks as the landmark is seen again)."""
        every = self.config.association.marginal_refresh_keyframes
        if self.graph.keyframes - 1 - landmark.covariance_keyframe >= every:
            self.refresh_covariance(landmark)
        return landmark.covariance

    def refresh_covariance(self, landmark: Landmark) -> None:
        """The landmark's marginal from iSAM2 now."""
        landmark.covariance = self.graph.landmark_covariance(landmark.id)
        landmark.covariance_keyframe = self.graph.keyframes - 1
        landmark.covariance_from_graph = True

    def tie(self, kept: Landmark, gone: Landmark, carry_on: bool = False) -> None:
        """``gone`` is ``kept``: a tie in the graph, their tallies joined; with
        ``carry_on`` the kept one is gated from now on as the one seen later was."""
        self.graph.tie_landmarks(kept.id, gone.id)
        gone.merged_into = kept.id
        kept.classes.update(gone.classes)
        kept.frames |= gone.frames
        kept.first_keyframe = min(kept.first_keyframe, gone.first_keyframe)
        if carry_on and gone.last_keyframe > kept.last_keyframe:
            kept.last_keyframe = gone.last_keyframe
            kept.local_covariance = gone.local_covariance.copy()
        self.stats.merged += 1
        self.ties += 1
        log.debug("landmarks %d and %d merged", kept.id, gone.id)

    def reject(self, records: list[MeasurementRecord]) -> None:
        """Remove the factors of measurements that the optimised map proves wrong."""
        limit = self.config.association.reject_chi2
        poses: dict[int, Pose2] = {}
        wrong = []
        for record in records:
            if record.removed or record.landmark < 0:
                continue
            landmark = self.landmarks[record.landmark]
            if record.keyframe not in poses:
                poses[record.keyframe] = self.graph.pose(record.keyframe)
            pose = poses[record.keyframe]
            predicted = rotation(pose[2]).T @ (landmark.mean - np.array(pose[:2]))
            if mahalanobis2(predicted - record.xy, record.covariance) > limit:
                wrong.append(record)
        for record in wrong:
            self.graph.remove_measurement(record)
            self.stats.rejected += 1
        if wrong:
            log.debug("removed %d measurements proven wrong", len(wrong))
            self._drop_orphans({r.landmark for r in wrong})
            self.graph.update()

    def _drop_orphans(self, candidates: set[int]) -> None:
        """Forget landmarks left with no measurement. iSAM2 cannot delete a variable, and one
        without factors makes the system indeterminate: a loose prior keeps it defined."""
        live = Counter(r.landmark for r in self.graph.measurements
                       if not r.removed and r.landmark in candidates)
        for landmark_id in candidates:
            landmark = self.landmarks[landmark_id]
            tied = landmark.merged_into is not None or any(
                lm.merged_into == landmark_id for lm in self.landmarks.values())
            if live[landmark_id] == 0:
                # Tied or not: two tied landmarks without a measurement are indeterminate too.
                self.graph.pin_landmark(landmark_id, landmark.mean)
            if live[landmark_id] == 0 and not tied:
                del self.landmarks[landmark_id]
                self.dirty.discard(landmark_id)
                self.stats.dropped += 1
