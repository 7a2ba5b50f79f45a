"""The landmark SLAM core: one ``step()`` per frame.

Each frame brings the odometry's pose and the frame's planar observations. The core keeps
keyframes (``keyframes``: by distance, angle, time), anchors each observation to the latest
keyframe through the odometry increment since (its covariance grows by that increment's
noise), associates the frame's observations jointly with the landmarks seen lately
(class-aware Mahalanobis gates through the odometry chain since each was seen, then one
Hungarian assignment), grows tentative landmarks from what is left (``tentatives``) and
feeds iSAM2 the new factors. At each keyframe it drops measurements that the optimised map
proves wrong (``landmark_map``), closes loops by matching maps of landmarks
(``loop_closure``) and by registering keyframe clouds (``place_recognition``), and merges
landmarks that turn out to be one object.
"""

from __future__ import annotations

import logging
import math
from collections import Counter

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from seatcane_common.transforms import between_pose2
from slam.landmarks.association import (
    assign,
    capped_covariance,
    compatible,
    information_fuse,
    mahalanobis2,
)
from slam.landmarks.config import SlamConfig
from slam.landmarks.graph import LandmarkGraph, MeasurementRecord
from slam.landmarks.keyframes import KeyframeChain
from slam.landmarks.landmark_map import Landmark, LandmarkMap, SlamStats
from slam.landmarks.loop_closure import close_loops, merge
from slam.landmarks.place_recognition import PlaceRecognizer
from slam.landmarks.planar import (
    PlanarFrame,
    PlanarObservation,
    Pose2,
    point_jacobian_wrt_pose,
    rotation,
    transform_point,
)
from slam.landmarks.tentatives import Anchored, Tentative, TentativeTracks, chance_groups

log = logging.getLogger(__name__)


