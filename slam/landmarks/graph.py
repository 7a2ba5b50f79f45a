"""The factor graph: planar keyframe poses X(i), floor-point landmarks L(j), in iSAM2.

iSAM2 is fed only the factors and values that are new since the last update; each landmark
measurement keeps its slot index in iSAM2 so a wrong one can be removed, and the live graph
can be re-optimised in batch on demand. Noise constants live in ``slam.landmarks.config``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X
from numpy.typing import NDArray

from slam.errors import SlamError
from slam.landmarks.config import (
    GYRO_FREE_XY_SIGMA_M,
    MERGE_TIE_CAUCHY_K,
    MERGE_TIE_SIGMA_M,
    MIN_MEASUREMENT_SIGMA_M,
    ORPHAN_PRIOR_SIGMA_M,
    PRIOR_XY_SIGMA_M,
    PRIOR_YAW_SIGMA_RAD,
    SlamConfig,
)
from slam.landmarks.planar import Pose2, bearing_range

log = logging.getLogger(__name__)


@dataclass
class MeasurementRecord:
    """A landmark factor, remembered for residual checks and removal."""

    keyframe: int
    landmark: int
    xy: NDArray[np.float64]
    covariance: NDArray[np.float64]
    slot: int = -1          # index in iSAM2's factor list, once added
    removed: bool = False
    observation_id: int = -1   # the observation's tag (PlanarObservation.observation_id)
    # Added in quadrature to the factor's σ (``association.movable_sigma_m``): a person's,
    # a bag's. The residual check judges the observation by its own covariance: a factor
    # loosened so as not to steer the poses is no licence for a sighting a metre off.
    extra_sigma_m: float = 0.0

    @property
    def factor_covariance(self) -> NDArray[np.float64]:
        """What the factor trusts: the observation's covariance, never tighter than
        ``MIN_MEASUREMENT_SIGMA_M``, plus ``extra_sigma_m``."""
        return self.covariance + np.eye(2) * (MIN_MEASUREMENT_SIGMA_M**2
                                              + self.extra_sigma_m**2)


class LandmarkGraph:
    def __init__(self, config: SlamConfig | None = None) -> None:
        self.config = config or SlamConfig()
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(self.config.relinearize_threshold)
        params.relinearizeSkip = self.config.relinearize_skip
        self.isam = gtsam.ISAM2(params)
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._pending_records: list[MeasurementRecord | None] = []
        self._remove: list[int] = []
        self.measurements: list[MeasurementRecord] = []
        self.keyframes = 0
        self.landmarks: set[int] = set()
        self._estimate: gtsam.Values | None = None
        self.last_update_ms = 0.0   # the iSAM2 update alone, for the benchmark
        self.updates = 0            # iSAM2 updates with new factors so far

    # --- building ---------------------------------------------------------------------------
    def add_first_pose(self, pose: Pose2) -> None:
        noise = gtsam.noiseModel.Diagonal.Sigmas(
            np.array([PRIOR_XY_SIGMA_M, PRIOR_XY_SIGMA_M, PRIOR_YAW_SIGMA_RAD]))
        self._add(gtsam.PriorFactorPose2(X(0), gtsam.Pose2(*pose), noise), None)
        self._new_values.insert(X(0), gtsam.Pose2(*pose))
        self.keyframes = 1

    def add_pose(self, delta: Pose2, covariance: NDArray[np.float64], guess: Pose2) -> int:
        """A new keyframe linked to the previous one by an odometry increment."""
        index = self.keyframes
        noise = gtsam.noiseModel.Gaussian.Covariance(np.asarray(covariance, dtype=float))
        self._add(gtsam.BetweenFactorPose2(X(index - 1), X(index), gtsam.Pose2(*delta), noise),
                  None)
        self._new_values.insert(X(index), gtsam.Pose2(*guess))
        self.keyframes += 1
        return index

    def add_heading_constraint(self, first: int, second: int, yaw: float, sigma_rad: float
                               ) -> None:
        """A gyro's heading change between two keyframes: a between-factor that constrains
        the yaw alone (its x-y noise so loose that it says nothing of the translation)."""
        noise = gtsam.noiseModel.Diagonal.Sigmas(
            np.array([GYRO_FREE_XY_SIGMA_M, GYRO_FREE_XY_SIGMA_M, sigma_rad]))
        # The measured translation is the current estimate's, so its loose terms pull nowhere.
        a, b = self.pose(first), self.pose(second)
        step = gtsam.Pose2(*a).between(gtsam.Pose2(*b))
        self._add(gtsam.BetweenFactorPose2(X(first), X(second),
                                           gtsam.Pose2(step.x(), step.y(), yaw), noise), None)

    def add_landmark(self, landmark: int, guess: NDArray[np.float64]) -> None:
        if landmark in self.landmarks:
            raise SlamError(f"landmark {landmark} is in the graph already")
        self.landmarks.add(landmark)
        self._new_values.insert(L(landmark), np.asarray(guess, dtype=float))

    def add_measurement(self, record: MeasurementRecord) -> None:
        """A bearing-range factor from keyframe to landmark, Huber-robust."""
        bearing, rng, cov_br = bearing_range(record.xy, record.factor_covariance)
        base = gtsam.noiseModel.Gaussian.Covariance(cov_br)
        noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Huber.Create(self.config.huber_k), base)
        factor = gtsam.BearingRangeFactor2D(X(record.keyframe), L(record.landmark),
                                            gtsam.Rot2(bearing), rng, noise)
        self.measurements.append(record)
        self._add(factor, record)

    def add_pose_constraint(self, first: int, second: int, delta: Pose2,
                            sigmas: tuple[float, float, float], cauchy_k: float) -> None:
        """A loop closure between two keyframes, with a Cauchy kernel."""
        base = gtsam.noiseModel.Diagonal.Sigmas(np.array(sigmas))
        noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Cauchy.Create(cauchy_k), base)
        self._add(gtsam.BetweenFactorPose2(X(first), X(second), gtsam.Pose2(*delta), noise),
                  None)

    def tie_landmarks(self, kept: int, merged: int) -> None:
        """Two landmarks are one object: a stiff zero-offset factor joins them."""
        noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Cauchy.Create(MERGE_TIE_CAUCHY_K),
            gtsam.noiseModel.Isotropic.Sigma(2, MERGE_TIE_SIGMA_M))
        self._add(gtsam.BetweenFactorPoint2(L(kept), L(merged), np.zeros(2), noise), None)

    def pin_landmark(self, landmark: int, where: NDArray[np.float64]) -> None:
        """A loose prior on a landmark about to lose its last measurement."""
        noise = gtsam.noiseModel.Isotropic.Sigma(2, ORPHAN_PRIOR_SIGMA_M)
        self._add(gtsam.PriorFactorPoint2(L(landmark), np.asarray(where, dtype=float), noise),
                  None)

    def remove_measurement(self, record: MeasurementRecord) -> None:
        if record.removed:
            return
        record.removed = True
        if record.slot >= 0:
            self._remove.append(record.slot)
        # A factor still pending was never sent: it is dropped when sent (see update).

    def _add(self, factor: gtsam.NonlinearFactor, record: MeasurementRecord | None) -> None:
        self._new_factors.push_back(factor)
        self._pending_records.append(record)

    # --- solving ----------------------------------------------------------------------------
    def update(self) -> None:
        """One iSAM2 step with only what is new."""
        if self._new_factors.size() == 0 and not self._remove:
            return
        begin = time.perf_counter()
        result = self.isam.update(self._new_factors, self._new_values, self._remove)
        self.last_update_ms = (time.perf_counter() - begin) * 1e3
        self.updates += 1
        slots = result.getNewFactorsIndices()
        for record, slot in zip(self._pending_records, slots, strict=True):
            if record is not None:
                record.slot = int(slot)
        late = [r.slot for r in self._pending_records if r is not None and r.removed]
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._pending_records = []
        self._remove = []
        self._estimate = None
        if late:
            self.isam.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), late)

    def settle(self, iterations: int = 5) -> None:
        """Extra iSAM2 iterations with nothing new: each relinearises what moved."""
        for _ in range(iterations):
            self.isam.update()
        self._estimate = None

    def pose(self, index: int) -> Pose2:
        if self._new_values.exists(X(index)):
            p = self._new_values.atPose2(X(index))
        else:
            p = self.isam.calculateEstimatePose2(X(index))
        return (p.x(), p.y(), p.theta())

    def landmark(self, landmark: int) -> NDArray[np.float64]:
        if self._new_values.exists(L(landmark)):
            return np.asarray(self._new_values.atPoint2(L(landmark)))
        return np.asarray(self.isam.calculateEstimatePoint2(L(landmark)))

    def estimate(self) -> gtsam.Values:
        if self._estimate is None:
            self._estimate = self.isam.calculateEstimate()
        return self._estimate

    def pose_covariance(self, index: int) -> NDArray[np.float64]:
        return np.asarray(self.isam.marginalCovariance(X(index)))

    def landmark_covariance(self, landmark: int) -> NDArray[np.float64]:
        return np.asarray(self.isam.marginalCovariance(L(landmark)))

    def separation_covariance(self, first: int, second: int) -> NDArray[np.float64]:
        """The covariance of one landmark's position minus another's, from their joint
        marginal: what a loop closure between them has settled counts, and the drift they
        share does not (milliseconds in a large graph: for the few pairs that need it)."""
        joint = self.isam.jointMarginalCovariance([L(first), L(second)])
        a, b = L(first), L(second)
        cross = np.asarray(joint.at(a, b))
        return np.asarray(joint.at(a, a)) + np.asarray(joint.at(b, b)) - cross - cross.T

    def live_factors(self) -> gtsam.NonlinearFactorGraph:
        """Every factor not removed (the graph iSAM2 holds)."""
        graph = gtsam.NonlinearFactorGraph()
        factors = self.isam.getFactorsUnsafe()
        for i in range(factors.size()):
            if factors.exists(i):
                graph.push_back(factors.at(i))
        return graph

    def batch_optimize(self) -> gtsam.Values:
        """Levenberg–Marquardt over the whole live graph from the current estimate."""
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(100)
        return gtsam.LevenbergMarquardtOptimizer(self.live_factors(), self.estimate(),
                                                 params).optimize()

    def write_g2o(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        gtsam.writeG2o(self.live_factors(), self.estimate(), str(path))
        return path
