"""The session on the simulated source: the paper's rooms end to end, and each failure path
driven by the simulator (no chair, a person sitting down on the goal, an odometry jump, the
handle unplugged and plugged back)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from seatcane.config import SeatcaneConfig, load_config
from seatcane.run import Progress
from seatcane.runners.sim_session import run_simulated_session
from seatcane.session import SessionState
from seatcane.sources.sim import SimEvents
from seatcane.speech import TextSpeaker
from sim.venues import parse_venue
from slam.eval.truth import landmark_owner

RUN_KEYS = {"venue", "seed", "goal", "expected_preferred", "socially_preferred", "seat_found",
            "reached", "navigation_time_s", "scan_time_s", "collisions", "verbal_overview",
            "states", "slam", "timing_ms", "obstacles_touched", "contacts", "explorations",
            "explored_m", "ranking", "explanation", "rechoices"}


# A quarter of the pixels (424×240), four times faster to render, where the test is of the
# session's states and messages, not of how well it maps: the failure paths.
SMALL = {"sim": {"camera": {"width": 424, "height": 240}}}


def _config(venue: str, seed: int = 0, small: bool = True, **session: object) -> SeatcaneConfig:
    config = load_config(overrides={"venue": venue, "seed": seed, **(SMALL if small else {})})
    return config.model_copy(update={"session": config.session.model_copy(
        update={"speech": False, **session})})


def _states(report: dict[str, object]) -> list[str]:
    return [entry["state"] for entry in report["states"]]  # type: ignore[attr-defined, index]


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("room", ["room1", "room2", "room3"])
def test_the_demo_finds_the_preferred_seat_and_reaches_it(room: str, seed: int,
                                                           tmp_path: Path) -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config(room, seed, small=False), out_dir=tmp_path,
                                speaker=speaker)
    report = run.report
    assert set(report) >= RUN_KEYS
    assert report["seat_found"] and report["reached"]
    assert report["goal"]["matched_object_id"] in report["expected_preferred"]
    assert report["socially_preferred"]
    assert _states(report) == ["scanning", "selecting", "planning", "announcing",
                               "start sequence", "guiding", "arrived"]
    # The paper's pilot: 45 s on average, cut off at 2.5 min.
    assert 0 < report["navigation_time_s"] < 150
    # Each touch is listed; Fig. 7's count is of the obstacles touched.
    assert len(report["contacts"]) == report["collisions"]
    assert report["obstacles_touched"] == len({c["object_id"] for c in report["contacts"]})
    assert report["obstacles_touched"] <= report["collisions"]
    # The overview first (the paper's template), the arrival last.
    assert speaker.said[0].startswith("Chair found about") and "o'clock" in speaker.said[0]
    assert speaker.said[-1] == "You have reached the seat."
    assert report["slam"]["association_precision"] >= 0.99
    for name in ("run.json", "config.yaml", "trajectory.tum", "map.png"):
        assert (tmp_path / name).exists()
    assert json.loads((tmp_path / "run.json").read_text())["venue"] == report["venue"]
    assert load_config(tmp_path / "config.yaml").venue == room
    picture = cv2.imread(str(tmp_path / "map.png"))
    assert picture is not None and picture.std() > 10   # drawn, not blank
    # The legend under the map, drawn as the report draws it; its "chosen seat" entry a
    # green ring (the ring's right edge, 7 px from its centre), as the goal is drawn above.
    from seatcane.report import LEGEND, legend_panel, legend_swatch_centre

    panel = legend_panel(picture.shape[1])
    assert np.array_equal(picture[-panel.shape[0]:, :panel.shape[1]], panel)
    x, y = legend_swatch_centre([label for label, _, _ in LEGEND].index("chosen seat"))
    ring = panel[y - 1:y + 2, x + 6:x + 9].reshape(-1, 3)
    assert any(tuple(int(c) for c in pixel) == (0, 255, 0) for pixel in ring)
    # The choice explained: every candidate ranked with its terms, the chosen one first
    # among them, and one sentence naming it.
    ranking = report["ranking"]
    assert ranking and ranking[0]["chosen"] and ranking[0]["landmark_id"] == \
        report["goal"]["landmark_id"]
    assert {"verdict", "score", "anchor", "proximity", "position", "class"} <= set(ranking[0])
    assert report["explanation"].startswith(f"Chose {ranking[0]['id']} ")


# Two starts a room, the four seeds spread over the rooms (each seed draws a start in the
# room's start area); the demo test above walks seeds 0 and 1 in every room. All twelve
# pairs passed at 0161aea; six keep every seed and room at half the CI time (CI ran 909 s).
@pytest.mark.parametrize(("room", "seed"), [("room1", 2), ("room1", 5), ("room2", 3),
                                            ("room2", 4), ("room3", 2), ("room3", 5)])
def test_with_exploring_off_the_paper_rooms_choose_their_expected_seat(room: str,
                                                                       seed: int) -> None:
    """The paper's behaviour (scan in place, no walk further to look): its rooms' expected
    seats from starts across each room's start area (each seed draws one)."""
    config = _config(room, seed)
    config = config.updated(navigation={**config.navigation.model_dump(),
                                        "explore": {"enabled": False}})
    report = run_simulated_session(config).report
    assert report["explorations"] == []
    assert report["goal"]["matched_object_id"] in report["expected_preferred"]


