"""The landmark backend: association rules, tentative landmarks, wrong-association removal,
merging, outputs, and the acceptance figures on the simulated rooms (with the paper's EKF
beside ours)."""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from seatcane_common.transforms import between_pose2, compose_pose2
from sim.venues import load_venue
from slam.eval.metrics import MappedObject, pairwise_agreement, score_association
from slam.eval.truth import landmark_owner, landmark_sources
from slam.landmarks.association import assign, capped_covariance, compatible, mahalanobis2
from slam.landmarks.config import PlaceRecognitionConfig, RegistrationWorkerMode, SlamConfig
from slam.landmarks.map_output import write_landmarks_json, write_tum
from slam.landmarks.object_slam import ObjectSlam, mapped_area
from slam.landmarks.planar import PlanarFrame, PlanarObservation, PlanarView, planar_view
from slam.landmarks.tentatives import chance_groups
from tests.slam.walks import landmark_walk

SIGMA = 0.05  # m: the simulated observations below


class Sightings:
    """What a pose sees of point objects, in its level frame, with σ = 5 cm; each
    observation tagged with an id whose true object ``truth`` keeps (as a simulated run
    does: the backend never sees it)."""

    def __init__(self) -> None:
        self.truth: dict[int, str | None] = {}

    def __call__(self, world: dict[str, tuple[float, float]], pose: tuple[float, float, float],
                 rng: np.random.Generator, extra: list[PlanarObservation] | None = None
                 ) -> list[PlanarObservation]:
        out = []
        for name, (x, y) in world.items():
            local = between_pose2(pose, (x, y, 0.0))
            xy = np.array(local[:2]) + rng.normal(0.0, SIGMA, 2)
            out.append(PlanarObservation("chair", xy, np.eye(2) * SIGMA**2, "seat",
                                         observation_id=self.tag(name)))
        return out + (extra or [])

    def tag(self, name: str | None) -> int:
        self.truth[len(self.truth)] = name
        return len(self.truth) - 1


def test_assignment_is_joint_and_gated() -> None:
    # Two observations both nearest to landmark 0: the joint assignment gives one to each.
    costs = np.array([[1.0, 4.0], [2.0, 8.0]])
    assert sorted(assign(costs, gate=9.0)) == [(0, 1), (1, 0)]
    # Outside the gate nothing is assigned; incompatible (inf) pairs never are.
    assert assign(np.array([[20.0, np.inf]]), gate=9.0) == []
    assert mahalanobis2(np.array([0.1, 0.0]), np.eye(2) * 0.01) == pytest.approx(1.0)
    assert compatible("couch", "seat", "chair", "seat")
    assert not compatible("couch", "seat", "chair", "seat", seats_interchangeable=False)
    assert not compatible("person", "human", "chair", "seat")


def test_false_detections_expire_and_chairs_are_kept_apart() -> None:
    rng = np.random.default_rng(4)
    seen = Sightings()
    # Two chairs 0.6 m apart (a table's pair) and one false detection seen only once.
    world = {"a": (2.0, 0.3), "b": (2.0, -0.3)}
    slam = ObjectSlam()
    for k in range(40):
        pose = (0.0, 0.0, math.radians(2.0 * k) - 0.4)
        fake = [PlanarObservation("chair", np.array([1.0, 1.0]), np.eye(2) * SIGMA**2, "seat",
                                  observation_id=seen.tag(None))] if k == 3 else []
        slam.step(PlanarFrame(0.1 * k, pose, seen(world, pose, rng, fake)))
    slam.finish()
    live = slam.live_landmarks()
    assert len(live) == 2 and slam.stats.expired == 1
    sources = landmark_sources(slam, seen.truth)
    owners = sorted(sources[lm.id].most_common(1)[0][0] or "" for lm in live)
    assert owners == ["a", "b"]
    for lm in live:
        assert len(sources[lm.id]) == 1   # not one observation of the other chair


# The simulated D455's view: 87° across (848 px wide), detections placed out to 5 m.
D455_VIEW = planar_view(848, 424 / math.tan(math.radians(43.5)), 5.0)
# Tentatives forgotten by their time in view, kept up to 30 s (off by default).
VIEW_AWARE = SlamConfig.model_validate({"association": {"tentative_max_age_s": 30.0}})


def test_the_view_is_the_cameras_half_angle_inside_its_margin_and_range() -> None:
    assert D455_VIEW.half_angle_rad == pytest.approx(math.radians(43.5))
    camera = (1.0, 1.0, math.pi)   # facing −x: the bearings wrap round ±180°
    points = np.array([[-1.0, 1.0], [-1.0, 2.8], [0.8, 1.0], [-4.5, 1.0], [3.0, 1.0]])
    # Ahead; 42° off (inside the half angle, not 5° inside it); 0.2 m off (under the
    # camera); 5.5 m off; behind.
    inside = D455_VIEW.contains(camera, points, math.radians(5.0), 0.6)
    assert inside.tolist() == [True, False, False, False, False]
    assert D455_VIEW.contains(camera, points[1:2], 0.0, 0.6).tolist() == [True]


def _glimpse_then_a_turn(view: PlanarView | None, away_s: float,
                         config: SlamConfig = VIEW_AWARE) -> ObjectSlam:
    """A chair 2 m ahead seen once; the camera turned away from it (behind: out of view) for
    ``away_s`` with nothing detected; then turned back, the chair seen twice more."""
    rng = np.random.default_rng(11)
    seen = Sightings()
    chair = {"a": (2.0, 0.0)}
    slam = ObjectSlam(config)
    facing, away = (0.0, 0.0, 0.0), (0.0, 0.0, math.pi)
    slam.step(PlanarFrame(0.0, facing, seen(chair, facing, rng), view=view))
    steps = round(away_s / 0.1)
    for k in range(1, steps + 1):
        slam.step(PlanarFrame(0.1 * k, away, [], view=view))
    for k in range(steps + 1, steps + 3):
        slam.step(PlanarFrame(0.1 * k, facing, seen(chair, facing, rng), view=view))
    return slam


