"""Projection against the simulator's ground truth over many frames: position error and
covariance consistency (NEES)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from experiments.chair_placement import chair_errors, scan_observations
from semantics.config import CentreAcross, ProjectionConfig
from semantics.projection import Observation, ProjectionStats
from sim.venues import Venue, load_venue
from sim.venues.generate import VenueData
from sim.venues.loader import venue_from_dict


def _scan_observations(venue: Venue, seed: int, config: ProjectionConfig | None = None,
                       with_floor: bool = False, stats: ProjectionStats | None = None
                       ) -> Iterator[tuple[Observation, np.ndarray]]:
    """Every observation of a true object over a full scan, a frame each 0.5 s."""
    return scan_observations(venue, seed, config, with_floor=with_floor, stats=stats,
                             frame_step_s=0.5)


def test_position_error_and_nees_on_the_simulated_rooms() -> None:
    errors, nees = [], []
    stats = ProjectionStats()
    for name in ("room1", "room2", "room3"):
        venue = load_venue(name)
        for seed in range(4):
            for obs, pose in _scan_observations(venue, seed, stats=stats):
                obj = venue.object(str(obs.true_object_id))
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


def _table_errors(venue_data: VenueData, seeds: range, config: ProjectionConfig
                  ) -> list[float]:
    """Floor-plane errors of the tables' observations over full scans from the start."""
    venue = venue_from_dict(venue_data)
    errors = []
    for seed in seeds:
        for obs, pose in _scan_observations(venue, seed, config, with_floor=True):
            if obs.cls == "dining table":
                obj = venue.object(str(obs.true_object_id))
                world = pose[:3, :3] @ obs.position + pose[:3, 3]
                errors.append(float(np.hypot(world[0] - obj.x, world[1] - obj.y)))
    return errors


def test_a_table_is_placed_by_its_top_not_by_the_legs_in_view() -> None:
    """Desks seen from the back of a classroom, past the chairs in front of them, and café
    tables ringed by chairs: most of a table's pixels are the legs and the top's edge that
    face the camera, wherever the chairs leave them in view; the top spans the table."""
    from sim.venues.families import classroom
    from sim.venues.generate import cafe

    on, off = ProjectionConfig(), ProjectionConfig(table_top=False)
    # Measured (two scans each): the classroom's desks 0.21 m median (0.48 m without the
    # top), the two cafés' tables 0.12 m (0.15 m); the limits leave a few centimetres for
    # the detector's noise.
    for venues, limit, share in (([classroom(size=2, seed=0)], 0.25, 0.6),
                                 ([cafe(size=4, seed=0), cafe(size=4, seed=1)], 0.14, 0.9)):
        with_top = [e for v in venues for e in _table_errors(v, range(2), on)]
        without = [e for v in venues for e in _table_errors(v, range(2), off)]
        assert len(with_top) >= 20
        assert float(np.median(with_top)) <= limit
        assert float(np.median(with_top)) <= share * float(np.median(without))


def _chair_ring() -> dict[str, object]:
    """Eight chairs round the start, 2.5–3.5 m out, each turned a different way: the
    camera sees backs, fronts, sides and corners, none hidden."""
    objects = []
    for index in range(8):
        bearing = index * math.pi / 4
        reach = 2.5 + 0.5 * (index % 3)
        objects.append({"id": f"c{index}", "class": "chair",
                        "pose": [5.0 + reach * math.cos(bearing),
                                 5.0 + reach * math.sin(bearing),
                                 round(bearing + index * 3 * math.pi / 8, 3)]})
    return {"name": "chair_ring", "walls": [[0, 0], [10, 0], [10, 10], [0, 10]],
            "objects": objects, "start": {"pose": [5.0, 5.0, 0.0], "yaw_jitter": 0.3}}


def _chair_errors(config: ProjectionConfig, seeds: range) -> list[float]:
    venue = venue_from_dict(_chair_ring())
    errors = []
    for seed in seeds:
        for obs, pose in _scan_observations(venue, seed, config, with_floor=True):
            obj = venue.object(str(obs.true_object_id))
            world = pose[:3, :3] @ obs.position + pose[:3, 3]
            errors.append(float(np.hypot(world[0] - obj.x, world[1] - obj.y)))
    return errors