def test_no_verbal_overview_says_nothing_before_the_walk(tmp_path: Path) -> None:
    speaker = TextSpeaker()
    report = run_simulated_session(_config("room1", verbal_overview=False),
                                   speaker=speaker).report
    assert report["verbal_overview"] is False and report["reached"]
    assert speaker.said == ["You have reached the seat."]


def test_a_venue_without_a_chair_ends_in_no_seat_found() -> None:
    venue = parse_venue("name: empty\nwalls: [[0, 0], [4, 0], [4, 4], [0, 4]]\n"
                        "objects: [{id: b, class: box, pose: [2.5, 2.5, 0]}]\n"
                        "start: {pose: [1.0, 1.0, 0]}\n")
    speaker = TextSpeaker()
    run = run_simulated_session(_config("room1"), venue=venue, speaker=speaker)
    assert run.report["final_state"] == SessionState.NO_SEAT.value
    assert not run.report["seat_found"] and run.report["goal"] is None
    # After the scan time-out, and said so.
    assert run.report["scan_time_s"] >= run.session.config.social.scan_timeout_s
    assert "No free seat found" in speaker.said[-1]
    assert run.report["ranking"] == [] and "no seat" in run.report["explanation"].lower()


def test_a_person_sitting_down_on_the_goal_sends_the_user_to_the_next_seat() -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config("room2"), events=SimEvents(sit_on_goal_after_s=2.0),
                                speaker=speaker)
    report = run.report
    states = _states(report)
    assert "seat taken" in states
    # Which venue object each goal landmark is: joined through its observations' truth.
    goals = [landmark_owner(run.session.slam, run.source.truth, goal.landmark_id)
             for goal in run.session.log.goals]
    assert len(goals) == 2 and goals[0] == "c1"
    assert goals[1] not in (None, "c1")
    assert any("Someone sat down" in s for s in speaker.said)
    assert report["reached"] and report["goal"]["matched_object_id"] == goals[1]


def test_an_odometry_jump_stops_the_motors_and_asks_for_a_rescan() -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config("room1"),
                                events=SimEvents(odometry_jump_after_s=3.0), speaker=speaker)
    assert run.report["final_state"] == SessionState.TRACKING_LOST.value
    assert not run.report["reached"]
    assert any("Tracking lost" in s for s in speaker.said)
    assert run.source.user is not None and run.source.user.state.walking is False


def test_the_handle_unplugged_pauses_guidance_until_it_is_back() -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config("room1"),
                                events=SimEvents(unplug_after_s=4.0, replug_after_s=7.0),
                                speaker=speaker)
    states = _states(run.report)
    lost = states.index("haptic device lost")
    assert states[lost + 1] == "guiding" and states[-1] == "arrived"
    assert any("disconnected" in s for s in speaker.said)
    assert any("back" in s for s in speaker.said)
    assert run.report["reached"]