def test_a_glimpse_out_of_view_waits_for_the_turn_to_come_back() -> None:
    """Seen once at the edge of a turn, the chair is out of view for 10 s, then seen twice:
    with the view known, the three sightings make one landmark (the detector missed nothing
    while it was behind the camera); with the plain timeout (3 s of any time) the first
    expires and the other two are too few."""
    slam = _glimpse_then_a_turn(D455_VIEW, 10.0)
    assert slam.stats.expired == 0
    assert [len(lm.frames) for lm in slam.live_landmarks()] == [3]
    blind = _glimpse_then_a_turn(None, 10.0)
    assert blind.stats.expired == 1 and blind.live_landmarks() == []
    # Out of view for longer than ``tentative_max_age_s`` (30 s), it is forgotten all the
    # same: the odometry has drifted since.
    old = _glimpse_then_a_turn(D455_VIEW, 31.0)
    assert old.stats.expired == 1 and old.live_landmarks() == []
    assert _glimpse_then_a_turn(D455_VIEW, 10.0, SlamConfig()).stats.expired == 1  # default


def _chair_seen_at(xy: tuple[float, float], seen: Sightings) -> list[PlanarObservation]:
    return [PlanarObservation("chair", np.array(xy), np.eye(2) * SIGMA**2, "seat",
                              observation_id=seen.tag("a"))]


def test_a_tentative_kept_out_of_view_joins_only_inside_the_tighter_gate() -> None:
    """A glimpse at 2 m, then a sighting 0.22 m off it: inside the 0.999 gate of the two
    5 cm sightings (0.26 m), outside the 0.95 one (0.17 m). Within the timeout it joins; kept
    10 s out of view, the tentative is stale and the sighting starts its own."""
    facing, away = (0.0, 0.0, 0.0), (0.0, 0.0, math.pi)
    for away_s, tracks in ((1.0, 1), (10.0, 2)):
        seen = Sightings()
        slam = ObjectSlam(VIEW_AWARE)
        slam.step(PlanarFrame(0.0, facing, _chair_seen_at((2.0, 0.0), seen), view=D455_VIEW))
        steps = round(away_s / 0.1)
        for k in range(1, steps + 1):
            slam.step(PlanarFrame(0.1 * k, away, [], view=D455_VIEW))
        slam.step(PlanarFrame(0.1 * (steps + 1), facing, _chair_seen_at((2.0, 0.22), seen),
                              view=D455_VIEW))
        assert len(slam.tentatives.tracks) == tracks, away_s


def test_a_false_detection_in_view_still_expires() -> None:
    """A detection of nothing stays in view while the camera looks on: 3 s of it unseen
    and it is forgotten, as before."""
    seen = Sightings()
    slam = ObjectSlam(VIEW_AWARE)
    ahead = (0.0, 0.0, 0.0)
    fake = PlanarObservation("chair", np.array([2.0, 0.3]), np.eye(2) * SIGMA**2, "seat",
                             observation_id=seen.tag(None))
    slam.step(PlanarFrame(0.0, ahead, [fake], view=D455_VIEW))
    for k in range(1, 29):
        slam.step(PlanarFrame(0.1 * k, ahead, [], view=D455_VIEW))
    assert slam.stats.expired == 0   # 2.8 s
    for k in range(29, 35):
        slam.step(PlanarFrame(0.1 * k, ahead, [], view=D455_VIEW))
    assert slam.stats.expired == 1 and slam.live_landmarks() == []


def _glimpse_after_an_excursion(config: SlamConfig, chairs: dict[str, tuple[float, float]],
                                glimpse_xy: tuple[float, float], glimpse_sd_m: float
                                ) -> tuple[ObjectSlam, Sightings]:
    """The chairs seen from the origin, then 40 keyframes of looking away (no landmark is
    recent any more, so none is a candidate for the frame's gates), then chair ``a`` seen
    once at ``glimpse_xy`` claiming ``glimpse_sd_m``: a tentative of one sighting, which
    expires."""
    rng = np.random.default_rng(8)
    seen = Sightings()
    slam = ObjectSlam(config)
    origin = (0.0, 0.0, 0.0)
    t = 0.0
    for _ in range(10):
        slam.step(PlanarFrame(t, origin, seen(chairs, origin, rng)))
        t += 0.1
    for _ in range(40):   # a keyframe every interval (2 s) with nothing in view
        t += 2.1
        slam.step(PlanarFrame(t, origin, []))
    glimpse = PlanarObservation("chair", np.array(glimpse_xy), np.eye(2) * glimpse_sd_m**2,
                                "seat", observation_id=seen.tag("a"))
    slam.step(PlanarFrame(t + 0.1, origin, [glimpse]))
    for k in range(40):
        slam.step(PlanarFrame(t + 0.2 + 0.1 * k, origin, []))
    slam.finish()
    return slam, seen


def test_a_glimpse_on_a_revisit_joins_the_one_landmark_it_can_be() -> None:
    """Its landmark no candidate when the glimpse came, the glimpse expires; the settled
    map places it (``absorb_expired``), which recall counts. Off, it is lost."""
    chairs = {"a": (2.0, 0.0), "b": (2.0, 1.5)}
    slam, seen = _glimpse_after_an_excursion(SlamConfig(), chairs, (2.04, 0.02), SIGMA)
    assert slam.stats.expired == 1 and slam.stats.absorbed == 1
    assert slam.expired_records == []
    sources = landmark_sources(slam, seen.truth)
    assert sorted(sum(c.values()) for c in sources.values()) == [10, 11]
    assert all(len(c) == 1 for c in sources.values())   # each landmark one chair's alone
    off = SlamConfig.model_validate({"association": {"absorb_expired": False}})
    lost, _ = _glimpse_after_an_excursion(off, chairs, (2.04, 0.02), SIGMA)
    assert lost.stats.absorbed == 0 and len(lost.expired_records) == 1


def test_a_glimpse_two_landmarks_could_be_stays_lost() -> None:
    """Chairs 0.5 m apart and a glimpse between them claiming 0.35 m (capped to the gates'
    0.2 m): both pass its gate, so it joins neither."""
    chairs = {"a": (2.0, 0.25), "b": (2.0, -0.25)}
    slam, _ = _glimpse_after_an_excursion(SlamConfig(), chairs, (2.0, 0.05), 0.35)
    assert len(slam.live_landmarks()) == 2
    assert slam.stats.absorbed == 0 and len(slam.expired_records) == 1


