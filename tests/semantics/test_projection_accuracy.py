"""Projection against the simulator's ground truth over many frames: position error and
covariance consistency (NEES)."""

from __future__ import annotations

import numpy as np

from semantics.backends import SimulatedBackend
from semantics.projection import ProjectionStats, project_all
from sim.camera import SimCamera
from sim.detector import SimulatedDetector
from sim.kinematics import ScanMotion
from sim.scene import VenueScene
from sim.venues import load_venue


def test_position_error_and_nees_on_the_simulated_rooms() -> None:
    errors, nees = [], []
    stats = ProjectionStats()
    for name in ("room1", "room2", "room3"):
        venue = load_venue(name)
        scene = VenueScene(venue)
        for seed in range(4):
            rng = np.random.default_rng(seed)
            camera = SimCamera(scene, rng=rng)
            detector = SimulatedBackend(SimulatedDetector(venue,
                                                          rng=np.random.default_rng(seed + 10)))
            scan = ScanMotion(venue.start.sample(rng))
            for t in np.arange(0.0, scan.duration, 0.5):
                pose = scan.camera_pose(float(t))
                image = camera.render(pose, float(t))
                for obs in project_all(detector.detect(image), image.depth, image.intrinsics,
                                       float(t), stats=stats):
                    if obs.true_object_id is None:
                        continue
                    obj = venue.object(obs.true_object_id)
                    world = pose[:3, :3] @ obs.position + pose[:3, 3]
                    truth = np.array([obj.x, obj.y, obj.base_z + obj.size[2] / 2])
                    covariance = pose[:3, :3] @ obs.covariance @ pose[:3, :3].T
                    error = world - truth
                    nees.append(float(error @ np.linalg.solve(covariance, error)))
                    if np.linalg.norm(obs.position) <= 3.0:
                        errors.append(float(np.hypot(error[0], error[1])))
    assert len(nees) > 100 and len(errors) > 30
    # The acceptance: median ≤ 5 cm within 3 m with the default detector noise.
    assert float(np.median(errors)) <= 0.05
    # Consistent covariances give a mean NEES of 3 (3D); ±1.5 covers the spread of ~150
    # heavy-tailed samples (occluded views weigh in the tail).
    assert 1.5 <= float(np.mean(nees)) <= 4.5
    assert stats.dropped  # truncated, small and far detections were dropped, and counted