def test_the_pty_device_unplugged_mid_guidance_pauses_and_resumes(tmp_path: Path) -> None:
    """The real driver over the pty-simulated handle: codes reach its motors; the cable
    pulled 2 s into the walk pauses guidance with a warning; plugged back 3 s later (the
    driver reconnects on its own), guidance resumes and the user arrives."""
    from haptics.config import HapticsConfig
    from haptics.driver import HapticDriver
    from haptics.simdevice import PtyHapticDevice

    speaker = TextSpeaker()
    marks: dict[str, float] = {}
    with PtyHapticDevice(tmp_path / "ttyCANE") as device, \
            HapticDriver(HapticsConfig(port=device.port, reconnect_interval_s=0.1)) as driver:

        def pull_the_cable(progress: Progress) -> None:
            if progress.state is SessionState.GUIDING:
                marks.setdefault("guiding", progress.t)
            if "guiding" in marks and "unplug" not in marks and \
                    progress.t - marks["guiding"] >= 2.0:
                device.unplug()
                marks["unplug"] = progress.t
            if "unplug" in marks and "replug" not in marks and \
                    progress.t - marks["unplug"] >= 3.0:
                device.replug()
                marks["replug"] = progress.t

        run = run_simulated_session(_config("room1"), speaker=speaker, haptics=driver,
                                    progress=pull_the_cable)
        felt = [change for change in device.motors.history if change.left or change.right]
    states = _states(run.report)
    assert "haptic device lost" in states
    assert states[states.index("haptic device lost") + 1] == "guiding"
    assert states[-1] == "arrived" and run.report["reached"]
    assert any("disconnected" in s for s in speaker.said)
    assert felt   # the codes and the sequences reached the handle's motors


