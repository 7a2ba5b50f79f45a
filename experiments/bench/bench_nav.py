"""Benchmark: plan + prune time, path length against the shortest path, and the clearance
kept along the path.

Budget (DESIGN.md): ≤ 200 ms in a room. For the paper's rooms (start → expected seat), a
winding course, and a generated café of about 34 m × 27 m (start → the farthest free chair):
the clearance-weighted grid path (the default), and OMPL's RRT*, Informed RRT* and BIT* at
the same time budget — each with the clearance-keeping pruning, and BIT* also with the
paper's pruning alone (what guided users before). The ratio is to Lazy Theta* on the same
configuration space; the clearance is to the nearest occupied cell's edge along the path
(its last 0.8 m, at the seat, left out), its minimum, median and the share under the
comfortable clearance. The paper's pruning is also compared with OMPL's path simplifier.

    .venv/bin/python experiments/bench/bench_nav.py [--seeds N] [--budget S]
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from ompl import geometric as og

from experiments.bench.pinning import pin_to_one_core
from navigation.clearance import clearance_at, segment_samples
from navigation.config import NavConfig, PlannerKind
from navigation.cspace import ConfigurationSpace
from navigation.goal import approach_candidates
from navigation.planner import plan_path, state_space
from navigation.prune import path_length, prune_path
from navigation.shortest import shortest_path
from sim.groundtruth import rasterize_venue
from sim.venues import Venue, load_venue, parse_venue
from sim.venues.generate import generate_from_spec

COURSE = """
walls: [[0, 0], [6, 0], [6, 6], [0, 6]]
objects:
  - {id: w1, class: wall, pose: [2.0, 2.2, 0], size: [4.0, 0.2, 2.5]}
  - {id: w2, class: wall, pose: [4.0, 4.0, 0], size: [4.0, 0.2, 2.5]}
