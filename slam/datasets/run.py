"""``seatcane slam dataset FILE``: which run a dataset file gets, by what it holds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from slam.datasets.landmark_run import (
    ODOMETRY_COVARIANCE_SCALE,
    associate_landmark_dataset,
    file_graph,
    solve_with_file_association,
)
from slam.datasets.loaders import is_pose_graph, load_landmark_dataset
from slam.datasets.pose_graph import run_pose_graph
from slam.landmarks.config import SlamConfig


def run_dataset(path: Path, *, strip_associations: bool = False,
                config: SlamConfig | None = None) -> dict[str, Any]:
    """A pose graph's incremental and batch solutions, or a landmark file's map (with the
    file's association, or — ``strip_associations`` — ours, by ``config`` or the dataset
    settings ``dataset_slam_config``)."""
    if is_pose_graph(path):
        return run_pose_graph(path)
    data = load_landmark_dataset(path)
    if strip_associations:
        return associate_landmark_dataset(data, config)
    estimate = solve_with_file_association(data, ODOMETRY_COVARIANCE_SCALE)
    return {"dataset": str(path), "poses": data.poses, "sightings": len(data.sightings),
            "landmarks": len({s.landmark for s in data.sightings}),
            "final_error": float(file_graph(data, ODOMETRY_COVARIANCE_SCALE)[0]
                                 .error(estimate))}
