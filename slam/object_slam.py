"""The landmark SLAM core: one ``step()`` per frame.

Each frame brings the odometry's pose and the frame's planar observations. The core keeps
keyframes (by distance, angle, time), anchors each observation to the latest keyframe through
the odometry increment since (its covariance grows by that increment's noise), associates the
frame's observations jointly with the mapped landmarks (class-aware Mahalanobis gates from
iSAM2's marginals, then one Hungarian assignment), grows tentative landmarks from what is
left, promotes them to the graph once seen often enough and forgets them otherwise, and feeds
iSAM2 the new factors. At each keyframe it drops measurements that the optimised map proves
wrong and merges landmarks that turn out to be one object.
"""

from __future__ import annotations

import logging
import math
from collections import Counter, OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import gtsam
import numpy as np
from numpy.typing import NDArray

from seatcane_common.transforms import between_pose2, compose_pose2
from slam.association import (
    assign,
    best_pose_hypothesis,
    compatible,
    information_fuse,
    mahalanobis2,
)
from slam.backend_config import BackendConfig, OdometryNoise
from slam.graph import LandmarkGraph, MeasurementRecord
from slam.loop_verification import PlaceMatch, Tolerance, verified
from slam.place_recognition import PreparedCloud, prepare, register
from slam.planar import (
    PlanarObservation,
    Pose2,
    point_jacobian_wrt_pose,
    rotation,
    transform_point,
)

log = logging.getLogger(__name__)

# A relocalised pose must be one the prior allows: χ² 0.999 quantile, 3 dof.
POSE_GATE_CHI2 = 16.27
# Keyframe clouds kept with their features (a few MB each at 5 cm voxels).
PREPARED_CLOUD_CACHE = 16
# Ranking old views for registration: a turn of one radian separates two views about as
# much as a walk of this many metres (what a 87° field of view shares at 2–4 m).
VIEW_TURN_M = 3.0


@dataclass(frozen=True)
class PlanarFrame:
    """One frame's input: time, the odometry's floor pose (its own world frame) and what was
    seen, in this pose's level frame."""

    t: float
    odometry: Pose2
    observations: list[PlanarObservation]
    # The covariance of the odometry increment from the previous frame, when the source gives
    # one (a dataset); otherwise the backend's odometry noise model stands for it.
    increment_covariance: NDArray[np.float64] | None = None
    # The frame's levelled point cloud (``place_recognition.level_cloud``), made only if the
    # frame becomes a keyframe: for place recognition.
    cloud: Callable[[], NDArray[np.float32]] | None = None
    # A gyro's heading change since the previous frame (rad, about the world's vertical) and
    # its σ: fused in the graph as its own factor between keyframes, beside the odometry.
    gyro_yaw: float | None = None
    gyro_yaw_sigma_rad: float = 0.0


@dataclass
class Landmark:
    id: int
    role: str
    classes: Counter[str] = field(default_factory=Counter)
    frames: set[int] = field(default_factory=set)
    true_ids: Counter[str | None] = field(default_factory=Counter)
    mean: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    covariance: NDArray[np.float64] = field(default_factory=lambda: np.eye(2))
    covariance_keyframe: int = -1
    merged_into: int | None = None
    last_keyframe: int = 0       # the latest keyframe that saw it
    # Its uncertainty relative to the poses that saw it (their measurements fused), for
    # gating while the chain of odometry since then is short.
    local_covariance: NDArray[np.float64] = field(default_factory=lambda: np.eye(2))

    @property
    def cls(self) -> str:
        return self.classes.most_common(1)[0][0]

    @property
    def observations(self) -> int:
        return sum(self.classes.values())


@dataclass
class Tentative:
    """An object seen too few times to be trusted yet."""

    id: int
    role: str
    mean: NDArray[np.float64]
    covariance: NDArray[np.float64]
    last_t: float
    classes: Counter[str] = field(default_factory=Counter)
    frames: set[int] = field(default_factory=set)
    buffered: list[MeasurementRecord] = field(default_factory=list)
    last_keyframe: int = 0