def test_frames_after_a_tracking_loss_keep_their_truth(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    """The odometry jumps during the start sequence: the session stops using the frame at
    once but the sequence plays on. Every frame still counts, so the observations of the
    frames after it are tagged with their own frame's index — the one the source keeps
    their truth under — not the one before."""
    from seatcane.session.perception import Perception

    tagged: list[tuple[int, float]] = []
    step = Perception.step

    def spy(self: Perception, frame: object, index: int, fuse_grid: bool) -> bool:
        tagged.append((index, frame.t))  # type: ignore[attr-defined]
        return step(self, frame, index, fuse_grid)  # type: ignore[arg-type]

    monkeypatch.setattr(Perception, "step", spy)
    run = run_simulated_session(_config("room1"), events=SimEvents(odometry_jump_after_s=1.0),
                                speaker=TextSpeaker())
    assert run.report["final_state"] == SessionState.TRACKING_LOST.value
    states = _states(run.report)
    assert states.index("tracking lost") == states.index("start sequence") + 1
    assert len(tagged) == len(run.source.walk_poses) - 1     # the lost frame is not used
    frame_times = [t for t, _, _ in run.source.walk_poses]
    assert all(frame_times[index] == t for index, t in tagged)
    assert run.report["slam"]["association_precision"] >= 0.99


def test_a_stranger_who_leaves_is_forgotten_and_the_seat_beside_them_chosen() -> None:
    """Room 3: c1, the anchored chair, is beside the seated stranger p1, so c3 is preferred.
    When p1 gets up and goes (3 s into the scan; seed 1 has mapped them by then), the map
    forgets them once the detector misses them in view, and c1 wins: what a sighted person
    would choose now. Without the departure p1 stays in the map and c3 is chosen."""
    run = run_simulated_session(_config("room3", seed=1),
                                events=SimEvents(person_leaves=("p1", 3.0)))
    departures = run.session.perception.departures.departed
    assert len(departures) == 1
    gone = run.session.slam.landmarks[departures[0][1]]
    assert gone.role == "human" and gone.departed_t is not None and 3.0 < gone.departed_t < 6.0
    assert all(lm.role != "human" for lm in run.session.slam.live_landmarks())   # p1 only
    goal = run.session.log.goals[0].landmark_id
    assert landmark_owner(run.session.slam, run.source.truth, goal) == "c1"


def test_a_stranger_who_leaves_during_the_walk_sends_the_user_to_the_seat_beside_them(
        ) -> None:
    """Room 3, seed 1: the scan runs to its 20 s time-out (c3, the free chair in mid-room,
    is neither anchored nor within 2 m: not good on its own terms) and chooses c3 (c1 is
    beside the seated stranger p1). p1 gets up and goes half a second into the walk; once
    the camera sees their place empty they are forgotten, and the seats scored again from
    where the choice was made put c1 (0.91) far above c3 (0.35): the user is told, and led
    there instead."""
    speaker = TextSpeaker()
    run = run_simulated_session(_config("room3", seed=1), speaker=speaker,
                                events=SimEvents(person_leaves=("p1", 20.5)))
    report = run.report
    assert report["scan_time_s"] < 20.5          # p1 left after the choice
    owners = [landmark_owner(run.session.slam, run.source.truth, goal.landmark_id)
              for goal in run.session.log.goals]
    assert owners == ["c3", "c1"]
    (rechoice,) = report["rechoices"]
    assert rechoice["to_score"] - rechoice["from_score"] >= 0.2   # the margin
    assert "A better seat has come into view. Going there instead." in speaker.said
    assert report["reached"] and report["goal"]["matched_object_id"] == "c1"
    ranking = report["ranking"]   # the choice explained is the one walked to
    chosen = next(row for row in ranking if row["chosen"])
    assert chosen["landmark_id"] == report["goal"]["landmark_id"]


def test_a_stranger_who_arrives_is_mapped_and_their_seat_is_not_chosen() -> None:
    """Room 3's expected seat is c3; a newcomer sits on it 4 s into the scan, once the
    camera has turned past it. When the turn comes round again they are mapped on it, c3
    is taken, and the session goes elsewhere."""
    run = run_simulated_session(_config("room3", seed=1),
                                events=SimEvents(person_sits=("c3", 4.0)))
    owners = {landmark_owner(run.session.slam, run.source.truth, lm.id)
              for lm in run.session.slam.live_landmarks() if lm.role == "human"}
    assert {"p1", "newcomer"} <= owners
    goal = run.session.log.goals[0].landmark_id
    assert landmark_owner(run.session.slam, run.source.truth, goal) not in (None, "c3")


def test_a_stranger_who_stays_is_never_forgotten() -> None:
    run = run_simulated_session(_config("room3", seed=1))
    assert run.session.perception.departures.departed == []
    people = [lm for lm in run.session.slam.live_landmarks() if lm.role == "human"]
    assert [landmark_owner(run.session.slam, run.source.truth, lm.id) for lm in people] == ["p1"]
    goal = run.session.log.goals[0].landmark_id
    assert landmark_owner(run.session.slam, run.source.truth, goal) == "c3"


# Set down facing the wall (the cane's tip resting on it) with the seat behind, a little to
# the right: the short way round (left, through east) sweeps the held cane over the box,
# 1.2 m off; the long way (right, through the empty west half) over nothing.
FACING_THE_WALL = """
name: facing-the-wall
walls: [[0, 0], [4, 0], [4, 5], [0, 5]]
objects:
  - {id: c1, class: chair, pose: [2.3, 4.2, -1.5708]}
  - {id: b1, class: box, pose: [3.0, 1.3, 0.0], size: [0.3, 0.3, 0.5]}
start: {pose: [2.0, 0.55, -1.5708]}
expected: {preferred: c1}
"""


@pytest.mark.parametrize(("long_way_deg", "touched"), [(180.0, []), (0.0, ["b1"])])
def test_a_turn_whose_short_way_sweeps_a_box_goes_the_long_way_round(
        long_way_deg: float, touched: list[str]) -> None:
    config = _config("room1")
    config = config.model_copy(update={"navigation": config.navigation.model_copy(update={
        "turning": config.navigation.turning.model_copy(
            update={"long_way_max_extra_deg": long_way_deg})})})
    report = run_simulated_session(config, venue=parse_venue(FACING_THE_WALL)).report
    assert report["reached"]
    assert [contact["object_id"] for contact in report["contacts"]] == touched
