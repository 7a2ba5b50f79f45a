"""Loop closure by the landmarks themselves: the map seen lately matched, as a rigid map, to
the landmarks not seen for long; and landmarks that turn out to be one object, merged.

Both tie landmarks (Cauchy-robust zero-offset factors, ``LandmarkGraph.tie_landmarks``), and
iSAM2 distributes the correction over the loop. Point-cloud place recognition is the other
half of loop closure (``place_recognition``).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from slam.landmarks.association import assign, best_pose_hypothesis, compatible, mahalanobis2
from slam.landmarks.config import AssociationConfig, SlamConfig
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.landmark_map import Landmark, LandmarkMap, RefusedMerge
from slam.landmarks.planar import transform_point

log = logging.getLogger(__name__)


def close_loops(landmarks: LandmarkMap, chain: KeyframeChain, config: SlamConfig) -> bool:
    """Match the landmarks seen lately to those not seen for long, as rigid maps; True when
    a loop closed.

    A rigid transform from two pairs of landmarks of consistent spacing (hypothesis and
    test, as in ``best_pose_hypothesis``) must bring at least ``min_matches`` of the recent
    landmarks onto old ones of a compatible class; the pairs are then tied.
    """
    cfg = config.association
    loop = config.loop_closure
    graph = landmarks.graph
    keyframe = graph.keyframes - 1
    live = landmarks.live()
    recent = [lm for lm in live if keyframe - lm.last_keyframe <= cfg.recent_keyframes]
    # Old: not seen for twice the recent window, so the two maps do not overlap in time.
    old = [lm for lm in live if keyframe - lm.last_keyframe > 2 * cfg.recent_keyframes]
    if len(recent) < loop.min_matches or len(old) < loop.min_matches:
        return False
    # The newest pose sits at the root of the Bayes tree: its marginal is cheap.
    pose_cov = graph.pose_covariance(keyframe)
    reach = loop.search_radius_m + 3.0 * math.sqrt(float(np.trace(pose_cov[:2, :2])))
    centre = np.array(graph.pose(keyframe)[:2])
    # Both maps about the current position: the transform's translation is then the
    # shift there (about the world origin a small turn would read as a large shift).
    means = np.array([lm.mean for lm in old]) - centre
    in_reach = np.flatnonzero(np.hypot(means[:, 0], means[:, 1]) <= reach)
    if len(in_reach) < loop.min_matches:
        return False
    old, means = [old[i] for i in in_reach], means[in_reach]
    local = np.array([lm.mean for lm in recent]) - centre
    match_var = loop.match_sigma_m ** 2
    # A landmark's class is a vote count: read once per landmark, not once per pair.
    old_kinds = [(o.cls, o.role) for o in old]
    within = np.hypot(*(local[:, None, :] - means[None, :, :]).transpose(2, 0, 1)) <= reach
    candidates = []
    for row, r in enumerate(recent):
        kind = (r.cls, r.role)
        candidates.append(np.array([j for j in np.flatnonzero(within[row])
                                    if compatible(*kind, *old_kinds[j],
                                                  cfg.seat_classes_interchangeable)],
                                   dtype=np.intp))
    # The shift between the two maps is the drift of the odometry chain since the old
    # landmarks were last seen: its variance bounds the transform (the heading's share
    # acts through the loop's size). The absolute pose marginal would be far looser,
    # and a corridor lined with chairs offers a shifted match at every chair.
    shift_var, drift_yaw = chain.drift(min(lm.last_keyframe for lm in old), keyframe)
    shift_var += loop.match_sigma_m**2
    turn_var = drift_yaw + loop.max_rotation_rad**2
    transform, inliers, rival = best_pose_hypothesis(
        local, np.full(len(recent), match_var), candidates, means,
        np.full(len(old), match_var), (0.0, 0.0, 0.0),
        np.diag([shift_var, shift_var, turn_var]), loop.match_chi2, loop.pose_gate_chi2)
    if inliers < loop.min_matches or rival > inliers - loop.min_margin \
            or rival > loop.max_rival_share * inliers:
        return False   # too few, or as good a match elsewhere: no loop is safer than a false one
    costs = np.full((len(recent), len(old)), np.inf)
    for row, landmark in enumerate(recent):
        moved = transform_point(transform, landmark.mean - centre)
        columns = candidates[row]
        costs[row, columns] = np.sum((means[columns] - moved) ** 2, axis=1) / (2 * match_var)
    pairs = [(r, c) for r, c in assign(costs, loop.match_chi2)
             if not recent[r].frames & old[c].frames]
    if len(pairs) < loop.min_matches:
        return False
    moved_anchor = _moved_anchor(live, [recent[r] for r, _ in pairs],
                                 [old[c] for _, c in pairs], transform, centre, chain,
                                 2 * match_var, loop.anchor_chi2)
    if moved_anchor is not None:
        log.debug("loop refused: it moves landmark %d, seen before the old ones were last "
                  "seen and since, %.2f m off itself", *moved_anchor)
        return False
    for row, column in pairs:
        kept, gone = old[column], recent[row]
        landmarks.tie(kept, gone)
        # The old landmark carries on as the recent one: gated as seen just now.
        kept.last_keyframe = keyframe
        kept.local_covariance = gone.local_covariance.copy()
    log.info("loop closed: %d recent landmarks matched to old ones (shift %.2f m, %.1f°; the "
             "drift's σ %.2f m, %.1f°)", len(pairs), math.hypot(transform[0], transform[1]),
             math.degrees(transform[2]), math.sqrt(shift_var), math.degrees(math.sqrt(turn_var)))
    graph.update()
    landmarks.refresh_means()
    return True


def _moved_anchor(live: list[Landmark], matched_recent: list[Landmark],
                  matched_old: list[Landmark], transform: tuple[float, float, float],
                  centre: NDArray[np.float64], chain: KeyframeChain, pair_var: float,
                  chi2: float) -> tuple[int, float] | None:
    """The first landmark, of those the match leaves unpaired, that it moves off itself
    although the landmark bridges the two maps, with how far; None when there is none.

    A landmark seen when the matched old landmarks were last seen (or before) and again
    after has both sightings in the graph: it holds the old map's frame and the recent one's
    alike, so the true transform between them leaves it where it is — to within what the
    transform, fitted to the pairs, is unsure of there (its turn acts through the distance
    from the pairs: one table's group fixes the turn to a few degrees, and a landmark 100 m
    off would move 1.7 m for 1°), the landmark's own σ as a pair's, and what the odometry may
    have drifted between its last sighting and the recent map's first. A café's tables are
    alike, each with its chairs and often a bag: a table's group newly seen matched onto a
    twin's 2.2 m away, while a chair seen from the walk's start until just before would
    have moved 2.9 m off itself.
    """
    latest_old = max(lm.last_keyframe for lm in matched_old)
    earliest_recent = min(lm.first_keyframe for lm in matched_recent)
    paired = {lm.id for lm in matched_recent} | {lm.id for lm in matched_old}
    # The least-squares fit's uncertainty, isotropic pairs of variance pair_var: its
    # translation at the pairs' centroid pair_var / n, its turn pair_var / Σ r².
    pairs_at = np.array([lm.mean for lm in matched_recent]) - centre
    centroid = pairs_at.mean(axis=0)
    spread = float(np.sum((pairs_at - centroid) ** 2))
    for landmark in live:
        if landmark.id in paired or landmark.first_keyframe > latest_old \
                or landmark.last_keyframe <= latest_old:
            continue
        here = landmark.mean - centre
        lever2 = float(np.sum((here - centroid) ** 2))
        variance = pair_var * (1.0 + 1.0 / len(pairs_at) + lever2 / max(spread, 1e-6))
        if landmark.last_keyframe < earliest_recent:
            variance += chain.drift(landmark.last_keyframe, earliest_recent)[0]
        shift = float(np.hypot(*(transform_point(transform, here) - here)))
        if shift**2 / variance > chi2:
            return landmark.id, shift
    return None


def sighting_gap(first: Landmark, second: Landmark) -> tuple[int, int] | None:
    """The keyframes (last of the one seen earlier, first of the other) between two
    landmarks' sightings, or None when they were seen over overlapping keyframes."""
    if first.last_keyframe < second.first_keyframe:
        return first.last_keyframe, second.first_keyframe
    if second.last_keyframe < first.first_keyframe:
        return second.last_keyframe, first.first_keyframe
    return None