def _glimpsed_now_and_then(config: SlamConfig, false_sightings: int
                           ) -> tuple[ObjectSlam, Sightings]:
    """A chair at (3, 1) glimpsed once every 5 s, three times (each glimpse a tentative of
    one sighting that expires: the timeout is 3 s), among ``false_sightings`` false chairs
    strewn uniformly over a 10 × 10 m room, two a frame from the start."""
    rng = np.random.default_rng(21)
    seen = Sightings()
    slam = ObjectSlam(config)
    origin = (0.0, 0.0, 0.0)
    strewn = iter(rng.uniform(-5.0, 5.0, (false_sightings, 2)))
    frames = max(40, false_sightings // 2 + 1)
    for k in range(frames):
        t = 0.5 * k
        observations = [PlanarObservation("chair", np.array(xy), np.eye(2) * SIGMA**2, "seat",
                                          observation_id=seen.tag(None))
                        for xy in itertools.islice(strewn, 2)]
        if k in (10, 20, 30):
            xy = np.array([3.0, 1.0]) + rng.normal(0.0, SIGMA, 2)
            observations.append(PlanarObservation("chair", xy, np.eye(2) * SIGMA**2, "seat",
                                                  observation_id=seen.tag("g")))
        slam.step(PlanarFrame(t, origin, observations))
    slam.finish()
    return slam, seen


def test_a_chair_glimpsed_now_and_then_is_mapped_when_the_map_is_settled() -> None:
    """Three glimpses 5 s apart never make a tentative of three sightings; when the map is
    settled they are one object between them (``confirm_expired``), and its sightings
    count for recall. Off, all three are lost."""
    slam, seen = _glimpsed_now_and_then(SlamConfig(), false_sightings=20)
    sources = [c for c in landmark_sources(slam, seen.truth).values() if c]
    assert sources == [Counter({"g": 3})]
    assert slam.stats.confirmed_late == 1
    assert np.linalg.norm(slam.live_landmarks()[0].mean - [3.0, 1.0]) < 3 * SIGMA
    off = SlamConfig.model_validate({"association": {"confirm_expired": False}})
    lost, seen_off = _glimpsed_now_and_then(off, false_sightings=20)
    assert lost.live_landmarks() == []
    assert Counter(seen_off.truth[r.observation_id] for r in lost.expired_records)["g"] == 3


def test_sightings_that_often_fall_together_by_chance_make_no_late_landmark() -> None:
    """Among 400 false sightings strewn over the room (2 a frame) three glimpses in one
    place are what chance makes too (``confirm_expired_max_chance``): no landmark of them,
    nor of any chance group of false ones. Sparse, the same three are kept (above)."""
    slam, seen = _glimpsed_now_and_then(SlamConfig(), false_sightings=400)
    assert slam.stats.confirmed_late == 0
    assert all(seen.truth[r.observation_id] is None or seen.truth[r.observation_id] == "g"
               for r in slam.expired_records)
    assert sum(1 for r in slam.expired_records if seen.truth[r.observation_id] == "g") == 3


def test_chance_groups_is_the_poisson_tail_of_strewn_tracks() -> None:
    # 100 tracks on 100 m², a gate of 0.5 m²: μ = 99/100 × 0.5 = 0.495 others in a gate;
    # a group of three needs two of them: 100 × P(N ≥ 2).
    mu = 0.495
    assert chance_groups(100, 100.0, 0.5, 3) == pytest.approx(
        100 * (1 - math.exp(-mu) * (1 + mu)), rel=1e-9)
    assert chance_groups(100, 100.0, 0.5, 4) < chance_groups(100, 100.0, 0.5, 3)
    assert chance_groups(400, 100.0, 0.5, 3) > chance_groups(100, 100.0, 0.5, 3)
    # A map with no area (a line of points) counts the gate itself as the area.
    assert chance_groups(3, 0.0, 0.5, 3) == pytest.approx(3 * (1 - math.exp(-2) * 3))
    assert mapped_area([np.array(p) for p in [(0, 0), (2, 0), (0, 2), (2, 2)]]) == \
        pytest.approx(4.0)
    assert mapped_area([np.array(p) for p in [(0, 0), (1, 1), (2, 2)]]) == 0.0


def _half_hidden_table_pair(config: SlamConfig) -> tuple[ObjectSlam, Counter[int]]:
    """Two chairs of a table 1.1 m apart, 4 m off, each seen alone for a while (the other
    missed) before both are seen together; their observations err by 5 cm but claim 0.35 m,
    as the projection's covariance of a half-hidden chair at that range does. Returns the
    backend and, per landmark, how many true objects its measurements came from."""
    rng = np.random.default_rng(11)
    seen = Sightings()
    chairs = {"a": (4.0, 0.55), "b": (4.0, -0.55)}
    claimed = np.eye(2) * 0.35**2
    slam = ObjectSlam(config)
    for k in range(24):
        pose = (0.0, 0.0, 0.0)
        visible = ["a"] if k < 4 else ["b"] if k < 8 else ["a", "b"]
        observations = []
        for name in visible:
            xy = np.array(chairs[name]) + rng.normal(0.0, SIGMA, 2)
            observations.append(PlanarObservation("chair", xy, claimed, "seat",
                                                  observation_id=seen.tag(name)))
        slam.step(PlanarFrame(0.1 * k, pose, observations))
    slam.finish()
    sources = landmark_sources(slam, seen.truth)
    return slam, Counter({lm.id: len(sources[lm.id]) for lm in slam.live_landmarks()})


def test_an_overstated_covariance_does_not_gate_the_neighbouring_chair_in() -> None:
    """With the projection's 0.35 m taken as it is, the chair seen alone second falls in
    the first one's gate (3.7σ of 0.5 m) and its sightings join that landmark; with the
    gates' cap (``gate_max_sd_m``, 0.2 m) each chair is its own landmark, and pure."""
    capped, objects = _half_hidden_table_pair(SlamConfig())
    assert len(capped.live_landmarks()) == 2
    assert set(objects.values()) == {1}
    uncapped_config = SlamConfig.model_validate({"association": {"gate_max_sd_m": None}})
    _, mixed = _half_hidden_table_pair(uncapped_config)
    assert max(mixed.values()) == 2     # the failure the cap removes


def test_a_capped_covariance_keeps_its_narrow_axes() -> None:
    wide_along_x = np.diag([0.4**2, 0.05**2])
    turned = np.array([[math.cos(0.6), -math.sin(0.6)], [math.sin(0.6), math.cos(0.6)]])
    covariance = turned @ wide_along_x @ turned.T
    capped = capped_covariance(covariance, 0.15)
    values = np.linalg.eigvalsh(capped)
    assert values == pytest.approx([0.05**2, 0.15**2])
    # The wide axis keeps its direction; a covariance under the cap is left as it is.
    assert np.linalg.eigh(capped)[1][:, 1] @ turned[:, 0] == pytest.approx(1.0, abs=1e-9) or \
        np.linalg.eigh(capped)[1][:, 1] @ turned[:, 0] == pytest.approx(-1.0, abs=1e-9)
    small = np.eye(2) * 0.1**2
    assert np.allclose(capped_covariance(small, 0.15), small)
    assert capped_covariance(covariance, None) is covariance


def test_a_wrong_association_is_removed() -> None:
    rng = np.random.default_rng(5)
    seen = Sightings()
    world = {"a": (2.0, 0.0)}
    slam = ObjectSlam()
    for k in range(20):
        pose = (0.0, 0.0, 0.0)
        slam.step(PlanarFrame(0.1 * k, pose, seen(world, pose, rng)))
    landmark = slam.live_landmarks()[0]
    # Force a measurement 1.5 m off into the graph, as a mistaken association would.
    from slam.landmarks.graph import MeasurementRecord

    wrong = MeasurementRecord(0, landmark.id, np.array([2.0, 1.5]), np.eye(2) * SIGMA**2,
                              observation_id=seen.tag("elsewhere"))
    slam.graph.add_measurement(wrong)
    slam.graph.update()
    slam.finish()
    assert wrong.removed and slam.stats.rejected >= 1
    assert np.linalg.norm(slam.live_landmarks()[0].mean - np.array([2.0, 0.0])) < 0.05


def test_two_landmarks_of_one_object_are_merged() -> None:
    rng = np.random.default_rng(6)
    seen = Sightings()
    slam = ObjectSlam()
    # The chair is seen, then lost long enough that the odometry's error would split it;
    # here a second landmark is started by hand to stand for that split.
    world = {"a": (2.0, 0.0)}
    for k in range(10):
        slam.step(PlanarFrame(0.1 * k, (0.0, 0.0, 0.0), seen(world, (0.0, 0.0, 0.0), rng)))
    first = slam.live_landmarks()[0]
    second_track_mean = first.mean + np.array([0.05, 0.0])
    slam.graph.add_landmark(99, second_track_mean)
    from slam.landmarks.graph import MeasurementRecord
    from slam.landmarks.landmark_map import Landmark

    for _ in range(3):
        slam.graph.add_measurement(MeasurementRecord(0, 99, np.array([2.03, 0.01]),
                                                     np.eye(2) * SIGMA**2,
                                                     observation_id=seen.tag("a")))
    slam.landmarks[99] = Landmark(99, "seat", Counter({"chair": 3}), {1000},
                                  second_track_mean, np.eye(2) * 0.01, -10)
    slam.graph.update()
    slam.finish()
    assert slam.stats.merged == 1 and len(slam.live_landmarks()) == 1
    assert slam.resolve(99) == first.id


def test_a_lap_along_evenly_spaced_chairs_ties_no_two_chairs() -> None:
    """The benchmark's hall walked past its start: after some 12 m of drift along a row of
    chairs about 2 m apart, a landmark drifted onto the first chair, or the last ten matched
    as a rigid map onto the first ten, fits as well shifted by a few chairs. Nothing may tie
    two chairs (before: a merge by overlap tied chair 191 to chair 0 at keyframe 987, map
    matching 8 more pairs at 1,014, each 15 chairs apart), and the lap still maps each chair
    once until it comes round (ids: slam.datasets.hall tags each observation with its
    chair).

    The pair refused as rivalled (one of several chairs it could be, the drift's σ 4-10 m)
    is asked again (its joint marginal, 7-10 ms) each time twice as late while nothing is
    tied: only a tie can settle it (before: every 20 keyframes, two of the 100 steps to
    1,000 that set the benchmark's p99)."""
    from slam.datasets.hall import hall_lap, mixed_landmarks
    from slam.landmarks.config import OdometryNoise

    slam = ObjectSlam(SlamConfig(odometry=OdometryNoise(yaw_bias_sigma_rad_per_s=0.0)))
    asked: dict[tuple[int, int], list[tuple[int, int]]] = {}
    joint = slam.graph.separation_covariance

    def recorded(first: int, second: int) -> np.ndarray:
        pair = (min(first, second), max(first, second))
        asked.setdefault(pair, []).append((slam.graph.keyframes, slam.map.ties))
        return joint(first, second)

    slam.graph.separation_covariance = recorded  # type: ignore[method-assign]
    for frame in hall_lap(1100):
        slam.step(frame)
    assert mixed_landmarks(slam) == []
    # 200 chairs, the first ~20 seen twice (the odometry cannot say where the lap closed).
    assert 200 <= len(slam.live_landmarks()) <= 225
    refresh = slam.config.association.marginal_refresh_keyframes
    assert asked, "the lap's return asks no joint marginal: the test no longer tests it"
    for pair, times in asked.items():
        assert (pair, slam.map.refused_merges[pair].rivalled) == (pair, True)
        gaps = [b[0] - a[0] for a, b in itertools.pairwise(times) if a[1] == b[1]]
        assert all(gap >= 2 * refresh for gap in gaps[:1]), (pair, times)
        assert all(b >= 2 * a for a, b in itertools.pairwise(gaps)), (pair, times)
        # Within the 100 keyframes after it (the benchmark's window), once (before: twice).
        assert sum(1 for k, _ in times if k < times[0][0] + 100) == 1, (pair, times)


def test_a_rivalled_refusal_is_due_again_after_its_wait() -> None:
    from slam.landmarks.landmark_map import RefusedMerge

    rivalled = RefusedMerge(keyframe=100, wait=80, ties=3, rivalled=True)
    assert not rivalled.due(179) and rivalled.due(180)
    refused = RefusedMerge(keyframe=100, wait=20, ties=3)
    # Refused by the χ² (not rivalled): the refresh, as every cached marginal.
    assert not refused.due(119) and refused.due(120)
    # Refused as rivalled again and again: 40, 80, 160, 320, 320 while nothing is tied;
    # after a tie, from twice the refresh again.
    waits, record = [], refused
    for _ in range(5):
        wait = record.next_rivalled_wait(3, refresh=20, longest=320)
        waits.append(wait)
        record = RefusedMerge(record.keyframe + wait, wait, 3, rivalled=True)
    assert waits == [40, 80, 160, 320, 320]
    assert record.next_rivalled_wait(4, refresh=20, longest=320) == 40


def test_the_poses_from_pairs_map_the_local_pair_onto_each_world_pair() -> None:
    from slam.landmarks.association import rigid_from_pairs
    from slam.landmarks.planar import transform_point

    rng = np.random.default_rng(3)
    local_a, local_b = np.array([1.0, 0.5]), np.array([-0.5, 2.0])
    truths = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi], (6, 3))
    world_a = np.array([transform_point(tuple(p), local_a) for p in truths])
    world_b = np.array([transform_point(tuple(p), local_b) for p in truths])
    # Exact geometry: equal to rounding.
    np.testing.assert_allclose(rigid_from_pairs(local_a, local_b, world_a, world_b), truths,
                               atol=1e-9)