@dataclass
class SlamStats:
    frames: int = 0
    keyframes: int = 0
    associated: int = 0
    tentative_hits: int = 0
    confirmed: int = 0
    expired: int = 0
    expired_observations: int = 0
    rejected: int = 0
    merged: int = 0
    dropped: int = 0         # landmarks whose every measurement was proven wrong
    loop_closures: int = 0
    place_matches: int = 0   # loop closures from point-cloud registration


def odometry_sigmas(delta: Pose2, dt: float, noise: OdometryNoise) -> tuple[float, float, float]:
    """σ of an odometry increment (x, y, yaw) from what it travelled and how long it took."""
    distance = math.hypot(delta[0], delta[1])
    sigma_xy = max(noise.translation_floor_sigma_m, noise.translation_sigma_per_m * distance)
    sigma_yaw = max(noise.yaw_floor_sigma_rad,
                    noise.yaw_sigma_per_rad * abs(delta[2]) + noise.yaw_sigma_rad_per_s * dt)
    return sigma_xy, sigma_xy, sigma_yaw


def needs_keyframe(last: Pose2, pose: Pose2, elapsed_s: float, distance_m: float,
                   angle_rad: float, interval_s: float) -> bool:
    """The keyframe policy: moved, turned or waited enough since the last keyframe."""
    step = between_pose2(last, pose)
    return (math.hypot(step[0], step[1]) >= distance_m or abs(step[2]) >= angle_rad
            or elapsed_s >= interval_s)