def _rivalled(first: Landmark, second: Landmark, live: list[Landmark],
              means: NDArray[np.float64], separation: NDArray[np.float64],
              cfg: AssociationConfig) -> bool:
    """Whether another landmark of a compatible class passes the merge's χ² with either of
    the pair, at their separation's covariance: then the pair's match proves nothing."""
    information = np.linalg.inv(separation)
    for anchor in (first, second):
        offsets = means - anchor.mean
        d2 = np.einsum("ni,ij,nj->n", offsets, information, offsets)
        for index in np.flatnonzero(d2 <= cfg.merge_chi2):
            other = live[index]
            if other.id in (first.id, second.id) or other.merged_into is not None:
                continue
            if compatible(other.cls, other.role, anchor.cls, anchor.role,
                          cfg.seat_classes_interchangeable):
                return True
    return False


def _separation_across(landmarks: LandmarkMap, chain: KeyframeChain, first: Landmark,
                       second: Landmark, gap: tuple[int, int], cfg: AssociationConfig,
                       overlap_m: float) -> NDArray[np.float64] | None:
    """For two landmarks seen far apart in time, the covariance of their separation from
    their joint marginal (the drift between the sightings, less what a loop closure
    settled; the cached marginals hold the drift they share as well), or None when a cheap
    bound refuses the pair already.

    The bound: iSAM2's marginals, cached (they only shrink as a landmark is seen again),
    hold the shared drift too, so the joint, tighter, refuses what they refuse. A landmark
    just confirmed holds its measurements' covariance alone: the odometry chain's drift
    between the sightings (a loose bound) goes on top."""
    offset = first.mean - second.mean
    bound = first.covariance + second.covariance
    if not (first.covariance_from_graph and second.covariance_from_graph):
        bound = bound + chain.drift(*gap)[0] * np.eye(2)
    if float(np.hypot(*offset)) > overlap_m and mahalanobis2(offset, bound) > cfg.merge_chi2:
        return None
    return landmarks.graph.separation_covariance(first.id, second.id)