def _pair_hypotheses_one_by_one(local: np.ndarray, local_var: np.ndarray,
                                candidates: list[np.ndarray], means: np.ndarray,
                                max_hypotheses: int) -> np.ndarray:
    """The pair hypotheses as first written, a pair of observations at a time: the
    reference the vectorised ``_pair_hypotheses`` must reproduce, order and cap included."""
    from slam.landmarks.association import rigid_from_pairs

    found, room = [], max_hypotheses
    for i in range(len(local)):
        for j in range(i + 1, len(local)):
            separation = float(np.hypot(*(local[j] - local[i])))
            ci, cj = candidates[i], candidates[j]
            if room <= 0 or separation < 0.3 or not len(ci) or not len(cj):
                continue
            gaps = np.hypot(*(means[ci][:, None, :] - means[cj][None, :, :]).transpose(2, 0, 1))
            spread = 3.0 * np.sqrt(local_var[i] + local_var[j])
            a, b = np.nonzero(np.abs(gaps - separation) <= spread)
            keep = ci[a] != cj[b]
            a, b = a[keep][:room], b[keep][:room]
            if len(a):
                found.append(rigid_from_pairs(local[i], local[j], means[ci[a]], means[cj[b]]))
                room -= len(a)
    return np.concatenate(found) if found else np.empty((0, 3))


