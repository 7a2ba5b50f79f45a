"""Walking further to look: no good seat in view, the session leads the user to a frontier,
looks around there, and chooses among everything mapped; off, the paper's behaviour."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import pytest

from seatcane.config import SeatcaneConfig, load_config
from seatcane.runners.sim_session import SessionRun, run_simulated_session
from seatcane.session import SessionState
from seatcane.session.messages import Message
from seatcane.speech import TextSpeaker
from sim.venues import Venue, parse_venue
from slam.eval.truth import landmark_owner

# A hall 12 m long: by the door, two chairs each with a stranger standing 0.6 m from it;
# at the far end, 9 m from the door and past the camera's range, a free chair against the
# wall. A sighted person looks down the hall and takes the far chair.
HALL = """
name: hall
walls: [[0, 0], [12, 0], [12, 4], [0, 4]]
objects:
  - {id: near_n, class: chair, pose: [2.6, 3.6, -1.5708]}
  - {id: p_n, class: person, posture: standing, pose: [3.2, 3.5, 3.1]}
  - {id: near_s, class: chair, pose: [2.6, 0.4, 1.5708]}
  - {id: p_s, class: person, posture: standing, pose: [3.2, 0.5, 3.1]}
  - {id: far, class: chair, pose: [10.6, 3.6, -1.5708]}
start: {pose: [1.0, 2.0, 0.0], yaw_jitter: 3.1416, size: [0.4, 0.4]}
expected: {preferred: far}
"""


def _hall() -> Venue:
    return parse_venue(HALL)


def _config(explore: bool, seed: int = 0) -> SeatcaneConfig:
    config = load_config(overrides={"seed": seed,
                                    "sim": {"camera": {"width": 424, "height": 240}}})
    return config.updated(session={**config.session.model_dump(), "speech": False},
                          navigation={**config.navigation.model_dump(),
                                      "explore": {**config.navigation.explore.model_dump(),
                                                  "enabled": explore}})


def _goal_object(run: SessionRun) -> str | None:
    goal = run.session.goal
    return None if goal is None else landmark_owner(run.session.slam, run.source.truth,
                                                    goal.landmark_id)


def _states(run: SessionRun) -> list[str]:
    return [entry["state"] for entry in run.report["states"]]


@pytest.mark.parametrize("seed", [0, 1])
def test_no_good_seat_in_view_sends_the_user_further_to_look(seed: int,
                                                             tmp_path: Path) -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config(explore=True, seed=seed), venue=_hall(),
                                speaker=speaker, out_dir=tmp_path)
    report = run.report
    states = _states(run)
    # Scan, walk to the frontier (led), look around (led), then the usual walk to the seat.
    assert states[:2] == ["scanning", "start sequence"]
    assert "walking further to look" in states and "looking around" in states
    assert states.index("looking around") < states.index("guiding")
    assert states[-1] == SessionState.ARRIVED.value
    assert speaker.said[0] == Message.LOOKING_FURTHER
    assert Message.LOOK_AROUND in speaker.said
    trips = report["explorations"]
    assert 1 <= len(trips) <= run.config.navigation.explore.max_trips
    first = trips[0]
    assert first["looked_at_t"] is not None and first["walked_m"] > 1.0
    # The frontier lies down the hall, past what the scan by the door mapped.
    assert math.hypot(*first["goal"]) > 2.0
    assert _goal_object(run) == "far" and report["reached"]
    assert report["socially_preferred"]
    # Each trip's metres are rounded to the centimetre, and so is their sum.
    assert report["explored_m"] == pytest.approx(sum(t["walked_m"] for t in trips), abs=0.02)
    # The body's way, there and turning: no more than a few times the planned walk.
    assert first["walked_m"] < 3 * first["distance_m"] + 2.0
    # The map shows the walk further: the legend's pink diamond drawn where the user
    # looked round (the marker's top point, 9 px above its centre).
    picture = cv2.imread(str(tmp_path / "map.png"))
    from seatcane.report import LEGEND, SCALE, TITLE_PX

    colour = next(c for label, c, _ in LEGEND if label == "looked round here")
    grid = run.session.grid()
    x, y = first["looked_from"]
    col = round((x - grid.origin[0]) / grid.resolution * SCALE)
    row = TITLE_PX + round((grid.shape[0] - (y - grid.origin[1]) / grid.resolution) * SCALE)
    near = picture[row - 10:row + 11, col - 10:col + 11].reshape(-1, 3)
    assert any(tuple(int(c) for c in pixel) == colour for pixel in near)
    # The whole trial within the paper's 2.5 min cut-off.
    assert report["scan_time_s"] + report["navigation_time_s"] < 150.0


def test_a_good_seat_in_view_with_much_of_the_venue_unseen_still_looks_further() -> None:
    """The hall with a third chair by the door, free and anchored in the corner: a seat good
    on its own terms is in view, but the far half of the hall is unseen. The session looks
    there first, then chooses among everything mapped what the ground truth's scorer
    chooses from the start."""
    from seatcane.runners.social_venue import score_venue

    venue = parse_venue(HALL.replace(
        "  - {id: far,", "  - {id: door, class: chair, pose: [0.4, 0.4, 0.785]}\n  - {id: far,"))
    speaker = TextSpeaker()
    run = run_simulated_session(_config(explore=True), venue=venue, speaker=speaker)
    assert speaker.said[0] == Message.LOOKING_FURTHER_UNSEEN
    assert run.report["explorations"]
    assert _goal_object(run) == score_venue(venue, user=run.source.start).chosen


def test_with_exploring_off_the_session_settles_as_the_paper_does() -> None:
    run = run_simulated_session(_config(explore=False), venue=_hall())
    states = _states(run)
    assert "walking further to look" not in states and "looking around" not in states
    assert run.report["explorations"] == [] and run.report["explored_m"] == 0.0
    # The scan times out on the best of two poor seats, and the user goes to one of them.
    assert _goal_object(run) in ("near_n", "near_s")
    assert run.report["scan_time_s"] >= run.config.social.scan_timeout_s