def merge(landmarks: LandmarkMap, config: SlamConfig, chain: KeyframeChain,
          everything: bool = False) -> None:
    """Tie together two landmarks that are one object: close by χ² and never seen in one
    frame (two objects side by side are), or closer than two such objects can stand
    (``overlap_merge_m``). For two seen far apart in time the χ² takes their joint
    marginal (``_separation_across``; ``chain`` bounds it cheaply first), the overlap rule
    holds only while that is small (``merge_drift_sigma_m``), and no other landmark may
    pass the χ² with either: an ambiguous pair is a loop closure's to match.

    Only pairs with a landmark that changed since the last check are tested (all pairs when
    ``everything``), with covariances as cached for gating: this runs every keyframe and
    must not grow with the square of the map.
    """
    cfg = config.association
    live = landmarks.live()
    changed = live if everything else [lm for lm in live if lm.id in landmarks.dirty]
    landmarks.dirty = set()
    if len(live) < 2 or not changed:
        return
    means = np.array([lm.mean for lm in live])
    keyframe = landmarks.graph.keyframes - 1
    # The ties as the graph's estimate holds them (one made in this pass reaches iSAM2 at
    # its end): a refusal records them, and the next rivalled wait restarts after a tie.
    ties = landmarks.ties
    tied = False
    for first in changed:
        if first.merged_into is not None:
            continue
        near = np.flatnonzero(np.hypot(*(means - first.mean).T) <= cfg.merge_radius_m)
        for index in near:
            second = live[index]
            if second.id == first.id or second.merged_into is not None:
                continue
            if not compatible(second.cls, second.role, first.cls, first.role,
                              cfg.seat_classes_interchangeable):
                continue
            gap = sighting_gap(first, second)
            across = gap is not None and gap[1] - gap[0] > cfg.recent_keyframes
            pair = (min(first.id, second.id), max(first.id, second.id))
            overlap = max(cfg.overlap_merge_by_class_m.get(first.cls, cfg.overlap_merge_m),
                          cfg.overlap_merge_by_class_m.get(second.cls, cfg.overlap_merge_m))
            refused = landmarks.refused_merges.get(pair)
            if gap is not None and across:
                if not everything and refused is not None \
                        and not refused.due(keyframe):
                    continue
                joint = _separation_across(landmarks, chain, first, second, gap, cfg,
                                           overlap)
                if joint is None:
                    continue
                separation = joint
                # Forgotten below if merged.
                landmarks.refused_merges[pair] = RefusedMerge(
                    keyframe, cfg.marginal_refresh_keyframes, ties)
            else:
                separation = landmarks.covariance(first) + landmarks.covariance(second)
            # Closer than two such objects can stand: one, whatever the shared frames and
            # the χ² (two estimates of one chair 18 cm apart, each sure of itself, fail
            # the χ² until the map settles) — unless the drift between their sightings
            # could have laid one object onto another.
            overlapping = float(np.hypot(*(first.mean - second.mean))) <= overlap \
                and (not across or float(np.max(np.linalg.eigvalsh(separation)))
                     <= cfg.merge_drift_sigma_m ** 2)
            if not overlapping:
                if first.frames & second.frames:
                    continue
                if mahalanobis2(first.mean - second.mean, separation) > cfg.merge_chi2:
                    continue
                if across and _rivalled(first, second, live, means, separation, cfg):
                    # One of several it could be: a loop closure's to match. Asked again
                    # later and later while nothing is tied.
                    refresh = cfg.marginal_refresh_keyframes
                    wait = (refused or RefusedMerge(keyframe, refresh, ties)).next_rivalled_wait(
                        ties, refresh, cfg.rivalled_merge_max_wait_keyframes)
                    landmarks.refused_merges[pair] = RefusedMerge(keyframe, wait, ties,
                                                                  rivalled=True)
                    continue
            landmarks.refused_merges.pop(pair, None)
            kept, gone = (first, second) if first.id < second.id else (second, first)
            # A duplicate of a landmark seen lately carries on as one seen lately (else its
            # next sighting, the kept one no candidate, starts another); an old landmark a
            # recent one merges into stays old, an anchor for map matching (carried on, the
            # café walked round lost the closure of its lap: 3 duplicates → 4).
            landmarks.tie(kept, gone, carry_on=not across)
            tied = True
            if gone is first:
                break
    if tied:
        landmarks.graph.update()