@pytest.mark.parametrize("seed", range(6))
def test_the_vectorised_pair_hypotheses_are_the_pairwise_loops(seed: int) -> None:
    from slam.landmarks.association import _pair_hypotheses

    rng = np.random.default_rng(seed)
    for _ in range(40):
        n, m = int(rng.integers(1, 20)), int(rng.integers(0, 40))
        means = rng.uniform(-8, 8, (m, 2))
        # Observations partly of the landmarks (so that spacings match), partly not.
        local = rng.uniform(-4, 4, (n, 2))
        shown = rng.choice(m, size=min(n, m), replace=False) if m else np.array([], int)
        local[:len(shown)] = means[shown] + rng.normal(0, 0.05, (len(shown), 2))
        candidates = [np.sort(rng.choice(m, size=int(rng.integers(0, m + 1)), replace=False))
                      .astype(np.intp) if m else np.array([], np.intp) for _ in range(n)]
        local_var = np.full(n, float(rng.uniform(0.001, 0.05)))
        cap = int(rng.choice([3, 40, 400]))
        # The same arithmetic in another order: equal to rounding.
        np.testing.assert_allclose(_pair_hypotheses(local, local_var, candidates, means, cap),
                                   _pair_hypotheses_one_by_one(local, local_var, candidates,
                                                               means, cap), atol=1e-9)


