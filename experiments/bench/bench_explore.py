"""Benchmark: choosing a frontier to walk to (``navigation.frontiers``), the decision a
session makes once per second after its turn when no seat seen is good.

On the ground truth of generated venues rasterised at the grid's 5 cm, with everything
farther than the camera's 5 m from the start made unseen (the map a scan by the door
leaves): a café of four tables (10 × 8 m), a lounge and a large café (about 34 × 27 m).
Figures: median and p95 of ``frontiers`` against building the configuration space alone
(what every plan starts with) in the same run, and the frontiers found.

    .venv/bin/python -m experiments.bench.bench_explore [--repeats N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from experiments.bench.pinning import pin_to_one_core
from navigation.config import ExploreConfig, NavConfig
from navigation.cspace import ConfigurationSpace
from navigation.frontiers import frontiers
from seatcane_common.grid import CellState, GridMap
from sim.groundtruth import rasterize_venue
from sim.venues.generate import generate_from_spec

VIEW_M = 5.0
VENUES = ("cafe:size=4,seed=0", "lounge:size=2,seed=0", "cafe:size=100,seed=1")


def partial_map(spec: str) -> tuple[GridMap, np.ndarray]:
    """The venue's truth with what lies beyond ``VIEW_M`` of the start unseen."""
    venue = generate_from_spec(spec)
    truth = rasterize_venue(venue, 0.05)
    start = np.array(venue.start.pose[:2])
    rows, cols = np.mgrid[0:truth.shape[0], 0:truth.shape[1]]
    centres = truth.centers(rows, cols)
    far = np.hypot(*(centres - start).transpose(2, 0, 1)) > VIEW_M
    states = truth.states.copy()
    states[far] = CellState.UNKNOWN
    return GridMap(states, truth.resolution, truth.origin), start


def _times(call: object, repeats: int) -> np.ndarray:
    out = []
    for _ in range(repeats):
        begin = time.perf_counter()
        call()  # type: ignore[operator]
        out.append((time.perf_counter() - begin) * 1e3)
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    pin_to_one_core()
    body = NavConfig().body_radius_m
    config = ExploreConfig()
    print(f"{'venue':<22} {'grid':>9} {'frontiers':>9} {'best gain':>9} {'walk':>6} "
          f"{'median':>8} {'p95':>8} {'cspace':>8} {'ratio':>6}")
    for spec in VENUES:
        grid, start = partial_map(spec)
        found = frontiers(grid, start, body, config)
        explore = _times(lambda g=grid, s=start: frontiers(g, s, body, config), args.repeats)
        cspace = _times(lambda g=grid: ConfigurationSpace(g, body), args.repeats)
        best = found[0] if found else None
        print(f"{spec:<22} {grid.shape[1]:>4}x{grid.shape[0]:<4} {len(found):>9} "
              f"{(best.gain_m2 if best else 0.0):>7.1f}m² "
              f"{(best.distance_m if best else 0.0):>5.1f}m "
              f"{np.median(explore):>6.1f}ms {np.percentile(explore, 95):>6.1f}ms "
              f"{np.median(cspace):>6.1f}ms {np.median(explore) / np.median(cspace):>5.1f}x")


if __name__ == "__main__":
    main()