start: {pose: [1.0, 0.8, 1.57]}
"""


def _scenarios() -> list[tuple[str, Venue, np.ndarray, np.ndarray]]:
    out = []
    config = NavConfig()
    for name in ("room1", "room2", "room3"):
        venue = load_venue(name)
        cspace = ConfigurationSpace(rasterize_venue(venue), config.body_radius_m)
        seat = venue.object(venue.expected_preferred[0])
        start = np.array(venue.start.pose[:2])
        goal = approach_candidates(cspace, np.array(seat.position), seat.footprint_radius(),
                                   start, config.seat_reach_m, seat.yaw)[0]
        out.append((name, venue, start, goal))
    out.append(("course", parse_venue(COURSE), np.array([1.0, 0.8]), np.array([1.0, 5.2])))
    cafe = generate_from_spec("cafe:size=100,seed=1")
    cspace = ConfigurationSpace(rasterize_venue(cafe), config.body_radius_m)
    start = np.array(cafe.start.pose[:2])
    best: tuple[float, np.ndarray] | None = None
    for seat in cafe.seats():
        if seat.id in cafe.occupied_seats():
            continue
        candidates = approach_candidates(cspace, np.array(seat.position),
                                         seat.footprint_radius(), start, config.seat_reach_m,
                                         seat.yaw)
        if candidates and (best is None or
                           np.linalg.norm(candidates[0] - start) > best[0]):
            best = (float(np.linalg.norm(candidates[0] - start)), candidates[0])
    assert best is not None
    out.append(("cafe 34×27 m", cafe, start, best[1]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--budget", type=float, default=0.15)
    args = parser.parse_args()
    pin_to_one_core()
    print(f"{'scenario':<14} {'planner':<22} {'plan ms p50':>11} {'max':>7} {'ratio p50':>10} "
          f"{'worst':>7} {'found':>6} {'clear min':>9} {'median':>7} {'< comf.':>7}")
    for name, venue, start, goal in _scenarios():
        cspace = ConfigurationSpace(rasterize_venue(venue), NavConfig().body_radius_m)
        shortest, _ = shortest_path(cspace, start, goal)
        rows = [(kind.value, kind, False) for kind in PlannerKind]
        rows.append(("bitstar, paper pruning", PlannerKind.BIT_STAR, True))
        for label, kind, paper_pruning in rows:
            times, ratios, found, clearances = [], [], 0, []
            # The grid path is deterministic: one run says it all.
            seeds = 1 if kind is PlannerKind.CLEARANCE else args.seeds
            for seed in range(1, seeds + 1):
                plan = plan_path(cspace, start, goal,
                                 NavConfig(planner=kind, seed=seed, time_budget_s=args.budget),
                                 keep_tree=False)
                times.append(plan.plan_ms)
                if plan.found:
                    found += 1
                    waypoints = prune_path(plan.raw, cspace.segment_free) if paper_pruning \
                        else plan.waypoints
                    ratios.append(path_length(waypoints) / shortest)
                    clearances.append(_clearance_along(cspace, waypoints, goal))
            ratio = f"{np.median(ratios):>10.3f} {max(ratios):>7.3f}" if ratios else " " * 18
            along = np.concatenate(clearances) if clearances else np.array([np.nan])
            comfortable = NavConfig().comfortable_clearance_m
            print(f"{name:<14} {label:<22} {np.median(times):>11.0f} {max(times):>7.0f} "
                  f"{ratio} {found:>3}/{seeds} {along.min():>9.2f} {np.median(along):>7.2f} "
                  f"{np.mean(along < comfortable):>7.0%}")
        _compare_simplifier(name, cspace, start, goal, shortest, args.budget)


def _clearance_along(cspace: ConfigurationSpace, waypoints: list[np.ndarray],
                     goal: np.ndarray) -> np.ndarray:
    """The clearance (m) at points every 1.25 cm along the path, its last 0.8 m left out."""
    samples = np.vstack([segment_samples(np.asarray(a), np.asarray(b), 0.0125)
                         for a, b in itertools.pairwise(waypoints)])
    samples = samples[np.hypot(*(samples - goal).T) > 0.8]
    return clearance_at(cspace, samples) if len(samples) else np.array([np.nan])


def _compare_simplifier(name: str, cspace: ConfigurationSpace, start: np.ndarray,
                        goal: np.ndarray, shortest: float, budget: float) -> None:
    """The paper's pruning against OMPL's PathSimplifier, on the same raw RRT* path."""
    plan = plan_path(cspace, start, goal, NavConfig(planner=PlannerKind.RRT_STAR, seed=1,
                                                    time_budget_s=budget), keep_tree=False)
    if not plan.found or len(plan.raw) <= 2:
        return
    from ompl import base as ob

    space = state_space(cspace)
    info = ob.SpaceInformation(space)
    info.setStateValidityChecker(lambda s: cspace.is_free(s[0], s[1]))
    info.setStateValidityCheckingResolution(cspace.segment_step / space.getMaximumExtent())
    info.setup()
    path = og.PathGeometric(info)
    for point in plan.raw:
        state = space.allocState()
        state[0], state[1] = float(point[0]), float(point[1])
        path.append(state)
    og.PathSimplifier(info).simplifyMax(path)
    simplified = [np.array([s[0], s[1]]) for s in path.getStates()]
    paper = prune_path(plan.raw, cspace.segment_free)
    print(f"{'':<14} pruning {len(plan.raw)} raw RRT* waypoints: paper → {len(paper)} "
          f"({path_length(paper) / shortest:.3f}×), clearance-keeping → {len(plan.waypoints)} "
          f"({plan.length_m / shortest:.3f}×), OMPL simplifier → {len(simplified)} "
          f"({path_length(simplified) / shortest:.3f}×); "
          f"raw {path_length(plan.raw) / shortest:.3f}×")
    del path


if __name__ == "__main__":
    main()
