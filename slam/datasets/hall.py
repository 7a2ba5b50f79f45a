"""A synthetic venue for the landmark backend at scale: a walker circles a 160 × 100 m hall
lined with 200 chairs about 2 m apart, one keyframe per 0.4 m step, and sees the chairs
within 4 m (σ 5 cm). The odometry has 1 % scale and 0.003 rad heading noise per step: after
one lap (about 1,030 steps) it has drifted some 12 m, along a row of chairs that matches
itself shifted by any number of them. Each observation's ``observation_id`` is its chair's
index, so a run can be checked for ties between different chairs. The benchmark
(``experiments/bench/bench_slam.py``) and the tests walk it."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import between_pose2, compose_pose2
from slam.landmarks.object_slam import ObjectSlam
from slam.landmarks.planar import PlanarFrame, PlanarObservation

SIGMA_M = 0.05
A_M, B_M = 80.0, 50.0   # the walkway's half axes: one lap ≈ 414 m
CHAIRS = 200
SIGHT_M = 4.0
STEP_S = 3.0            # frames this far apart: one keyframe per step


def hall_chairs(rng: np.random.Generator) -> NDArray[np.float64]:
    """The chairs beside the walkway (rows: x, y), about 2 m apart."""
    angles = np.linspace(0, 2 * math.pi, CHAIRS, endpoint=False)
    radius = 1.5 + rng.uniform(-0.3, 0.3, CHAIRS)
    return np.column_stack([(A_M + radius) * np.cos(angles), (B_M + radius) * np.sin(angles)])


def hall_lap(keyframes: int, seed: int = 0) -> Iterator[PlanarFrame]:
    """The walk's frames, one per step (``keyframes`` of them), chairs by index."""
    rng = np.random.default_rng(seed)
    chairs = hall_chairs(rng)   # then the walk's noise, from the same stream
    truth = (A_M, 0.0, math.pi / 2)
    odometry = truth
    for k in range(keyframes):
        theta = 0.4 * k / (0.5 * (A_M + B_M))    # ≈ 0.4 m per step along the ellipse
        nxt = (A_M * math.cos(theta + 0.01), B_M * math.sin(theta + 0.01))
        cur = (A_M * math.cos(theta), B_M * math.sin(theta))
        new_truth = (cur[0], cur[1], math.atan2(nxt[1] - cur[1], nxt[0] - cur[0]))
        step = between_pose2(truth, new_truth)
        noisy = (step[0] * (1 + rng.normal(0, 0.01)), step[1] + rng.normal(0, 0.005),
                 step[2] + rng.normal(0, 0.003))
        odometry, truth = compose_pose2(odometry, noisy), new_truth
        observations = []
        for index in np.flatnonzero(np.hypot(*(chairs - np.array(truth[:2])).T) < SIGHT_M):
            local = between_pose2(truth, (float(chairs[index, 0]), float(chairs[index, 1]), 0.0))
            xy = np.array(local[:2]) + rng.normal(0, SIGMA_M, 2)
            observations.append(PlanarObservation("chair", xy, np.eye(2) * SIGMA_M**2, "seat",
                                                  observation_id=int(index)))
        yield PlanarFrame(STEP_S * k, odometry, observations)


def mixed_landmarks(slam: ObjectSlam, share: float = 0.8) -> list[int]:
    """The live landmarks whose measurements are less than ``share`` one chair's: two chairs
    tied together (a false merge or loop closure) show as one landmark of two chairs."""
    chairs: dict[int, Counter[int]] = defaultdict(Counter)
    for record in slam.graph.measurements:
        if not record.removed and record.landmark >= 0:
            chairs[slam.resolve(record.landmark)][record.observation_id] += 1
    mixed = []
    for landmark in slam.live_landmarks():
        counts = chairs.get(landmark.id)
        if counts and counts.most_common(1)[0][1] < share * sum(counts.values()):
            mixed.append(landmark.id)
    return mixed