class ObjectSlam:
    def __init__(self, config: BackendConfig | None = None) -> None:
        self.config = config or BackendConfig()
        self.graph = LandmarkGraph(self.config)
        self.landmarks: dict[int, Landmark] = {}
        self.tentatives: dict[int, Tentative] = {}
        self.stats = SlamStats()
        self.keyframe_times: list[float] = []
        self._keyframe_odometry: Pose2 = (0.0, 0.0, 0.0)
        self._keyframe_t = 0.0
        # Cumulative odometry variance along the keyframe chain (x-y per axis, yaw), so the
        # uncertainty between two keyframes is a difference.
        self._chain_xy: list[float] = [0.0]
        self._chain_yaw: list[float] = [0.0]
        self._previous_odometry: Pose2 = (0.0, 0.0, 0.0)
        self._given_covariance: NDArray[np.float64] | None = None  # since the keyframe
        # The gyro's heading change and variance since the last keyframe.
        self._gyro_yaw, self._gyro_var, self._gyro_frames = 0.0, 0.0, 0
        self._next_landmark = 0
        self._next_tentative = 0
        self._frame = -1
        self._since_check: list[MeasurementRecord] = []
        self._touched: set[int] = set()
        self._merge_dirty: set[int] = set()
        self._clouds: dict[int, NDArray[np.float32]] = {}
        self.last_anchor: tuple[int, Pose2] = (0, (0.0, 0.0, 0.0))
        self._last_registration = -(10**9)
        self._prepared: OrderedDict[int, PreparedCloud] = OrderedDict()
        self._place_pending: list[PlaceMatch] = []
        self.expired_records: list[MeasurementRecord] = []

    # --- the step ---------------------------------------------------------------------------
    def step(self, frame: PlanarFrame) -> None:
        self._frame += 1
        self.stats.frames += 1
        self._accumulate(frame)
        self._accumulate_gyro(frame)
        new_keyframe = self._keyframe(frame)
        keyframe = self.graph.keyframes - 1
        delta = between_pose2(self._keyframe_odometry, frame.odometry)
        self.last_anchor = (keyframe, delta)   # this frame's pose = X(keyframe) ∘ delta
        delta_cov = self._delta_covariance(delta, frame.t)
        anchored = [self._anchor(obs, delta, delta_cov) for obs in frame.observations]
        keyframe_pose = self.graph.pose(keyframe)
        world = [self._to_world(keyframe_pose, xy, cov) for xy, cov in anchored]
        free = self._associate_landmarks(frame, keyframe, keyframe_pose, anchored, world)
        self._associate_tentatives(frame, keyframe, anchored, world, free)
        self._expire(frame.t)
        self.graph.update()
        self._refresh_touched()
        if new_keyframe:
            self._after_keyframe()

    def _accumulate_gyro(self, frame: PlanarFrame) -> None:
        if frame.gyro_yaw is not None and self.graph.keyframes > 0:
            self._gyro_yaw += frame.gyro_yaw
            self._gyro_var += frame.gyro_yaw_sigma_rad ** 2
            self._gyro_frames += 1

    def _accumulate(self, frame: PlanarFrame) -> None:
        """Carry a given increment covariance to the keyframe's frame (first order)."""
        if frame.increment_covariance is None or self.graph.keyframes == 0:
            self._previous_odometry = frame.odometry
            return
        increment = between_pose2(self._previous_odometry, frame.odometry)
        if self._given_covariance is None:
            self._given_covariance = np.zeros((3, 3))
        # δ_kf→now = δ_kf→prev ∘ inc: the older part's error is seen through inc⁻¹'s adjoint.
        adjoint = gtsam.Pose2(*increment).inverse().AdjointMap()
        self._given_covariance = (adjoint @ self._given_covariance @ adjoint.T
                                  + frame.increment_covariance)
        self._previous_odometry = frame.odometry

    def _delta_covariance(self, delta: Pose2, t: float) -> NDArray[np.float64]:
        if self._given_covariance is not None:
            return self._given_covariance
        return np.diag(np.square(odometry_sigmas(delta, t - self._keyframe_t,
                                                 self.config.odometry)))

    def _keyframe(self, frame: PlanarFrame) -> bool:
        kf = self.config.keyframes
        if self.graph.keyframes == 0:
            self.graph.add_first_pose(frame.odometry)
        elif needs_keyframe(self._keyframe_odometry, frame.odometry, frame.t - self._keyframe_t,
                            kf.distance_m, kf.angle_rad, kf.interval_s):
            delta = between_pose2(self._keyframe_odometry, frame.odometry)
            guess = compose_pose2(self.graph.pose(self.graph.keyframes - 1), delta)
            step_cov = self._delta_covariance(delta, frame.t)
            self.graph.add_pose(delta, step_cov, guess)
            self._chain_xy.append(self._chain_xy[-1] + 0.5 * float(step_cov[0, 0] + step_cov[1, 1]))
            self._chain_yaw.append(self._chain_yaw[-1] + float(step_cov[2, 2]))
            if self._given_covariance is not None:
                self._given_covariance = np.zeros((3, 3))
            if self._gyro_frames:
                keyframe = self.graph.keyframes - 1
                self.graph.add_heading_constraint(
                    keyframe - 1, keyframe, self._gyro_yaw,
                    max(math.sqrt(self._gyro_var), self.config.odometry.yaw_floor_sigma_rad))
                self._gyro_yaw, self._gyro_var, self._gyro_frames = 0.0, 0.0, 0
        else:
            return False
        # No iSAM2 update here: the pose waits for this frame's measurements (one update
        # per frame), and its estimate meanwhile is the guess.
        self._keyframe_odometry = frame.odometry
        self._keyframe_t = frame.t
        self.keyframe_times.append(frame.t)
        self.stats.keyframes = self.graph.keyframes
        loop = self.config.loop_closure
        if frame.cloud is not None and loop.enabled and loop.registration:
            self._clouds[self.graph.keyframes - 1] = frame.cloud()
        return True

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
        since = landmark.last_keyframe
        rel = np.diag([self._chain_xy[keyframe] - self._chain_xy[since]] * 2
                      + [self._chain_yaw[keyframe] - self._chain_yaw[since]])
        return landmark.local_covariance + measured + jacobian @ rel @ jacobian.T

    def _compatible(self, obs: PlanarObservation, cls: str, role: str) -> bool:
        return compatible(obs.cls, obs.role, cls, role,
                          self.config.association.seat_classes_interchangeable)

    def _associate_landmarks(self, frame: PlanarFrame, keyframe: int, keyframe_pose: Pose2,
                             anchored: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
                             world: list[tuple[NDArray[np.float64], NDArray[np.float64]]]
                             ) -> list[int]:
        """Joint assignment to the landmarks seen lately; returns the observations left.

        Landmarks not seen for long are not candidates here: after a long excursion the
        drift puts several of them inside any honest gate, and independent choices would be
        inconsistent. They are found again by matching the local map to the old one
        (``_close_loops``), which ties the pairs and closes the loop.
        """
        cfg = self.config.association
        live = [lm for lm in self.landmarks.values() if lm.merged_into is None]
        if not frame.observations or not live:
            return list(range(len(frame.observations)))
        means = np.array([lm.mean for lm in live])
        costs = np.full((len(frame.observations), len(live)), np.inf)
        recent = np.array([keyframe - lm.last_keyframe <= cfg.recent_keyframes for lm in live])
        for row, (obs, (w_xy, w_cov)) in enumerate(zip(frame.observations, world, strict=True)):
            xy = anchored[row][0]
            near = np.flatnonzero(recent & (np.hypot(*(means - w_xy).T)
                                            <= cfg.candidate_radius_m))
            for column in near:
                landmark = live[column]
                if self._compatible(obs, landmark.cls, landmark.role):
                    costs[row, column] = mahalanobis2(
                        landmark.mean - w_xy,
                        self._innovation_covariance(landmark, keyframe, keyframe_pose, xy, w_cov))
        pairs = assign(costs, cfg.gate_chi2)
        taken = set()
        for row, col in pairs:
            landmark = live[col]
            obs = frame.observations[row]
            xy, cov = anchored[row]
            record = MeasurementRecord(keyframe, landmark.id, xy, cov,
                                       true_object_id=obs.true_object_id,
                                       observation_id=obs.observation_id)
            self.graph.add_measurement(record)
            self._since_check.append(record)
            self._note(landmark, obs)
            landmark.last_keyframe = keyframe
            landmark.local_covariance = information_fuse(
                landmark.mean, landmark.local_covariance, world[row][0], world[row][1])[1]
            self._touched.add(landmark.id)
            self.stats.associated += 1
            taken.add(row)
        return [row for row in range(len(frame.observations)) if row not in taken]

    def _note(self, landmark: Landmark, obs: PlanarObservation) -> None:
        landmark.classes[obs.cls] += 1
        landmark.frames.add(self._frame)
        landmark.true_ids[obs.true_object_id] += 1

    def _landmark_covariance(self, landmark: Landmark) -> NDArray[np.float64]:
        every = self.config.association.marginal_refresh_keyframes
        if self.graph.keyframes - 1 - landmark.covariance_keyframe >= every:
            landmark.covariance = self.graph.landmark_covariance(landmark.id)
            landmark.covariance_keyframe = self.graph.keyframes - 1
        return landmark.covariance

    def _associate_tentatives(self, frame: PlanarFrame, keyframe: int,
                              anchored: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
                              world: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
                              free: list[int]) -> None:
        cfg = self.config.association
        tracks = list(self.tentatives.values())
        costs = np.full((len(free), len(tracks)), np.inf)
        for i, row in enumerate(free):
            obs = frame.observations[row]
            w_xy, w_cov = world[row]
            for j, track in enumerate(tracks):
                if self._frame in track.frames or \
                        not self._compatible(obs, track.classes.most_common(1)[0][0], track.role):
                    continue
                if np.hypot(*(track.mean - w_xy)) > cfg.candidate_radius_m:
                    continue
                costs[i, j] = mahalanobis2(track.mean - w_xy, track.covariance + w_cov)
        matched = dict(assign(costs, cfg.gate_chi2))
        for i, row in enumerate(free):
            obs = frame.observations[row]
            xy, cov = anchored[row]
            w_xy, w_cov = world[row]
            record = MeasurementRecord(keyframe, -1, xy, cov, true_object_id=obs.true_object_id,
                                       observation_id=obs.observation_id)
            if i in matched:
                track = tracks[matched[i]]
                track.mean, track.covariance = information_fuse(track.mean, track.covariance,
                                                                w_xy, w_cov)
                self.stats.tentative_hits += 1
            else:
                track = Tentative(self._next_tentative, obs.role, w_xy, w_cov, frame.t)
                self._next_tentative += 1
                self.tentatives[track.id] = track
            track.classes[obs.cls] += 1
            track.frames.add(self._frame)
            track.last_t = frame.t
            track.last_keyframe = keyframe
            track.buffered.append(record)
            if len(track.frames) >= cfg.confirm_hits:
                self._confirm(track, frame.observations[row])

    def _confirm(self, track: Tentative, last: PlanarObservation) -> None:
        landmark = Landmark(self._next_landmark, track.role, mean=track.mean.copy(),
                            covariance=track.covariance.copy(),
                            covariance_keyframe=self.graph.keyframes - 1,
                            last_keyframe=track.last_keyframe,
                            local_covariance=track.covariance.copy())
        self._next_landmark += 1
        self.graph.add_landmark(landmark.id, track.mean)
        for record in track.buffered:
            record.landmark = landmark.id
            self.graph.add_measurement(record)
            self._since_check.append(record)
        landmark.classes = track.classes
        landmark.frames = track.frames
        landmark.true_ids = Counter(r.true_object_id for r in track.buffered)
        self.landmarks[landmark.id] = landmark
        self._touched.add(landmark.id)
        del self.tentatives[track.id]
        self.stats.confirmed += 1
        log.debug("landmark %d (%s) confirmed after %d frames", landmark.id, last.cls,
                  len(track.frames))

    def _expire(self, t: float) -> None:
        timeout = self.config.association.tentative_timeout_s
        for track in [tr for tr in self.tentatives.values() if t - tr.last_t > timeout]:
            self.expired_records.extend(track.buffered)
            self.stats.expired += 1
            self.stats.expired_observations += len(track.buffered)
            del self.tentatives[track.id]

    def _refresh_touched(self) -> None:
        self._merge_dirty |= self._touched
        for landmark_id in self._touched:
            self.landmarks[landmark_id].mean = self.graph.landmark(landmark_id)
        self._touched = set()

    # --- at each keyframe -------------------------------------------------------------------
    def _after_keyframe(self) -> None:
        for landmark_id in self._merge_dirty:
            self.landmarks[landmark_id].mean = self.graph.landmark(landmark_id)
        self._reject(self._since_check)
        self._since_check = []
        if self.config.loop_closure.enabled:
            if self.graph.keyframes % self.config.loop_closure.every_keyframes == 0:
                self._close_loops()
            # Every keyframe: a revisit may last only a few (it costs nothing elsewhere).
            self._recognise_place()
            self._merge()

    def _reject(self, records: list[MeasurementRecord]) -> None:
        """Remove the factors of measurements that the optimised map proves wrong."""
        limit = self.config.association.reject_chi2
        poses: dict[int, Pose2] = {}
        wrong = []
        for record in records:
            if record.removed or record.landmark < 0:
                continue
            landmark = self.landmarks[record.landmark]
            if record.keyframe not in poses:
                poses[record.keyframe] = self.graph.pose(record.keyframe)
            pose = poses[record.keyframe]
            predicted = rotation(pose[2]).T @ (landmark.mean - np.array(pose[:2]))
            if mahalanobis2(predicted - record.xy, record.covariance) > limit:
                wrong.append(record)
        for record in wrong:
            self.graph.remove_measurement(record)
            landmark = self.landmarks[record.landmark]
            landmark.true_ids[record.true_object_id] -= 1
            self.stats.rejected += 1
        if wrong:
            log.debug("removed %d measurements proven wrong", len(wrong))
            self._drop_orphans({r.landmark for r in wrong})
            self.graph.update()

    def _close_loops(self) -> None:
        """Match the landmarks seen lately to those not seen for long, as rigid maps.

        A rigid transform from two pairs of landmarks of consistent spacing (hypothesis and
        test, as in ``best_pose_hypothesis``) must bring at least ``min_matches`` of the
        recent landmarks onto old ones of a compatible class; the pairs are then tied, and
        iSAM2 distributes the correction over the loop.
        """
        cfg = self.config.association
        loop = self.config.loop_closure
        keyframe = self.graph.keyframes - 1
        live = [lm for lm in self.landmarks.values() if lm.merged_into is None]
        recent = [lm for lm in live if keyframe - lm.last_keyframe <= cfg.recent_keyframes]
        # Old: not seen for twice the recent window, so the two maps do not overlap in time.
        old = [lm for lm in live if keyframe - lm.last_keyframe > 2 * cfg.recent_keyframes]
        if len(recent) < loop.min_matches or len(old) < loop.min_matches:
            return
        # The newest pose sits at the root of the Bayes tree: its marginal is cheap.
        pose_cov = self.graph.pose_covariance(keyframe)
        reach = loop.search_radius_m + 3.0 * math.sqrt(float(np.trace(pose_cov[:2, :2])))
        centre = np.array(self.graph.pose(keyframe)[:2])
        old = [lm for lm in old if np.hypot(*(lm.mean - centre)) <= reach]
        if len(old) < loop.min_matches:
            return
        # Both maps about the current position: the transform's translation is then the
        # shift there (about the world origin a small turn would read as a large shift).
        local = np.array([lm.mean for lm in recent]) - centre
        means = np.array([lm.mean for lm in old]) - centre
        match_var = loop.match_sigma_m ** 2
        candidates = [np.array([j for j, o in enumerate(old)
                                if compatible(r.cls, r.role, o.cls, o.role,
                                              cfg.seat_classes_interchangeable)
                                and np.hypot(*(o.mean - r.mean)) <= reach], dtype=np.intp)
                      for r in recent]
        # The shift between the two maps is the drift of the odometry chain since the old
        # landmarks were last seen: its variance bounds the transform (the heading's share
        # acts through the loop's size). The absolute pose marginal would be far looser,
        # and a corridor lined with chairs offers a shifted match at every chair.
        shift_var, drift_yaw = self._drift(min(lm.last_keyframe for lm in old), keyframe)
        shift_var += loop.match_sigma_m**2
        turn_var = drift_yaw + loop.max_rotation_rad**2
        transform, inliers, rival = best_pose_hypothesis(
            local, np.full(len(recent), match_var), candidates, means,
            np.full(len(old), match_var), (0.0, 0.0, 0.0),
            np.diag([shift_var, shift_var, turn_var]), loop.match_chi2, POSE_GATE_CHI2)
        if inliers < loop.min_matches or rival > inliers - loop.min_margin:
            return   # too few, or as good a match elsewhere: no loop is safer than a false one
        costs = np.full((len(recent), len(old)), np.inf)
        for row, landmark in enumerate(recent):
            moved = transform_point(transform, landmark.mean - centre)
            for column in candidates[row]:
                costs[row, column] = float(np.sum((means[column] - moved) ** 2)) \
                    / (2 * match_var)
        pairs = [(r, c) for r, c in assign(costs, loop.match_chi2)
                 if not recent[r].frames & old[c].frames]
        if len(pairs) < loop.min_matches:
            return
        for row, column in pairs:
            kept, gone = old[column], recent[row]
            self._tie(kept, gone)
            # The old landmark carries on as the recent one: gated as seen just now.
            kept.last_keyframe = keyframe
            kept.local_covariance = gone.local_covariance.copy()
        self.stats.loop_closures += 1
        log.info("loop closed: %d recent landmarks matched to old ones (shift %.2f m, %.1f°)",
                 len(pairs), math.hypot(transform[0], transform[1]),
                 math.degrees(transform[2]))
        self.graph.update()
        for landmark in self.live_landmarks():
            landmark.mean = self.graph.landmark(landmark.id)

    def _recognise_place(self) -> None:
        """Register the newest keyframe's cloud to the nearest old keyframes' clouds; add the
        matches that the drift allows and that agree with each other (or with the estimate)
        as Cauchy-robust between-factors."""
        loop = self.config.loop_closure
        keyframe = self.graph.keyframes - 1
        if keyframe not in self._clouds or \
                keyframe - self._last_registration < loop.registration_spacing_keyframes:
            return
        here = self.graph.pose(keyframe)
        nearby = []
        for index in self._clouds:
            if keyframe - index < loop.min_age_keyframes:
                continue
            step = between_pose2(self.graph.pose(index), here)
            # Near, and facing about the same way: the two views must overlap. The closest
            # views first, a turn counting as a walk of VIEW_TURN_M per radian (views from
            # one spot in a scan differ only by their heading).
            distance = math.hypot(step[0], step[1])
            if distance <= loop.cloud_search_radius_m and abs(step[2]) < math.radians(45):
                nearby.append((distance + VIEW_TURN_M * abs(step[2]), index))
        self._place_pending = [m for m in self._place_pending
                               if keyframe - m.new <= loop.consistency_window_keyframes]
        for _, old in sorted(nearby)[:loop.place_candidates]:
            match = self._register(old, keyframe)
            if match is not None:
                self._place_pending.append(match)
        if not nearby:
            return
        tolerance = Tolerance(loop.consistency_xy_m, loop.consistency_yaw_rad)
        accepted = verified(self._place_pending, self.graph.pose, tolerance,
                            loop.min_consistent_matches)
        if not accepted:
            return
        for match in accepted:
            self.graph.add_pose_constraint(match.old, match.new, match.delta,
                                           (loop.sigma_xy_m, loop.sigma_xy_m,
                                            loop.sigma_yaw_rad), loop.cauchy_k)
            log.info("place recognised: keyframe %d ↔ %d (fitness %.2f, RMS %.3f m)",
                     match.old, match.new, match.fitness, match.rmse_m)
        self._place_pending = [m for m in self._place_pending if m not in accepted]
        self._last_registration = keyframe
        self.graph.update()
        self.stats.loop_closures += 1
        self.stats.place_matches += len(accepted)
        for landmark in self.live_landmarks():
            landmark.mean = self.graph.landmark(landmark.id)

    def _register(self, old: int, new: int) -> PlaceMatch | None:
        """One registration, gated by what the odometry's drift since can explain."""
        loop = self.config.loop_closure
        guess = between_pose2(self.graph.pose(old), self.graph.pose(new))
        match = register(self._prepared_cloud(old), self._prepared_cloud(new), guess, loop,
                         seed=new)
        if match is None:
            log.debug("no place match %d → %d", old, new)
            return None
        shift_var, drift_yaw = self._drift(old, new)
        error = between_pose2(guess, match.delta)
        shift_sigma = math.sqrt(shift_var) + loop.sigma_xy_m
        if math.hypot(error[0], error[1]) > 3 * shift_sigma or \
                abs(error[2]) > 3 * math.sqrt(drift_yaw) + loop.sigma_yaw_rad:
            log.info("place match %d → %d rejected: %.2f m, %.1f° off the estimate", old, new,
                     math.hypot(error[0], error[1]), math.degrees(error[2]))
            return None
        return PlaceMatch(old, new, match.delta, match.fitness, match.rmse_m)

    def _prepared_cloud(self, keyframe: int) -> PreparedCloud:
        """The keyframe's cloud with its features, from a small cache (a revisit registers
        the same few keyframes again and again)."""
        if keyframe in self._prepared:
            self._prepared.move_to_end(keyframe)
            return self._prepared[keyframe]
        prepared = prepare(self._clouds[keyframe], self.config.loop_closure.voxel_m)
        self._prepared[keyframe] = prepared
        if len(self._prepared) > PREPARED_CLOUD_CACHE:
            self._prepared.popitem(last=False)
        return prepared

    def _drift(self, since: int, keyframe: int) -> tuple[float, float]:
        """Variance of the position shift (m²) and heading (rad²) the odometry chain may
        have drifted between two keyframes; the heading acts through the path's reach."""
        elapsed = self.keyframe_times[keyframe] - self.keyframe_times[since]
        drift_yaw = self._chain_yaw[keyframe] - self._chain_yaw[since] \
            + (self.config.odometry.yaw_bias_sigma_rad_per_s * elapsed) ** 2
        here = np.array(self.graph.pose(keyframe)[:2])
        lever = max(float(np.hypot(*(np.array(self.graph.pose(i)[:2]) - here)))
                    for i in range(since, keyframe + 1, 5))
        return self._chain_xy[keyframe] - self._chain_xy[since] + lever**2 * drift_yaw, \
            drift_yaw

    def _tie(self, kept: Landmark, gone: Landmark) -> None:
        """``gone`` is ``kept``: a tie in the graph, their tallies joined."""
        self.graph.tie_landmarks(kept.id, gone.id)
        gone.merged_into = kept.id
        kept.classes.update(gone.classes)
        kept.frames |= gone.frames
        kept.true_ids.update(gone.true_ids)
        self.stats.merged += 1
        log.debug("landmarks %d and %d merged", kept.id, gone.id)

    def _drop_orphans(self, candidates: set[int]) -> None:
        """Forget landmarks left with no measurement. iSAM2 cannot delete a variable, and one
        without factors makes the system indeterminate: a loose prior keeps it defined."""
        live = Counter(r.landmark for r in self.graph.measurements
                       if not r.removed and r.landmark in candidates)
        for landmark_id in candidates:
            landmark = self.landmarks[landmark_id]
            tied = landmark.merged_into is not None or any(
                lm.merged_into == landmark_id for lm in self.landmarks.values())
            if live[landmark_id] == 0:
                # Tied or not: two tied landmarks without a measurement are indeterminate too.
                self.graph.pin_landmark(landmark_id, landmark.mean)
            if live[landmark_id] == 0 and not tied:
                del self.landmarks[landmark_id]
                self._merge_dirty.discard(landmark_id)
                self.stats.dropped += 1

    def _merge(self, everything: bool = False) -> None:
        """Tie together two landmarks that are one object (never seen in one frame).

        Only pairs with a landmark that changed since the last check are tested (all pairs
        when ``everything``), with covariances as cached for gating: this runs every
        keyframe and must not grow with the square of the map.
        """
        cfg = self.config.association
        live = [lm for lm in self.landmarks.values() if lm.merged_into is None]
        changed = live if everything else [lm for lm in live if lm.id in self._merge_dirty]
        self._merge_dirty = set()
        if len(live) < 2 or not changed:
            return
        means = np.array([lm.mean for lm in live])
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
                if first.frames & second.frames:
                    continue
                d2 = mahalanobis2(first.mean - second.mean, self._landmark_covariance(first)
                                  + self._landmark_covariance(second))
                if d2 > cfg.merge_chi2:
                    continue
                kept, gone = (first, second) if first.id < second.id else (second, first)
                self._tie(kept, gone)
                tied = True
                if gone is first:
                    break
        if tied:
            self.graph.update()

    # --- results ----------------------------------------------------------------------------
    def finish(self) -> None:
        """Settle the map: flush, let iSAM2 relinearise to convergence, re-check every
        measurement, merge, refresh covariances."""
        self.graph.update()
        self.graph.settle()
        for landmark in self.landmarks.values():
            landmark.mean = self.graph.landmark(landmark.id)
        self._reject([r for r in self.graph.measurements if not r.removed])
        for landmark in self.landmarks.values():
            landmark.mean = self.graph.landmark(landmark.id)
            landmark.covariance = self.graph.landmark_covariance(landmark.id)
        if self.config.loop_closure.enabled:
            self._merge(everything=True)
        for landmark in self.landmarks.values():
            landmark.mean = self.graph.landmark(landmark.id)
            landmark.covariance = self.graph.landmark_covariance(landmark.id)
            landmark.covariance_keyframe = self.graph.keyframes - 1

    def resolve(self, landmark_id: int) -> int:
        """The landmark a (possibly merged) landmark id now stands for."""
        while (merged := self.landmarks[landmark_id].merged_into) is not None:
            landmark_id = merged
        return landmark_id

    def live_landmarks(self) -> list[Landmark]:
        return [lm for lm in self.landmarks.values() if lm.merged_into is None]

    def trajectory(self) -> list[tuple[float, Pose2]]:
        return [(t, self.graph.pose(i)) for i, t in enumerate(self.keyframe_times)]