def test_outputs_are_written(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    seen = Sightings()
    slam = ObjectSlam()
    world = {"a": (2.0, 0.5), "b": (1.0, -1.0)}
    pose = (0.0, 0.0, 0.0)
    for k in range(30):
        pose = compose_pose2(pose, (0.05, 0.0, 0.01))
        slam.step(PlanarFrame(0.1 * k, pose, seen(world, pose, rng)))
    slam.finish()
    tum = write_tum(slam.trajectory(), tmp_path / "t.tum").read_text().splitlines()
    assert len(tum) == slam.stats.keyframes and len(tum[0].split()) == 8
    data = json.loads(write_landmarks_json(slam, tmp_path / "l.json").read_text())
    assert {lm["class"] for lm in data["landmarks"]} == {"chair"}
    assert all(np.linalg.eigvalsh(np.array(lm["covariance"])).min() > 0
               for lm in data["landmarks"])
    g2o = slam.graph.write_g2o(tmp_path / "g.g2o").read_text()
    assert "VERTEX_SE2" in g2o and "EDGE_SE2" in g2o
    assert len(data["landmarks"]) == len(slam.live_landmarks()) == 2


def test_pairwise_agreement() -> None:
    assert pairwise_agreement([0, 0, 1, 1], [5, 5, 7, 7]) == pytest.approx((1.0, 1.0, 1.0))
    ari, precision, recall = pairwise_agreement([0, 0, 0, 0], [1, 1, 2, 2])
    assert precision == pytest.approx(1 / 3) and recall == 1.0 and ari == pytest.approx(0.0)


def test_score_counts_duplicates_and_misses() -> None:
    truth = {"a": np.zeros(2), "b": np.ones(2), "c": np.full(2, 5.0)}
    mapped = [MappedObject(np.zeros(2), Counter({"a": 5})),
              MappedObject(np.array([0.1, 0.0]), Counter({"a": 2, "b": 1})),
              MappedObject(np.ones(2), Counter({"b": 4, None: 1}))]
    score = score_association(mapped, Counter({"c": 3}), truth, seats=["a"])
    assert score.duplicates == 1 and score.duplicate_seats == 1 and score.missed == 1
    assert score.precision == pytest.approx(11 / 13)
    assert score.recall == pytest.approx((5 + 4) / (7 + 5 + 3))


ROOM_SEEDS = 4


@pytest.mark.parametrize("room", ["room1", "room2", "room3"])
def test_rooms_meet_the_acceptance_with_the_ekf_beside(room: str,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """Four seeds per room with the default detector noise (ten took 4 min of the suite;
    `seatcane study association` runs the wider sweep). Precision and recall are the means
    of the runs; the seat RMSE is taken over the seats of all of them; no run may have a
    duplicate seat landmark."""
    venue = load_venue(room)
    ours: Counter[str] = Counter()
    ekf: Counter[str] = Counter()
    seat_sq: dict[str, list[float]] = {"ours": [], "ekf": []}
    for seed in range(ROOM_SEEDS):
        walk = landmark_walk(venue, seed, {"run": SlamConfig()})
        mine, theirs = walk.score("run"), walk.ekf_score("run")
        assert mine.duplicate_seats == 0, f"seed {seed}"
        for name, score, tally in (("ours", mine, ours), ("ekf", theirs, ekf)):
            tally["precision"] += score.precision
            tally["recall"] += score.recall
            tally["duplicates"] += score.duplicates
            seat_sq[name].append(score.seat_rmse_m ** 2)
    ours_rmse = math.sqrt(float(np.mean(seat_sq["ours"])))
    ekf_rmse = math.sqrt(float(np.mean(seat_sq["ekf"])))
    mean = {name: {key: tally[key] / ROOM_SEEDS for key in ("precision", "recall")}
            for name, tally in (("ours", ours), ("ekf", ekf))}
    with capsys.disabled():
        print(f"\n{room}: ours P {mean['ours']['precision']:.3f} R {mean['ours']['recall']:.3f} "
              f"dup {ours['duplicates']} seat RMSE {ours_rmse:.3f} m | EKF P "
              f"{mean['ekf']['precision']:.3f} R {mean['ekf']['recall']:.3f} dup "
              f"{ekf['duplicates']} seat RMSE {ekf_rmse:.3f} m")
    assert mean["ours"]["precision"] >= 0.99
    assert mean["ours"]["recall"] >= 0.95
    assert ours_rmse <= 0.10


def _rectangle(corners: list[tuple[float, float]], step_m: float
               ) -> list[tuple[float, float, float]]:
    """Poses every ``step_m`` round the corners, each heading along its side."""
    path = []
    for k in range(len(corners)):
        (x0, y0), (x1, y1) = corners[k], corners[(k + 1) % len(corners)]
        steps = int(math.hypot(x1 - x0, y1 - y0) / step_m)
        heading = math.atan2(y1 - y0, x1 - x0)
        path += [(x0 + (x1 - x0) * i / steps, y0 + (y1 - y0) * i / steps, heading)
                 for i in range(steps)]
    return path


def _biased_odometry(odometry: tuple[float, float, float], truth: tuple[float, float, float],
                     pose: tuple[float, float, float], rng: np.random.Generator
                     ) -> tuple[float, float, float]:
    """The odometry after the true step ``truth`` → ``pose``: 1 % long, a heading bias of
    0.5° a metre, a little white noise (the loop does not close by itself)."""
    step = between_pose2(truth, pose)
    distance = math.hypot(step[0], step[1])
    return compose_pose2(odometry, (step[0] * 1.01, step[1] + rng.normal(0, 0.005),
                                    step[2] + math.radians(0.5) * distance
                                    + rng.normal(0, 0.002)))


def _loop_walk(loop_closure: bool, seed: int = 3) -> tuple[float, int, ObjectSlam]:
    """A 12 × 8 m rectangle walked twice at 0.4 m per keyframe past 40 irregularly placed
    chairs, with an odometry heading bias of 0.5° per metre (the loop does not close by
    itself). Returns the keyframe ATE, the duplicate landmarks and the backend."""
    from slam.landmarks.config import LoopClosureConfig, SlamConfig

    rng = np.random.default_rng(seed)
    seen = Sightings()
    corners = [(0.0, 0.0), (12.0, 0.0), (12.0, 8.0), (0.0, 8.0)]
    path = 2 * _rectangle(corners, 0.4)
    side = rng.uniform(-1.5, 1.5, 40)
    along = rng.uniform(0, 40, 40)
    chairs = []
    for s, a in zip(side, along, strict=True):   # beside the rectangle's edges
        edge = int(a // 10) % 4
        (x0, y0), (x1, y1) = corners[edge], corners[(edge + 1) % 4]
        u = (a % 10) / 10
        nx, ny = -(y1 - y0) / math.hypot(x1 - x0, y1 - y0), (x1 - x0) / math.hypot(x1 - x0,
                                                                                     y1 - y0)
        chairs.append((x0 + u * (x1 - x0) + s * nx, y0 + u * (y1 - y0) + s * ny))
    config = SlamConfig(loop_closure=LoopClosureConfig(enabled=loop_closure))
    slam = ObjectSlam(config)
    odometry, truth = path[0], path[0]
    truths = []
    for k, pose in enumerate(path):
        odometry = _biased_odometry(odometry, truth, pose, rng)
        truth = pose
        world = {str(i): c for i, c in enumerate(chairs)
                 if math.hypot(c[0] - pose[0], c[1] - pose[1]) < 3.5}
        slam.step(PlanarFrame(3.0 * k, odometry, seen(world, pose, rng)))
        truths.append(pose)
    slam.finish()
    estimate = slam.trajectory()
    from slam.eval.metrics import ate_rmse

    truth_at = [(t, truths[round(t / 3.0)]) for t, _ in estimate]
    owners = Counter(landmark_owner(slam, seen.truth, lm.id) for lm in slam.live_landmarks())
    return ate_rmse(estimate, truth_at), sum(n - 1 for n in owners.values()), slam


def test_loop_closure_by_map_matching_cuts_the_drift() -> None:
    with_ate, with_duplicates, slam = _loop_walk(loop_closure=True)
    without_ate, without_duplicates, _ = _loop_walk(loop_closure=False)
    print(f"\nloop: ATE {with_ate:.3f} m with loop closure ({slam.stats.loop_closures} "
          f"closures, {with_duplicates} duplicates), {without_ate:.3f} m without "
          f"({without_duplicates} duplicates)")
    assert slam.stats.loop_closures >= 1
    assert with_ate <= 0.3 * without_ate
    assert with_duplicates < without_duplicates


def _group_then_its_twin(config: SlamConfig, revisit: bool) -> tuple[ObjectSlam, Sightings]:
    """A turn in place before a group of five chairs (a café table's, say), 60 m walked
    there and back with the odometry's heading bias of 0.5° a metre, and a turn in place
    again, before the group's twin 2 m along (or, ``revisit``, the group itself). A chair
    behind the start is seen throughout, as a landmark tracked the whole way is."""
    rng = np.random.default_rng(11)
    seen = Sightings()
    layout = [(-0.5, 0.0), (0.5, 0.1), (0.0, 0.55), (0.1, -0.5), (0.9, 0.6)]
    group = {f"a{i}": (x, 3.0 + y) for i, (x, y) in enumerate(layout)}
    twin = {f"b{i}": (x + 2.0, 3.0 + y) for i, (x, y) in enumerate(layout)}
    tracked = {"k": (1.0, -1.5)}
    turn = [(0.0, 0.0, math.radians(60 + 5 * i)) for i in range(13)]
    out = [(0.4 * i, 0.0, 0.0) for i in range(1, 63)]
    back = [(0.4 * i, 0.0, math.pi) for i in range(62, 0, -1)]
    path = [(p, group) for p in turn] + [(p, {}) for p in out + back] \
        + [(p, group if revisit else twin) for p in turn]
    slam = ObjectSlam(config)
    odometry = truth = path[0][0]
    for k, (pose, in_view) in enumerate(path):
        odometry = _biased_odometry(odometry, truth, pose, rng)
        truth = pose
        slam.step(PlanarFrame(0.5 * k, odometry, seen({**in_view, **tracked}, pose, rng)))
    slam.finish()
    return slam, seen


def test_a_twin_group_is_not_matched_onto_the_first_while_a_tracked_chair_holds_the_frame(
        ) -> None:
    """Map matching finds a rigid transform putting the twin's five chairs onto the first
    group's, with no rival; the chair tracked throughout would move 2 m off itself under it,
    so the match is refused. The same walk back to the group itself still closes."""
    from slam.landmarks.config import LoopClosureConfig

    def mixed(slam: ObjectSlam, seen: Sightings) -> int:
        return sum(len([o for o in c if o]) > 1 for c in landmark_sources(slam, seen.truth)
                   .values())

    slam, seen = _group_then_its_twin(SlamConfig(), revisit=False)
    assert slam.stats.loop_closures == 0 and mixed(slam, seen) == 0
    # Without the anchor test the same walk ties the twins (the test's premise).
    unchecked = SlamConfig(loop_closure=LoopClosureConfig(anchor_chi2=1e12))
    slam, seen = _group_then_its_twin(unchecked, revisit=False)
    assert slam.stats.loop_closures == 1 and mixed(slam, seen) == 5
    slam, seen = _group_then_its_twin(SlamConfig(), revisit=True)
    owners = Counter(landmark_owner(slam, seen.truth, lm.id) for lm in slam.live_landmarks())
    assert slam.stats.loop_closures == 1 and mixed(slam, seen) == 0
    assert sorted(owners) == ["a0", "a1", "a2", "a3", "a4", "k"] and set(owners.values()) == {1}


def test_a_generated_floor_loop_with_a_drifting_odometry() -> None:
    """floor:size=3,seed=1 walked round its corridor loop after the scan, with an odometry
    whose heading drifts like RGB-D odometry without an IMU (yaw-rate bias σ 0.3°/s; scale
    σ 0.5 %, the depth being metric), the backend told so. Loop closure (map matching,
    merging, place recognition) against none; the SLAM issue asks for ≤ 0.3 × without.
    Seeds 0, 1 give 0.20 and 0.23 (`python -m experiments.floor_loop`), the same in every
    run since the registration is reproducible (test_place_recognition). (A scale error is
    another matter: a rectangle walked with the wrong scale closes on itself, so no loop
    closure can see it — with scale σ 2 % seeds 1 and 3 gain only 15 %; the issue's closing
    note has the figures.)"""
    from experiments.studies.config import RgbdOdometryProfile
    from sim.config import SimConfig
    from slam.landmarks.config import LoopClosureConfig

    profile = RgbdOdometryProfile()
    # One walk, the backends on its frames (rendered once): loop closure on, off, and on
    # with the registrations on the caller's thread instead of the worker process.
    configs = {enabled: SlamConfig(odometry=profile.backend(),
                                   loop_closure=LoopClosureConfig(enabled=enabled))
               for enabled in (True, False)}
    inline = configs[True].model_copy(update={"place_recognition": PlaceRecognitionConfig(
        worker=RegistrationWorkerMode.INLINE)})
    walk = landmark_walk(load_venue("floor:size=3,seed=1"), 0, {**configs, "inline": inline},
                         sim=SimConfig(odometry=profile.simulated()))
    with_lc, without_lc = walk.ate(True), walk.ate(False)
    odometry_ate = walk.odometry_ate(True)
    stats = walk.slams[True].stats
    score = walk.score(True)
    print(f"\nfloor loop: ATE {with_lc:.3f} m with loop closure ({stats.loop_closures} "
          f"closures, {stats.place_matches} by registration), {without_lc:.3f} m without, "
          f"odometry {odometry_ate:.3f} m")
    assert with_lc <= 0.3 * without_lc
    assert with_lc <= 0.3 * odometry_ate
    assert score.duplicates == 0 and score.precision >= 0.99
    # The worker answers as the inline registrations do, at the same keyframes (a fixed
    # latency): the same matches, the same trajectory (to 1 µm: ICP sums in parallel, so
    # the last bits of a match vary, and iSAM2 carries them).
    inline_stats = walk.slams["inline"].stats
    assert stats.place_matches > 0
    assert (inline_stats.place_matches, inline_stats.place_registrations) == \
        (stats.place_matches, stats.place_registrations)
    ours, theirs = walk.slams[True].trajectory(), walk.slams["inline"].trajectory()
    assert np.allclose([p for _, p in ours], [p for _, p in theirs], rtol=0, atol=1e-6)


def test_a_gyro_in_the_graph_holds_the_heading_that_rgbd_odometry_loses() -> None:
    """A rectangle walked with an RGB-D odometry whose heading drifts 1° per metre (and says
    so), nothing mapped to correct it; a gyro's heading increments (σ 0.1° per frame, bias
    0.01°/s) enter the graph as heading factors. The keyframe ATE must fall at least by half
    (the gyro is ~10× better than the odometry's heading here)."""
    from slam.eval.metrics import ate_rmse
    from slam.landmarks.config import OdometryNoise, SlamConfig

    rng = np.random.default_rng(4)
    truth_path = _rectangle([(0.0, 0.0), (8.0, 0.0), (8.0, 5.0), (0.0, 5.0)], 0.1)
    noise = OdometryNoise(translation_sigma_per_m=0.03, yaw_sigma_per_rad=0.05,
                          yaw_sigma_rad_per_s=math.radians(1.5))
    results = {}
    for with_gyro in (False, True):
        slam = ObjectSlam(SlamConfig(odometry=noise))
        draw = np.random.default_rng(rng.integers(1 << 32))
        odometry = truth = truth_path[0]
        truths = {}
        for k, pose in enumerate(truth_path):
            step = between_pose2(truth, pose)
            distance = math.hypot(step[0], step[1])
            odometry = compose_pose2(odometry, (step[0], step[1] + draw.normal(0, 0.002),
                                                step[2] + math.radians(1.0) * distance
                                                + draw.normal(0, 0.002)))
            gyro = step[2] + draw.normal(0, math.radians(0.1)) + math.radians(0.01) * 0.1
            truth = pose
            t = 0.1 * k
            truths[t] = pose
            slam.step(PlanarFrame(t, odometry, [], gyro_yaw=gyro if with_gyro else None,
                                  gyro_yaw_sigma_rad=math.radians(0.1)))
        slam.finish()
        estimate = slam.trajectory()
        results[with_gyro] = ate_rmse(estimate, [(t, truths[t]) for t, _ in estimate])
    print(f"\ngyro: ATE {results[True]:.3f} m with the gyro, {results[False]:.3f} m without")
    assert results[True] <= 0.5 * results[False]


def test_a_person_beside_a_chair_stays_a_person() -> None:
    """A person seated 0.25 m from a chair (closer than two chairs of a table): two
    landmarks, one a person and one a chair, never merged — not while tracking, not when the
    map is settled."""
    rng = np.random.default_rng(8)
    seen = Sightings()
    chair, person = np.array([2.0, 0.0]), np.array([2.0, 0.25])
    slam = ObjectSlam()
    for k in range(40):
        pose = (0.0, 0.0, math.radians(1.5 * k) - 0.3)
        observations = seen({"chair": (float(chair[0]), float(chair[1]))}, pose, rng)
        local = np.array(between_pose2(pose, (float(person[0]), float(person[1]), 0.0))[:2])
        observations.append(PlanarObservation(
            "person", local + rng.normal(0.0, SIGMA, 2), np.eye(2) * SIGMA**2, "human",
            observation_id=seen.tag("person")))
        slam.step(PlanarFrame(0.1 * k, pose, observations))
    slam.finish()
    live = slam.live_landmarks()
    assert sorted(lm.cls for lm in live) == ["chair", "person"]
    sources = landmark_sources(slam, seen.truth)
    for lm in live:
        assert set(sources[lm.id]) == {lm.cls}   # no observation of the other one in it



def test_a_table_seen_twice_far_apart_in_time_is_one_table() -> None:
    """A classroom's desk, its front hidden, is seen with its centre 0.22 m too far and,
    after a long turn, 0.22 m too near: two landmarks 0.43 m apart, each too sure of
    itself for the χ². Two tables cannot stand that close (``overlap_merge_by_class_m``,
    0.5 m): they are merged, the turn's drift being small. (The bound that screens pairs
    seen far apart in time took the chairs' overlap distance, 0.3 m, and refused them.)"""
    rng = np.random.default_rng(7)
    seen = Sightings()
    slam = ObjectSlam()
    desk = np.array([3.0, 0.0])
    sigma_claimed = 0.1   # m: a half-hidden table's stated uncertainty, its bias unknown

    def table_seen(pose: tuple[float, float, float], bias: float) -> list[PlanarObservation]:
        local = between_pose2(pose, (desk[0] + bias, desk[1], 0.0))
        xy = np.array(local[:2]) + rng.normal(0.0, 0.02, 2)
        return [PlanarObservation("dining table", xy, np.eye(2) * sigma_claimed**2,
                                  "success", observation_id=seen.tag("desk"))]

    t, heading = 0.0, 0.0
    for _ in range(12):                        # seen from the start
        slam.step(PlanarFrame(t, (0.0, 0.0, heading), table_seen((0.0, 0.0, heading), 0.22)))
        t, heading = t + 0.5, heading + 0.02
    for _ in range(70):                        # turned away: past recent_keyframes
        slam.step(PlanarFrame(t, (0.0, 0.0, heading), []))
        t, heading = t + 0.5, heading + 0.15
    heading = heading - 2.0 * math.pi * round(heading / (2.0 * math.pi))
    for _ in range(12):                        # and back
        slam.step(PlanarFrame(t, (0.0, 0.0, heading), table_seen((0.0, 0.0, heading), -0.22)))
        t, heading = t + 0.5, heading - 0.02
    slam.finish()
    tables = [lm for lm in slam.live_landmarks() if lm.cls == "dining table"]
    assert len(tables) == 1, [lm.mean for lm in tables]


def _walk_on_while_a_person_leans(config: SlamConfig) -> float:
    """Standing, then walking 1.2 m toward a chair and a person seated beside it; the
    odometry exact, the chair seen where it is. The person is seen where they sit at first,
    then, leaning over (or what is seen of them another part), a centimetre further to the
    side each frame of the walk. The walk's worst sideways error, m."""
    rng = np.random.default_rng(11)
    seen = Sightings()
    chair, person = (3.0, 0.4), (3.0, -0.4)
    slam = ObjectSlam(config)
    poses = [(0.0, 0.0, math.radians(0.5 * k)) for k in range(30)]
    poses += [(0.04 * k, 0.0, 0.0) for k in range(1, 31)]
    worst = 0.0
    for k, pose in enumerate(poses):
        observations = seen({"chair": chair}, pose, rng)
        where = (person[0], person[1] - 0.01 * max(0, k - 29))
        local = np.array(between_pose2(pose, (*where, 0.0))[:2])
        observations.append(PlanarObservation(
            "person", local + rng.normal(0.0, SIGMA, 2), np.eye(2) * SIGMA**2, "human",
            observation_id=seen.tag("person")))
        slam.step(PlanarFrame(0.2 * k, pose, observations))
    slam.finish()
    for t, estimate in slam.trajectory():
        worst = max(worst, abs(estimate[1] - poses[round(t / 0.2)][1]))
    return worst


def test_a_person_seen_elsewhere_need_not_steer_the_trajectory() -> None:
    """People (and bags) loosened in the graph are mapped but do not steer the trajectory
    as the furniture does (``association.movable_sigma_m``; off by default)."""
    loosened = _walk_on_while_a_person_leans(SlamConfig.model_validate(
        {"association": {"movable_sigma_m": {"human": 0.3, "occupied": 0.15}}}))
    steered = _walk_on_while_a_person_leans(SlamConfig())
    # The premise: trusted as the chair is, the person leaning 0.3 m pulls the walk 1.4-1.8
    # cm sideways (seeds 1, 2, 3, 11).
    assert steered > 0.01
    # Loosened, the chair holds it: 0.1-0.5 cm over those seeds (the chair's own noise).
    assert loosened < 0.4 * steered
