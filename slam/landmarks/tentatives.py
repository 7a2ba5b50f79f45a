"""Tentative landmarks: objects seen too few times to be trusted yet.

What the frame's association to the mapped landmarks leaves over is matched to the
tentative tracks (one assignment per frame) or starts a track. A track seen in
``confirm_hits`` frames becomes a landmark with its buffered measurements; one not seen for
``tentative_timeout_s`` while in the camera's view (or, where the view is not known, at all)
is forgotten (a false detection does not come back) and kept aside:
when the map is settled the core places it in the one landmark it can only be
(``AssociationConfig.absorb_expired``), else evaluation counts its measurements lost.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.stats import poisson

from slam.landmarks.association import assign, compatible, information_fuse, mahalanobis2
from slam.landmarks.config import AssociationConfig
from slam.landmarks.graph import MeasurementRecord
from slam.landmarks.landmark_map import SlamStats
from slam.landmarks.planar import PlanarObservation, PlanarView, Pose2

Anchored = list[tuple[NDArray[np.float64], NDArray[np.float64]]]


@dataclass
class Tentative:
    """An object seen too few times to be trusted yet."""

    id: int
    role: str
    mean: NDArray[np.float64]
    # The gates' (fused from capped observation covariances,
    # ``AssociationConfig.gate_max_sd_m``), and from the projection's own: what the landmark
    # starts with when confirmed.
    covariance: NDArray[np.float64]
    full_covariance: NDArray[np.float64]
    last_t: float
    classes: Counter[str] = field(default_factory=Counter)
    frames: set[int] = field(default_factory=set)
    buffered: list[MeasurementRecord] = field(default_factory=list)
    last_keyframe: int = 0
    # Time in the camera's view since last seen (s): the detector's misses, not the turn's.
    unseen_in_view_s: float = 0.0

    def merge(self, other: Tentative) -> None:
        """Take ``other``'s sightings in: two tracks of one object, fused."""
        self.full_covariance = information_fuse(self.mean, self.full_covariance,
                                                other.mean, other.full_covariance)[1]
        self.mean, self.covariance = information_fuse(self.mean, self.covariance,
                                                      other.mean, other.covariance)
        self.classes.update(other.classes)
        self.frames |= other.frames
        self.buffered = sorted(self.buffered + other.buffered,
                               key=lambda record: record.keyframe)
        self.last_keyframe = max(self.last_keyframe, other.last_keyframe)
        self.last_t = max(self.last_t, other.last_t)


