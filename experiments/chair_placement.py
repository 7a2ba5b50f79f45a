"""Where the projection puts one chair, by its distance and the side it is seen from.

A lone chair in an empty hall, ``reach`` metres ahead of the start and turned ``view``
degrees from facing the camera (0: its front, 90: its side, 180: its back); the scan from
the start, every observation of it placed with the true camera pose and the floor known.
Printed per distance and view: the mean error along the line of sight (+: too far) and
across it. A bias that stays in the map wherever the chair is seen from one side only.

    .venv/bin/python -m experiments.chair_placement [--reach 3 4.5 6] [--seeds 3]
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from seatcane_common.planes import FloorPlane
from semantics.backends import SimulatedBackend
from semantics.config import ProjectionConfig
from semantics.projection import Observation, ProjectionStats, project_all
from sim.camera import SimCamera
from sim.detector import SimulatedDetector
from sim.kinematics import ScanMotion
from sim.scene import VenueScene
from sim.venues import Venue
from sim.venues.loader import venue_from_dict

START = (5.0, 6.0)
FRAME_STEP_S = 0.25


def scan_observations(venue: Venue, seed: int, config: ProjectionConfig | None = None, *,
                      with_floor: bool = True, stats: ProjectionStats | None = None,
                      frame_step_s: float = FRAME_STEP_S
                      ) -> Iterator[tuple[Observation, NDArray[np.float64]]]:
    """Every observation of a true object over a full scan from the venue's start (seeded),
    with the true camera pose (venue frame) it was seen from."""
    rng = np.random.default_rng(seed)
    camera = SimCamera(VenueScene(venue), rng=rng)
    detector = SimulatedBackend(SimulatedDetector(venue, rng=np.random.default_rng(seed + 10)))
    scan = ScanMotion(venue.start.sample(rng))
    for t in np.arange(0.0, scan.duration, frame_step_s):
        pose = scan.camera_pose(float(t))
        image = camera.render(pose, float(t))
        floor = FloorPlane.from_pose(pose, 0.0) if with_floor else None
        for obs in project_all(detector.detect(image), image.depth, image.intrinsics,
                               float(t), config=config, stats=stats, floor=floor):
            if obs.true_object_id is not None:
                yield obs, pose


def chair_errors(reach: float, view_deg: float, seeds: Sequence[int],
                 config: ProjectionConfig | None = None) -> NDArray[np.float64]:
    """(along, across) errors of every observation of the chair, metres, one row each."""
    chair = np.array([START[0] + reach, START[1]])
    venue = venue_from_dict({
        "name": "lone_chair", "walls": [[0, 0], [START[0] + reach + 4.0, 0],
                                        [START[0] + reach + 4.0, 12], [0, 12]],
        "objects": [{"id": "c", "class": "chair",
                     "pose": [float(chair[0]), float(chair[1]),
                              round(math.pi - math.radians(view_deg), 4)]}],
        "start": {"pose": [START[0], START[1], 0.0], "yaw_jitter": 0.3}})
    rows = []
    for seed in seeds:
        for obs, pose in scan_observations(venue, seed, config):
            error = (pose[:3, :3] @ obs.position + pose[:3, 3])[:2] - chair
            sight = chair - pose[:2, 3]
            sight = sight / np.linalg.norm(sight)
            rows.append((float(error @ sight),
                         float(sight[0] * error[1] - sight[1] * error[0])))
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reach", type=float, nargs="+", default=[3.0, 4.5, 6.0])
    parser.add_argument("--views", type=float, nargs="+", default=list(range(0, 181, 15)))
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args(argv)
    print("mean error along / across the line of sight (m), by distance and view (°)")
    for reach in args.reach:
        cells = []
        for view in args.views:
            errors = chair_errors(reach, view, range(args.seeds))
            cells.append(f"{view:4.0f}: {errors[:, 0].mean():+.2f}/{errors[:, 1].mean():+.2f}"
                         if len(errors) else f"{view:4.0f}: --")
        print(f"{reach:4.1f} m " + " ".join(cells), flush=True)


if __name__ == "__main__":
    main()