class ObjectSlam:
    def __init__(self, config: SlamConfig | None = None) -> None:
        self.config = config or SlamConfig()
        self.graph = LandmarkGraph(self.config)
        self.stats = SlamStats()
        self.map = LandmarkMap(self.config, self.graph, self.stats)
        self.chain = KeyframeChain(self.config, self.graph)
        self.tentatives = TentativeTracks(self.config.association, self.stats)
        loop = self.config.loop_closure
        self.places = PlaceRecognizer(self.config.place_recognition, self.chain, self.stats) \
            if loop.enabled and self.config.place_recognition.enabled else None
        # This frame's pose = X(keyframe) ∘ delta.
        self.last_anchor: tuple[int, Pose2] = (0, (0.0, 0.0, 0.0))
        self._next_landmark = 0
        self._frame = -1
        self._since_check: list[MeasurementRecord] = []
        self._touched: set[int] = set()

    # --- the step ---------------------------------------------------------------------------
    def step(self, frame: PlanarFrame) -> None:
        self._frame += 1
        self.stats.frames += 1
        self.chain.accumulate(frame)
        new_keyframe = self.chain.advance(frame)
        keyframe = self.graph.keyframes - 1
        if new_keyframe:
            self.stats.keyframes = self.graph.keyframes
            if self.places is not None and frame.cloud is not None:
                self.places.add(keyframe, frame.cloud())
        delta = between_pose2(self.chain.odometry, frame.odometry)
        self.last_anchor = (keyframe, delta)
        delta_cov = self.chain.delta_covariance(delta, frame.t)
        anchored = [self._anchor(obs, delta, delta_cov) for obs in frame.observations]
        keyframe_pose = self.graph.pose(keyframe)
        cap = self.config.association.gate_max_sd_m
        uncapped = [self._to_world(keyframe_pose, xy, cov) for xy, cov in anchored]
        # The gates' covariances (``gate_max_sd_m``); the factors and a new landmark's
        # uncertainty keep the projection's own.
        world = [(xy, capped_covariance(cov, cap)) for xy, cov in uncapped]
        free = self._associate_landmarks(frame.observations, keyframe, keyframe_pose,
                                         anchored, world)
        for track in self.tentatives.associate(self._frame, frame.t, keyframe,
                                               frame.observations, anchored, world, free,
                                               uncapped):
            self._confirm(track)
        position = transform_point(keyframe_pose, np.array(delta[:2]))
        camera = (float(position[0]), float(position[1]), keyframe_pose[2] + delta[2])
        self.tentatives.expire(frame.t, camera, frame.view)
        self.graph.update()
        self.map.dirty |= self._touched
        self.map.refresh_means(self._touched)
        self._touched = set()
        if new_keyframe:
            self._after_keyframe()

    @staticmethod
    def _anchor(obs: PlanarObservation, delta: Pose2, delta_cov: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The observation in the keyframe's frame, through the odometry since."""
        r = rotation(delta[2])
        xy = transform_point(delta, obs.xy)
        jacobian = point_jacobian_wrt_pose(delta, obs.xy)
        cov = r @ obs.covariance @ r.T + jacobian @ delta_cov @ jacobian.T
        return xy, cov

    @staticmethod
    def _to_world(pose: Pose2, xy: NDArray[np.float64], cov: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position at the pose estimate, with the measurement's own covariance only
        (the pose's uncertainty enters the gates, relative to each landmark)."""
        r = rotation(pose[2])
        return transform_point(pose, xy), r @ cov @ r.T

    def _innovation_covariance(self, landmark: Landmark, keyframe: int, pose: Pose2,
                               xy: NDArray[np.float64], measured: NDArray[np.float64]
                               ) -> NDArray[np.float64]:
        """S of the innovation landmark − pose ⊕ xy, for a landmark seen lately.

        The landmark and the pose are correlated through the short odometry chain since it
        was last seen: S is the landmark's own uncertainty, the chain's, and the
        measurement's. (The pose's absolute marginal would count the drift before the
        landmark was first seen, which the two share, and open the gate to its neighbours.)
        """
        jacobian = point_jacobian_wrt_pose(pose, xy)
        rel = self.chain.relative(landmark.last_keyframe, keyframe)
        return landmark.local_covariance + measured + jacobian @ rel @ jacobian.T

    def _associate_landmarks(self, observations: list[PlanarObservation], keyframe: int,
                             keyframe_pose: Pose2, anchored: Anchored, world: Anchored
                             ) -> list[int]:
        """Joint assignment to the landmarks seen lately; returns the observations left.

        Landmarks not seen for long are not candidates here: after a long excursion the
        drift puts several of them inside any honest gate, and independent choices would be
        inconsistent. They are found again by matching the local map to the old one
        (``loop_closure.close_loops``), which ties the pairs and closes the loop.
        """
        cfg = self.config.association
        live = self.map.live()
        if not observations or not live:
            return list(range(len(observations)))
        means = np.array([lm.mean for lm in live])
        costs = np.full((len(observations), len(live)), np.inf)
        recent = np.array([keyframe - lm.last_keyframe <= cfg.recent_keyframes for lm in live])
        for row, (obs, (w_xy, w_cov)) in enumerate(zip(observations, world, strict=True)):
            xy = anchored[row][0]
            near = np.flatnonzero(recent & (np.hypot(*(means - w_xy).T)
                                            <= cfg.candidate_radius_m))
            for column in near:
                landmark = live[column]
                if compatible(obs.cls, obs.role, landmark.cls, landmark.role,
                              cfg.seat_classes_interchangeable):
                    costs[row, column] = mahalanobis2(
                        landmark.mean - w_xy,
                        self._innovation_covariance(landmark, keyframe, keyframe_pose, xy, w_cov))
        taken = set()
        for row, col in assign(costs, cfg.gate_chi2):
            landmark = live[col]
            obs = observations[row]
            xy, cov = anchored[row]
            record = MeasurementRecord(keyframe, landmark.id, xy, cov,
                                       observation_id=obs.observation_id,
                                       extra_sigma_m=cfg.extra_sigma_m(obs.role))
            self.graph.add_measurement(record)
            self._since_check.append(record)
            landmark.classes[obs.cls] += 1
            landmark.frames.add(self._frame)
            landmark.last_keyframe = keyframe
            landmark.local_covariance = information_fuse(
                landmark.mean, landmark.local_covariance, world[row][0], world[row][1])[1]
            self._touched.add(landmark.id)
            self.stats.associated += 1
            taken.add(row)
        return [row for row in range(len(observations)) if row not in taken]

    def _confirm(self, track: Tentative) -> None:
        """A tentative seen often enough becomes a landmark, with its buffered measurements."""
        landmark = Landmark(self._next_landmark, track.role, mean=track.mean.copy(),
                            covariance=track.full_covariance.copy(),
                            covariance_keyframe=self.graph.keyframes - 1,
                            last_keyframe=track.last_keyframe,
                            first_keyframe=min(r.keyframe for r in track.buffered),
                            local_covariance=track.covariance.copy())
        self._next_landmark += 1
        self.graph.add_landmark(landmark.id, track.mean)
        for record in track.buffered:
            record.landmark = landmark.id
            self.graph.add_measurement(record)
            self._since_check.append(record)
        landmark.classes = track.classes
        landmark.frames = track.frames
        self.map.landmarks[landmark.id] = landmark
        self._touched.add(landmark.id)
        self.stats.confirmed += 1
        log.debug("landmark %d (%s) confirmed after %d frames", landmark.id, landmark.cls,
                  len(track.frames))

    def _absorb_lost(self) -> list[MeasurementRecord]:
        """The final pass over the tentatives that expired unplaced: on the settled map,
        each goes to the one landmark it can only be. Most were glimpses of an object on a
        revisit, before the loop closed, when its landmark was old and no candidate (a
        café walked round loses 2–3 % of its sightings so). Returns the measurements
        placed."""
        placed = []
        live = self.map.live()
        for track in self.tentatives.lost:
            mean, covariance, _ = self._settled_estimate(track)
            landmark = self._only_landmark(track, mean, covariance, live)
            if landmark is not None:
                self._join(track, landmark)
                placed.append(track)
        if placed:
            self.tentatives.lost = [t for t in self.tentatives.lost if t not in placed]
            self.graph.update()
            self.graph.settle()
        return [record for track in placed for record in track.buffered]

    def _settled_estimate(self, track: Tentative) -> tuple[NDArray[np.float64],
                                                            NDArray[np.float64],
                                                            NDArray[np.float64]]:
        """A track's sightings fused at the settled poses: its mean, with the gates' capped
        covariance and with the projection's own."""
        cap = self.config.association.gate_max_sd_m
        sightings = [self._to_world(self.graph.pose(record.keyframe), record.xy,
                                    record.covariance) for record in track.buffered]
        mean, own = sightings[0]
        covariance = capped_covariance(own, cap)
        for xy, cov in sightings[1:]:
            fused, covariance = information_fuse(mean, covariance, xy,
                                                 capped_covariance(cov, cap))
            own = information_fuse(mean, own, xy, cov)[1]
            mean = fused
        return mean, covariance, own

    def _confirm_lost(self) -> None:
        """The expired tentatives still unplaced that are one object between them become
        a landmark (``AssociationConfig.confirm_expired``): a chair glimpsed now and then,
        never ``confirm_hits`` times inside the timeout, is mapped as the EKF baseline maps
        it, and a false detection, which does not come back to one place, stays lost."""
        cfg = self.config.association
        singles = {track.id: self._settled_estimate(track) for track in self.tentatives.lost}
        groups = []
        for track in self.tentatives.lost:
            mean, covariance, own = singles[track.id]
            groups.append(Tentative(track.id, track.role, mean.copy(), covariance, own,
                                    track.last_t, Counter(track.classes), set(track.frames),
                                    list(track.buffered), track.last_keyframe))
        by_id = {group.id: group for group in groups}
        members = {group.id: [group.id] for group in groups}
        costs: dict[tuple[int, int], float] = {}

        def gate(first: Tentative, second: Tentative) -> None:
            cost = self._tracks_cost(first, second)
            if cost <= cfg.tentative_stale_gate_chi2:
                costs[(first.id, second.id)] = cost

        for a, first in enumerate(groups):
            for second in groups[a + 1:]:
                gate(first, second)
        while costs:
            (a, b), _ = min(costs.items(), key=lambda item: item[1])
            first = by_id[a]
            first.merge(by_id.pop(b))
            members[a] += members.pop(b)
            costs = {pair: cost for pair, cost in costs.items()
                     if a not in pair and b not in pair}
            for other in by_id.values():
                if other.id != a:
                    gate(first, other)
        groups = list(by_id.values())
        live = self.map.live()
        area = mapped_area([estimate[0] for estimate in singles.values()]
                           + [landmark.mean for landmark in live])
        placed: set[int] = set()
        for group in groups:
            if len(group.frames) < cfg.confirm_hits:
                continue
            cls = group.classes.most_common(1)[0][0]
            alike = sum(1 for track in self.tentatives.lost if compatible(
                track.classes.most_common(1)[0][0], track.role, cls, group.role,
                cfg.seat_classes_interchangeable))
            pair = 2.0 * np.mean([singles[i][1] for i in members[group.id]], axis=0)
            gate_area = math.pi * cfg.tentative_stale_gate_chi2 * math.sqrt(
                max(float(np.linalg.det(pair)), 0.0))
            chance = chance_groups(alike, area, gate_area, len(members[group.id]))
            if chance > cfg.confirm_expired_max_chance:
                log.debug("expired tracks %s (%s) left lost: %.2f such groups by chance",
                          members[group.id], cls, chance)
                continue
            gated = self._gated_landmarks(group, group.mean, group.covariance, live)
            if not gated:
                self._confirm(group)
                self.stats.confirmed_late += 1
            else:
                landmark = self._decisive(gated)
                if landmark is None:
                    continue   # several it could be: left lost, as one track would be
                self._join(group, landmark)
            placed.update(members[group.id])
        if placed:
            self.tentatives.lost = [t for t in self.tentatives.lost if t.id not in placed]
            self.graph.update()
            self.graph.settle()
            self.map.refresh_means(set(self.landmarks))

    def _tracks_cost(self, first: Tentative, second: Tentative) -> float:
        """χ² of two (fused) tracks being one object: inf where their classes are
        incompatible, a frame saw both, or they lie farther apart than the candidate
        radius; the odometry chain's uncertainty between their nearest sightings is in it."""
        cfg = self.config.association
        if first.frames & second.frames or not compatible(
                first.classes.most_common(1)[0][0], first.role,
                second.classes.most_common(1)[0][0], second.role,
                cfg.seat_classes_interchangeable) \
                or np.hypot(*(first.mean - second.mean)) > cfg.candidate_radius_m:
            return float("inf")
        pairs = [(abs(a.keyframe - b.keyframe), a, b) for a in first.buffered
                 for b in second.buffered]
        _, near, far = min(pairs, key=lambda pair: pair[0])
        since, until = sorted((near.keyframe, far.keyframe))
        jacobian = point_jacobian_wrt_pose(self.graph.pose(far.keyframe), far.xy)
        innovation = first.covariance + second.covariance \
            + jacobian @ self.chain.relative(since, until) @ jacobian.T
        return mahalanobis2(first.mean - second.mean, innovation)

    def _only_landmark(self, track: Tentative, mean: NDArray[np.float64],
                       covariance: NDArray[np.float64], candidates: list[Landmark]
                       ) -> Landmark | None:
        """The landmark among ``candidates`` the track at ``mean``, ``covariance`` can only
        be: the one of a compatible class, never seen in a frame with it, inside the χ²
        gate (``gate_chi2``), or of several the nearest by ``absorb_margin_chi2`` at least;
        None when none is, or several with none so much nearer (``_gated_landmarks``)."""
        return self._decisive(self._gated_landmarks(track, mean, covariance, candidates))

    def _decisive(self, gated: list[tuple[float, Landmark]]) -> Landmark | None:
        """Of the landmarks gated (with their χ²), the only one, or the nearest where
        every other is ``absorb_margin_chi2`` farther at least; else None."""
        if len(gated) == 1:
            return gated[0][1]
        margin = self.config.association.absorb_margin_chi2
        if len(gated) < 2 or margin is None:
            return None
        ordered = sorted(gated, key=lambda pair: pair[0])
        return ordered[0][1] if ordered[1][0] - ordered[0][0] >= margin else None

    def _gated_landmarks(self, track: Tentative, mean: NDArray[np.float64],
                         covariance: NDArray[np.float64], candidates: list[Landmark]
                         ) -> list[tuple[float, Landmark]]:
        """The landmarks among ``candidates`` of a compatible class, never seen in a frame
        with the track, inside the χ² gate (``gate_chi2``) of the track at ``mean``,
        ``covariance``, with their χ². The gate holds the landmark's marginal and the
        odometry chain's uncertainty between the track's last sighting and the landmark's
        nearest (the chain's alone: loose where a loop closed between, which only makes a
        second candidate likelier and the pass more careful)."""
        cfg = self.config.association
        last = track.buffered[-1]
        jacobian = point_jacobian_wrt_pose(self.graph.pose(last.keyframe), last.xy)
        cls = track.classes.most_common(1)[0][0]
        gated = []
        for landmark in candidates:
            if landmark.frames & track.frames \
                    or np.hypot(*(landmark.mean - mean)) > cfg.candidate_radius_m \
                    or not compatible(cls, track.role, landmark.cls, landmark.role,
                                      cfg.seat_classes_interchangeable):
                continue
            nearest = min((landmark.first_keyframe, landmark.last_keyframe),
                          key=lambda k: abs(k - last.keyframe))
            since, until = sorted((nearest, last.keyframe))
            innovation = landmark.covariance + covariance \
                + jacobian @ self.chain.relative(since, until) @ jacobian.T
            cost = mahalanobis2(landmark.mean - mean, innovation)
            if cost <= cfg.gate_chi2:
                gated.append((cost, landmark))
        return gated

    def _join(self, track: Tentative, landmark: Landmark) -> None:
        """The track's measurements become the landmark's (``finish`` checks their
        residuals with every other measurement's next)."""
        for record in track.buffered:
            record.landmark = landmark.id
            self.graph.add_measurement(record)
        landmark.classes.update(track.classes)
        landmark.frames |= track.frames
        self.stats.absorbed += 1
        log.debug("tentative of %d frames absorbed into landmark %d", len(track.frames),
                  landmark.id)

    # --- at each keyframe -------------------------------------------------------------------
    def _after_keyframe(self) -> None:
        self.map.refresh_means(self.map.dirty)
        self.map.reject(self._since_check)
        self._since_check = []
        if not self.config.loop_closure.enabled:
            return
        if self.graph.keyframes % self.config.loop_closure.every_keyframes == 0 and \
                close_loops(self.map, self.chain, self.config):
            self.stats.loop_closures += 1
        # Every keyframe: a revisit may last only a few (it costs nothing elsewhere).
        if self.places is not None and self.places.recognise():
            self.stats.loop_closures += 1
            self.map.ties += 1   # pose constraints: they settle rivalled pairs as ties do
            self.map.refresh_means()
        merge(self.map, self.config, self.chain)

    def merge_all(self) -> None:
        """Merge every pair of landmarks that are one object, not only those changed since
        the last keyframe: before a choice, a duplicate seen long ago (a chair by the door,
        left behind) would split that seat's anchoring and stand for a second seat."""
        merge(self.map, self.config, self.chain, everything=True)

    # --- results ----------------------------------------------------------------------------
    def finish(self) -> None:
        """Settle the map: flush, let iSAM2 relinearise to convergence, re-check every
        measurement, merge, refresh covariances. Place recognition's open registrations are
        answered first, and its worker ends."""
        if self.places is not None:
            if self.places.drain():
                self.stats.loop_closures += 1
                self.map.ties += 1
            self.places.close()
        self.graph.update()
        self.graph.settle()
        self.map.refresh_means(set(self.landmarks))
        # Placing a glimpse of a revisit in the landmark seen before the loop is a loop
        # closure: not done without loop closure (the baseline that measures it).
        places_lost = self.config.association.absorb_expired \
            and self.config.loop_closure.enabled
        if places_lost and self.tentatives.lost:
            for landmark in self.map.live():   # the gates take the settled marginals
                self.map.refresh_covariance(landmark)
            self._absorb_lost()
            if self.config.association.confirm_expired and self.tentatives.lost:
                self._confirm_lost()
        self.map.reject([r for r in self.graph.measurements if not r.removed])
        self._refresh_all()
        if self.config.loop_closure.enabled:
            merge(self.map, self.config, self.chain, everything=True)
        self._refresh_all()
        if places_lost and self.tentatives.lost:
            # Again on the merged map: two landmarks of one object, merged only now, both
            # passed a glimpse's gate, and it had joined neither (a table's glimpse 0.6 m
            # from its landmark, lost; two of a café's three such in one trial).
            placed = self._absorb_lost()
            if placed:
                self.map.reject(placed)
                self._refresh_all()

    def _refresh_all(self) -> None:
        for landmark in self.landmarks.values():
            landmark.mean = self.graph.landmark(landmark.id)
            self.map.refresh_covariance(landmark)

    @property
    def landmarks(self) -> dict[int, Landmark]:
        """Every landmark by id, merged ones included (see :meth:`resolve`)."""
        return self.map.landmarks

    @property
    def keyframe_times(self) -> list[float]:
        return self.chain.times

    @property
    def expired_records(self) -> list[MeasurementRecord]:
        """Measurements of tentatives that were forgotten (evaluation counts them lost)."""
        return self.tentatives.expired_records

    def resolve(self, landmark_id: int) -> int:
        """The landmark a (possibly merged) landmark id now stands for."""
        return self.map.resolve(landmark_id)

    @property
    def frame_index(self) -> int:
        """The index of the frame last stepped (what ``Landmark.frames`` holds)."""
        return self._frame

    def live_landmarks(self) -> list[Landmark]:
        return self.map.live()

    def trajectory(self) -> list[tuple[float, Pose2]]:
        return [(t, self.graph.pose(i)) for i, t in enumerate(self.keyframe_times)]


def mapped_area(points: list[NDArray[np.float64]]) -> float:
    """The area (m²) of the convex hull of ``points``; 0 for fewer than three or a line."""
    if len(points) < 3:
        return 0.0
    try:
        return float(ConvexHull(np.asarray(points)).volume)
    except QhullError:
        return 0.0