class TentativeTracks:
    def __init__(self, config: AssociationConfig, stats: SlamStats) -> None:
        self.config = config
        self.stats = stats
        self.tracks: dict[int, Tentative] = {}
        # Expired tracks: the core's final pass may still place them in landmarks.
        self.lost: list[Tentative] = []
        self._next = 0
        self._last_t: float | None = None

    def associate(self, frame_index: int, t: float, keyframe: int,
                  observations: list[PlanarObservation], anchored: Anchored, world: Anchored,
                  free: list[int], uncapped: Anchored) -> list[Tentative]:
        """Match the observations ``free`` (indices) to the tracks, or start tracks with them;
        return the tracks now seen often enough, in the order they got there (no longer
        tracks: the caller makes them landmarks). ``world``: the observations in the world
        frame with the gates' covariances; ``uncapped``: with their own."""
        cfg = self.config
        tracks = list(self.tracks.values())
        costs = np.full((len(free), len(tracks)), np.inf)
        for i, row in enumerate(free):
            obs = observations[row]
            w_xy, w_cov = world[row]
            for j, track in enumerate(tracks):
                if frame_index in track.frames or not compatible(
                        obs.cls, obs.role, track.classes.most_common(1)[0][0], track.role,
                        cfg.seat_classes_interchangeable):
                    continue
                if np.hypot(*(track.mean - w_xy)) > cfg.candidate_radius_m:
                    continue
                cost = mahalanobis2(track.mean - w_xy, track.covariance + w_cov)
                # Stale: kept past the timeout, which only the view-aware expiry does (the
                # plain one forgets it first, bar a frame's rounding).
                stale = cfg.tentative_max_age_s is not None and \
                    t - track.last_t > cfg.tentative_timeout_s
                if not stale or cost <= cfg.tentative_stale_gate_chi2:
                    costs[i, j] = cost
        matched = dict(assign(costs, cfg.gate_chi2))
        confirmed = []
        for i, row in enumerate(free):
            obs = observations[row]
            xy, cov = anchored[row]
            w_xy, w_cov = world[row]
            record = MeasurementRecord(keyframe, -1, xy, cov, observation_id=obs.observation_id,
                                       extra_sigma_m=cfg.extra_sigma_m(obs.role))
            own_cov = uncapped[row][1]
            if i in matched:
                track = tracks[matched[i]]
                track.full_covariance = information_fuse(
                    track.mean, track.full_covariance, w_xy, own_cov)[1]
                track.mean, track.covariance = information_fuse(track.mean, track.covariance,
                                                                w_xy, w_cov)
                self.stats.tentative_hits += 1
            else:
                track = Tentative(self._next, obs.role, w_xy, w_cov, own_cov, t)
                self._next += 1
                self.tracks[track.id] = track
            track.classes[obs.cls] += 1
            track.frames.add(frame_index)
            track.last_t = t
            track.last_keyframe = keyframe
            track.buffered.append(record)
            if len(track.frames) >= cfg.confirm_hits:
                del self.tracks[track.id]
                confirmed.append(track)
        return confirmed

    def expire(self, t: float, camera: Pose2 | None = None, view: PlanarView | None = None
               ) -> None:
        """Forget the tracks not seen for ``tentative_timeout_s`` — of time in ``view`` from
        ``camera`` (the frame's floor pose, the tracks' frame) where both are given and
        ``tentative_max_age_s`` is set, and never older than that; else of any time. They
        are kept aside in ``lost`` (evaluation counts their measurements lost, unless the
        core's final pass places them)."""
        cfg = self.config
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        tracks = list(self.tracks.values())
        if not tracks:
            return
        if camera is None or view is None or cfg.tentative_max_age_s is None:
            gone = [t - track.last_t > cfg.tentative_timeout_s for track in tracks]
        else:
            inside = view.contains(camera, np.array([track.mean for track in tracks]),
                                   math.radians(cfg.tentative_view_margin_deg),
                                   cfg.tentative_view_min_range_m)
            gone = []
            for track, in_view in zip(tracks, inside, strict=True):
                if track.last_t >= t:
                    track.unseen_in_view_s = 0.0   # seen in this frame
                elif in_view:
                    track.unseen_in_view_s += dt
                gone.append(track.unseen_in_view_s > cfg.tentative_timeout_s
                            or t - track.last_t > cfg.tentative_max_age_s)
        for track, expired in zip(tracks, gone, strict=True):
            if not expired:
                continue
            self.lost.append(track)
            self.stats.expired += 1
            self.stats.expired_observations += len(track.buffered)
            del self.tracks[track.id]

    @property
    def expired_records(self) -> list[MeasurementRecord]:
        return [record for track in self.lost for record in track.buffered]


def chance_groups(tracks: int, area_m2: float, gate_area_m2: float, members: int) -> float:
    """How many groups of ``members`` tracks would form by chance (the expected number),
    were ``tracks`` unrelated sightings strewn uniformly over ``area_m2`` and a group every
    ``members − 1`` of them inside one track's gate of ``gate_area_m2``: the number of
    tracks times the Poisson tail of the others in a gate."""
    if members <= 1 or tracks <= 1:
        return float(tracks)
    density = (tracks - 1) / max(area_m2, gate_area_m2)
    return float(tracks * poisson.sf(members - 2, density * gate_area_m2))
