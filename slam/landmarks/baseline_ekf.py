"""The paper's reference: every object a 2-D Gaussian of its own, in an EKF, checked against
new observations by nearest neighbour (for comparison only).

As the paper describes it, the filter trusts the odometry pose: observations are put in the
world with it and never correct it, so drift smears the map. Each observation is gated
(Mahalanobis) against the objects of its class and fused into the nearest inside the gate, or
starts a new object. It runs on exactly the frames our backend gets.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from slam.landmarks.association import compatible, information_fuse, mahalanobis2
from slam.landmarks.planar import PlanarFrame, point_jacobian_wrt_pose, rotation, transform_point

# The paper gates at a fixed threshold; the 0.99 χ² quantile with 2 dof.
EKF_GATE_CHI2 = 9.21
# The odometry pose's uncertainty the filter assumes for putting an observation in the world.
EKF_POSE_SIGMAS = (0.05, 0.05, 0.02)  # m, m, rad


@dataclass
class EkfObject:
    id: int
    cls: str
    role: str
    mean: NDArray[np.float64]
    covariance: NDArray[np.float64]
    classes: Counter[str] = field(default_factory=Counter)
    # The tags of the observations fused into it (evaluation joins the truth to them).
    observation_ids: list[int] = field(default_factory=list)

    @property
    def observations(self) -> int:
        return sum(self.classes.values())


class EkfObjectMap:
    def __init__(self, gate_chi2: float = EKF_GATE_CHI2,
                 seats_interchangeable: bool = False) -> None:
        self.gate_chi2 = gate_chi2
        self.seats_interchangeable = seats_interchangeable
        self.objects: list[EkfObject] = []
        self._pose_cov = np.diag(np.square(EKF_POSE_SIGMAS))

    def step(self, frame: PlanarFrame) -> None:
        pose = frame.odometry
        r = rotation(pose[2])
        for obs in frame.observations:
            w_xy = transform_point(pose, obs.xy)
            jacobian = point_jacobian_wrt_pose(pose, obs.xy)
            w_cov = r @ obs.covariance @ r.T + jacobian @ self._pose_cov @ jacobian.T
            best, best_d2 = None, self.gate_chi2
            for candidate in self.objects:
                if not compatible(obs.cls, obs.role, candidate.cls, candidate.role,
                                  self.seats_interchangeable):
                    continue
                d2 = mahalanobis2(candidate.mean - w_xy, candidate.covariance + w_cov)
                if d2 <= best_d2:
                    best, best_d2 = candidate, d2
            if best is None:
                best = EkfObject(len(self.objects), obs.cls, obs.role, w_xy, w_cov)
                self.objects.append(best)
            else:
                best.mean, best.covariance = information_fuse(best.mean, best.covariance,
                                                              w_xy, w_cov)
            best.classes[obs.cls] += 1
            best.observation_ids.append(obs.observation_id)