def test_a_chair_is_placed_by_its_back_rest_from_any_side() -> None:
    """Seen from the front, a chair's back rest is the far end of it and holds most of its
    pixels; seen from behind, the near end. The trimmed extents and the pixels' mean lean to
    it; the back rest's own middle and the side the seat lies on do not."""
    old = ProjectionConfig(centre_across=CentreAcross.MEAN, back_to_centre_m={},
                           whole_half_width_m={})
    new = _chair_errors(ProjectionConfig(), range(2))
    before = _chair_errors(old, range(2))
    assert len(new) >= 40
    # Measured (71 views): median 0.033 m (0.089 m the old way), 90th percentile 0.079 m
    # (0.116 m); the limits leave a centimetre or two for the detector's noise.
    assert float(np.median(new)) <= 0.045
    assert float(np.percentile(new, 90)) <= 0.10
    assert float(np.median(new)) <= 0.6 * float(np.median(before))


def test_a_back_rest_is_measured_from_its_middle_not_the_face_in_view() -> None:
    """From the front the camera sees the back rest's front face, from behind its rear face:
    either is half the back rest's thickness nearer than its middle, from which the seat's
    centre lies ``back_to_centre_m``."""
    for view in (0.0, 180.0):
        face = chair_errors(3.0, view, range(3), ProjectionConfig(back_rest_thickness_m=0.0))
        middle = chair_errors(3.0, view, range(3), ProjectionConfig())
        assert len(middle) >= 20
        # Measured (3 m, 3 seeds, 28-29 views each): from the face -0.024 / -0.027 m, from
        # the middle 0.001 / -0.004 m (from behind, a view or two shows no back rest and
        # falls back to the near surface, a few cm near): ±0.012 m is that and the views'
        # noise (σ 0.002-0.013 m a view).
        along_face, along_middle = float(np.mean(face[:, 0])), float(np.mean(middle[:, 0]))
        assert abs(along_middle) <= 0.012, view
        assert along_face < along_middle - 0.015, view


def test_a_chair_half_hidden_behind_a_screen_is_centred_from_its_seen_end() -> None:
    """A screen 1.5 m out hides one half of a chair 3 m out (its left, then its right):
    what is seen of the chair ends at the screen's edge on that side and at the wall far
    behind on the other, so the centre is put a chair's half width in from the far end's
    side, not in the middle of the half that shows."""
    for side in (1.0, -1.0):
        venue = venue_from_dict({
            "name": "half_hidden", "walls": [[0, 0], [10, 0], [10, 10], [0, 10]],
            "objects": [{"id": "c", "class": "chair", "pose": [8.0, 5.0, math.pi]},
                        {"id": "screen", "class": "wall", "pose": [6.5, 5.0 + 0.2 * side,
                                                                   math.pi / 2],
                         "size": [0.4, 0.05, 1.5]}],
            "start": {"pose": [5.0, 5.0, 0.0], "yaw_jitter": 0.3}})
        misses = {}
        for name, config in (("centred", ProjectionConfig()),
                             ("as seen", ProjectionConfig(whole_half_width_m={}))):
            across = [float((pose[:3, :3] @ obs.position + pose[:3, 3])[1] - 5.0)
                      for seed in range(2)
                      for obs, pose in _scan_observations(venue, seed, config,
                                                          with_floor=True)
                      if obs.true_object_id == "c"]
            assert len(across) >= 5
            misses[name] = abs(float(np.median(across)))
        # Measured: 0.003 m against 0.056 m (the left hidden), 0.056 against 0.109 m (the
        # right; a few of its views see the screen's edge touch the chair's).
        assert misses["centred"] <= 0.07
        assert misses["centred"] <= 0.6 * misses["as seen"]


def test_a_table_hidden_at_one_end_is_placed_from_the_end_seen() -> None:
    """From the back of a classroom the backs of the chairs at a desk hide one end of its
    top, and the top's extent ends at their edge, not the desk's: the desk is placed from
    the end that is seen, a typical table's half width in. A café's tables, round which the
    chairs stand, are placed better by it too: one of their chairs often hides a side."""
    from sim.venues.families import classroom
    from sim.venues.generate import cafe

    on, off = ProjectionConfig(), ProjectionConfig(hidden_end_half_width_m={})
    # Measured (two scans each, ~45 views): the classrooms' desks 0.200 m mean error (0.266 m
    # without), the cafés' tables 0.070 m (0.125 m); the bounds leave a tenth for the
    # detector's noise.
    for venues, better in (([classroom(size=2, seed=0), classroom(size=2, seed=1)], 0.85),
                           ([cafe(size=4, seed=0), cafe(size=4, seed=1)], 0.65)):
        placed = [e for v in venues for e in _table_errors(v, range(2), on)]
        before = [e for v in venues for e in _table_errors(v, range(2), off)]
        assert len(placed) >= 20
        assert float(np.mean(placed)) <= better * float(np.mean(before))
