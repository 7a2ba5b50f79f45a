"""The camera's 6-DoF trajectory against ground truth (evo): the ATE of an odometry whose
world is not the truth's (a levelled start, the motion capture's own frame), so the two are
aligned first — SE(3) by Umeyama, no scale (a metric camera has none to fix) — the same
alignment for every trajectory compared.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from slam.errors import SlamError


def trajectory_3d(stamps: Sequence[float], poses: Sequence[NDArray[np.float64]]
                  ) -> PoseTrajectory3D:
    matrices = np.asarray(poses, dtype=np.float64)
    quat_xyzw = Rotation.from_matrix(matrices[:, :3, :3]).as_quat()
    return PoseTrajectory3D(positions_xyz=matrices[:, :3, 3],
                            orientations_quat_wxyz=quat_xyzw[:, [3, 0, 1, 2]],
                            timestamps=np.asarray(stamps, dtype=np.float64))


def ate_se3(stamps: Sequence[float], estimate: Sequence[NDArray[np.float64]],
            truth: Sequence[NDArray[np.float64]]) -> float:
    """Translation RMSE (m) of ``estimate`` against ``truth`` (the same stamps) after the
    SE(3) alignment that fits them best."""
    if not (len(stamps) == len(estimate) == len(truth)) or len(stamps) < 3:
        raise SlamError(f"an ATE needs at least 3 poses with stamps in both trajectories, got "
                        f"{len(stamps)} stamps, {len(estimate)} and {len(truth)} poses")
    reference = trajectory_3d(stamps, truth)
    aligned = trajectory_3d(stamps, estimate)
    aligned.align(reference, correct_scale=False)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((reference, aligned))
    return float(ape.get_statistic(evo_metrics.StatisticsType.rmse))
