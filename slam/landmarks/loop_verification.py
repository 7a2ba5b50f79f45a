"""Verifying place matches against each other before they enter the graph (pure functions).

A registration of two keyframe clouds can be confidently wrong: a corridor's corner matches
its mirror image turned by 40°, a row of doors matches itself one door along. Gating a match
against the odometry's drift alone cannot catch these when the drift since the old keyframe
is honestly large (a heading-rate bias grows without bound). A true match, though, agrees
with the other true matches of the same revisit, and wrong matches scatter: each match
implies a pose of its new keyframe in the map; two matches are consistent when those implied
poses agree once carried to one keyframe along the (locally accurate) estimate. The largest
set of pairwise consistent matches (the idea of pairwise consistency maximisation, PCM) is
accepted when it spans enough keyframes and no rival set has as much support; a match that
already agrees with the current estimate stands on its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from seatcane_common.transforms import between_pose2, compose_pose2
from slam.landmarks.planar import Pose2


@dataclass(frozen=True)
class PlaceMatch:
    old: int          # keyframe indices
    new: int
    delta: Pose2      # the new keyframe's pose in the old one's frame, from registration
    fitness: float
    rmse_m: float


@dataclass(frozen=True)
class Tolerance:
    xy_m: float
    yaw_rad: float

    def holds(self, error: Pose2) -> bool:
        return math.hypot(error[0], error[1]) <= self.xy_m and abs(error[2]) <= self.yaw_rad


def implied_pose(match: PlaceMatch, pose: Callable[[int], Pose2]) -> Pose2:
    """Where the match puts its new keyframe, given the old keyframe's estimate."""
    return compose_pose2(pose(match.old), match.delta)


def correction(match: PlaceMatch, pose: Callable[[int], Pose2]) -> Pose2:
    """How far the match moves its new keyframe from the estimate (in that keyframe's frame)."""
    return between_pose2(pose(match.new), implied_pose(match, pose))


def consistent(first: PlaceMatch, second: PlaceMatch, pose: Callable[[int], Pose2],
               tolerance: Tolerance) -> bool:
    """Do the two matches imply the same map? The first's implied pose is carried to the
    second's new keyframe along the estimate and compared with the second's."""
    carried = compose_pose2(implied_pose(first, pose),
                            between_pose2(pose(first.new), pose(second.new)))
    return tolerance.holds(between_pose2(carried, implied_pose(second, pose)))


def _cliques(adjacent: list[set[int]]) -> list[set[int]]:
    """Maximal cliques (Bron–Kerbosch with pivoting); the sets here hold a few dozen."""
    found: list[set[int]] = []

    def extend(clique: set[int], candidates: set[int], excluded: set[int]) -> None:
        if not candidates and not excluded:
            found.append(clique)
            return
        pivot = max(candidates | excluded, key=lambda v: len(adjacent[v] & candidates))
        for vertex in list(candidates - adjacent[pivot]):
            extend(clique | {vertex}, candidates & adjacent[vertex], excluded & adjacent[vertex])
            candidates = candidates - {vertex}
            excluded = excluded | {vertex}

    extend(set(), set(range(len(adjacent))), set())
    return found


def verified(matches: Sequence[PlaceMatch], pose: Callable[[int], Pose2],
             tolerance: Tolerance, min_consistent: int) -> list[PlaceMatch]:
    """The matches to trust now: those that agree with the estimate already, else the
    largest pairwise-consistent set if its matches come from ``min_consistent`` keyframes
    (two views of one new keyframe share its cloud, and with it any aliasing) and no rival
    set has as much support (two disagreeing sets: wait for more evidence)."""
    agreeing = [m for m in matches if tolerance.holds(correction(m, pose))]
    if agreeing:
        return agreeing
    if len({m.new for m in matches}) < min_consistent:
        return []
    adjacent = [{j for j, other in enumerate(matches)
                 if j != i and consistent(match, other, pose, tolerance)}
                for i, match in enumerate(matches)]

    def support(clique: set[int]) -> tuple[int, int]:
        return len({matches[i].new for i in clique}), len(clique)

    cliques = sorted(_cliques(adjacent), key=support, reverse=True)
    best = cliques[0]
    if support(best)[0] < min_consistent:
        return []
    if len(cliques) > 1 and support(cliques[1]) == support(best):
        return []
    return [matches[i] for i in sorted(best)]
