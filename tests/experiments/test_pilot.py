"""The pilot study: a small one (1 participant, rooms 1–3 with the overview off: three of
the six scenarios, the other three only the overview more) on a LocalCluster — its table,
files and figures, its determinism across worker counts, its resume."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments.studies import pilot
from experiments.studies.config import (
    PAPER_ROOMS,
    ParticipantRanges,
    PilotDesign,
    StudyConfigError,
    load_study_config,
)
from experiments.studies.drive import StudyOutput, run_pilot_study
from experiments.studies.runner import RunOptions, StudyError, StudyProgress, Trial
from seatcane.config import SeatcaneConfig, load_config, simulation

# A quarter of the pixels (424×240): the same sessions, four times faster to render; the
# suite checks the study's machinery and its protocol, `seatcane study pilot` the figures.
SMALL_CAMERA = {"sim": {"camera": {"width": 424, "height": 240}}}
ISSUE_COLUMNS = {"user", "room", "verbal", "seed", "seat_found", "socially_preferred",
                 "navigation_time_s", "collisions", "scan_time_s"}
SUMMARY_KEYS = {"seat_found_rate", "preferred_rate", "mean_navigation_time_s",
                "mean_collisions", "mean_obstacles_touched"}


SMALL_DESIGN = PilotDesign(users=1, verbal=(False,))


def _config() -> SeatcaneConfig:
    return load_config(overrides=SMALL_CAMERA)


@pytest.fixture(scope="module")
def small_pilot(tmp_path_factory: pytest.TempPathFactory) -> StudyOutput:
    out = tmp_path_factory.mktemp("pilot")
    return run_pilot_study(_config(), out, SMALL_DESIGN, seed=5, options=RunOptions(workers=2))


def _deterministic(row: dict[str, Any]) -> dict[str, Any]:
    """A row without what belongs to the machine (wall time, worker, frame timings)."""
    result = dict(row["result"] or {})
    result.pop("timing", None)
    return {**{k: v for k, v in row.items() if k != "run"}, "result": result}


def test_the_design_follows_the_paper_protocol() -> None:
    config = _config()
    trials = pilot.pilot_trials(config, PilotDesign(users=3), seed=5)
    assert len(trials) == 3 * 6 and len({t.key for t in trials}) == 18
    for user in (1, 2, 3):
        mine = [t for t in trials if t.params["user"] == user]
        # Each participant: rooms 1–3 × verbal on/off, each once, in their own random order.
        assert sorted((t.params["room"], t.params["verbal"]) for t in mine) == sorted(
            (room, verbal) for room in PAPER_ROOMS for verbal in (True, False))
        assert [t.params["order"] for t in mine] == [1, 2, 3, 4, 5, 6]
        abilities = {json.dumps(t.params["participant"], sort_keys=True) for t in mine}
        assert len(abilities) == 1                    # drawn once per participant
        person = mine[0].params["participant"]
        low, high = ParticipantRanges().walking_speed_m_s
        assert low <= person["walking_speed_m_s"] <= high
    orders = {tuple((t.params["room"], t.params["verbal"]) for t in trials
                    if t.params["user"] == u) for u in (1, 2, 3)}
    assert len(orders) > 1                            # the order is drawn, not fixed
    # A smaller study is a subset of a larger one: the same keys, seeds and participants.
    subset = pilot.pilot_trials(config, PilotDesign(users=1, rooms=("room2",)), seed=5)
    assert subset == [t for t in trials if t.params["user"] == 1
                      and t.params["room"] == "room2"]
    # One verbal condition (``--verbal off``): the same trials of it, half of them.
    silent = pilot.pilot_trials(config, PilotDesign(users=3, verbal=(False,)), seed=5)
    assert silent == [t for t in trials if not t.params["verbal"]]
    assert len(silent) * 2 == len(trials)
    # Another configuration gives other trials (so a resume cannot mix the two).
    other = pilot.pilot_trials(load_config(), PilotDesign(users=1), seed=5)
    assert other[0].params["config"] != trials[0].params["config"]


def test_a_trial_runs_the_participant_it_was_given() -> None:
    trial = pilot.pilot_trials(_config(), PilotDesign(users=1), seed=5)[0]
    config = pilot.trial_config(_config(), trial)
    person = trial.params["participant"]
    assert config.venue == trial.params["room"] and config.seed == trial.seed
    sim = simulation(config)
    assert sim.user.walking_speed_m_s == person["walking_speed_m_s"]
    assert sim.user.reaction_delay_s == person["reaction_delay_s"]
    assert sim.scan.turn_rate_deg_s == person["scan_turn_rate_deg_s"]
    assert config.session.verbal_overview is trial.params["verbal"]
    assert not config.session.speech
    assert config.navigation.max_iterations is not None   # plans independent of the clock


def test_small_pilot_table_json_csv_and_plots(small_pilot: StudyOutput) -> None:
    data = small_pilot.data
    assert len(data["scenarios"]) == 3 and not data["failed"]
    for scenario in data["scenarios"]:
        assert scenario.keys() >= ISSUE_COLUMNS
        assert scenario["status"] == "ok"
        assert isinstance(scenario["seat_found"], bool)
        assert 0 <= scenario["obstacles_touched"] <= scenario["collisions"]
        assert scenario["body_contacts"] <= scenario["collisions"]
        assert scenario["scan_time_s"] > 0
        if scenario["seat_found"]:
            # Timed from the end of the start sequence, within the 2.5 min cut-off (0 when
            # the cane touched the seat while the sequence played: the scan ended by it).
            assert 0 <= scenario["navigation_time_s"] < 150
    assert data["summary"].keys() >= SUMMARY_KEYS
    assert data["paper"] == {"seat_found_rate": 1.0, "preferred_rate": pytest.approx(0.8333,
                             abs=1e-4), "mean_navigation_time_s": 45.0,
                             "mean_collisions": None, "mean_obstacles_touched": None}
    summary = data["summary"]
    # Each obstacle counted once, where it was first touched.
    assert sum(summary["mean_obstacles_touched_by_phase"].values()) == \
        pytest.approx(summary["mean_obstacles_touched"])
    found = [s["seat_found"] for s in data["scenarios"]]
    assert summary["seat_found_rate"] == pytest.approx(np.mean(found))
    # The preferred rate counts rooms 2 and 3 only, as the paper's 83.3 % (20 of 24) does.
    choice = [s["socially_preferred"] for s in data["scenarios"] if s["room"] != "room1"]
    assert summary["preferred_rate"] == pytest.approx(np.mean(choice))
    assert set(data["per_room"]) == set(PAPER_ROOMS)
    table = small_pilot.table
    for text in ("paper (n=6, 36 scenarios)", "seatcane sim (n=1, 3 scenarios)", "100.0 %",
                 "83.3 %", "45 s", "room3", "verbal off"):
        assert text in table, text
    names = {p.name for p in small_pilot.files}
    assert {"pilot.json", "pilot.csv", "results.jsonl", "study.yaml", "fig7_collisions.png",
            "contacts.png", "navigation_time.png"} <= names
    folder = small_pilot.files[0].parent
    assert json.loads((folder / "pilot.json").read_text())["summary"] == summary
    with (folder / "pilot.csv").open() as source:
        rows = list(csv.DictReader(source))
    assert len(rows) == 3 and set(rows[0]) >= ISSUE_COLUMNS
    for png in ("fig7_collisions.png", "contacts.png", "navigation_time.png"):
        assert (folder / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (folder / png).stat().st_size > 10_000      # a drawn figure, not a blank


def test_results_do_not_depend_on_the_number_of_workers(small_pilot: StudyOutput,
                                                         tmp_path: Path) -> None:
    # Room 1's scenario again, on one worker: the same row as on two.
    alone = run_pilot_study(_config(), tmp_path, PilotDesign(users=1, rooms=("room1",),
                                                             verbal=(False,)),
                            seed=5, options=RunOptions(workers=1))
    by_key = {r["key"]: r for r in small_pilot.rows}
    assert len(alone.rows) == 1
    for row in alone.rows:
        assert _deterministic(row) == _deterministic(by_key[row["key"]])


def test_resume_skips_the_trials_in_the_results(small_pilot: StudyOutput,
                                                tmp_path: Path) -> None:
    folder = small_pilot.files[0].parent
    (tmp_path / "results.jsonl").write_text((folder / "results.jsonl").read_text())
    updates: list[StudyProgress] = []
    again = run_pilot_study(_config(), tmp_path, SMALL_DESIGN, seed=5,
                            options=RunOptions(resume=True), progress=updates.append)
    assert updates[0].done == updates[0].total == 3       # nothing left to run
    assert again.data["summary"] == small_pilot.data["summary"]
    with pytest.raises(StudyError, match="exists: resume it"):
        run_pilot_study(_config(), tmp_path, SMALL_DESIGN, seed=5)
    with pytest.raises(StudyError, match="other settings"):
        run_pilot_study(_config(), tmp_path, SMALL_DESIGN, seed=6,
                        options=RunOptions(resume=True))


def test_bad_pilot_options_are_refused(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="rooms are room1, room2, room3"):
        run_pilot_study(_config(), tmp_path, PilotDesign(rooms=("room4",)))
    with pytest.raises(StudyConfigError, match=r"pilot\.users"):
        load_study_config(overrides={"pilot": {"users": 0}})


def test_summary_counts_failures_and_the_rooms_with_a_choice() -> None:
    def row(room: str, found: bool, preferred: bool, status: str = "ok") -> dict[str, Any]:
        result = None if status != "ok" else {
            "seat_found": found, "socially_preferred": preferred,
            "navigation_time_s": 30.0 if found else None, "collisions": 3,
            "obstacles_touched": 1, "body_contacts": 0,
            "scan_time_s": 12.0, "choice_of_seats": room != "room1", "final_state": "arrived"}
        return {"key": room, "seed": 1, "status": status, "result": result,
                "params": {"room": room, "verbal": True, "user": 1, "order": 1},
                "error": None if status == "ok" else {"type": "E", "message": "m"}}

    rows = [row("room1", True, True), row("room2", True, False), row("room3", True, True),
            row("room3", False, False), row("room2", False, False, status="failed")]
    summary = pilot.summarise(rows)
    assert summary["trials"] == 5 and summary["failed"] == 1 and summary["completed"] == 4
    assert summary["seat_found_rate"] == pytest.approx(3 / 4)
    assert summary["preferred_rate"] == pytest.approx(1 / 3)    # room 1 does not count
    assert summary["mean_navigation_time_s"] == pytest.approx(30.0)
    assert summary["mean_obstacles_touched"] == 1 and summary["mean_collisions"] == 3
    data = pilot.report(rows, {1: {"walking_speed_m_s": 0.6}})
    assert data["failed"][0]["key"] == "room2"
    assert "1 trial(s) failed" in pilot.table(data)


def test_trials_are_plain_data() -> None:
    # What the workers receive and the results file keeps: JSON, nothing else.
    trial = pilot.pilot_trials(_config(), PilotDesign(users=1))[0]
    assert isinstance(trial, Trial)
    assert json.loads(json.dumps(dict(trial.params))) == dict(trial.params)


@pytest.mark.parametrize(("seed", "key"), [
    # The slowest participant at the study's seed 7 (0.81 s, 78°/s): timed out in rooms 1
    # and 2 with the codes the paper's way, 53–96 contacts each.
    (7, "u01/room2/silent/r0"),
    # A walk planned when the seat's surroundings were unseen stopped 1.4 m short, within
    # the cane's reach of the map's seat only: the session now walks on once they are seen.
    (0, "u05/room3/silent/r0"),
])
def test_pilot_scenarios_that_failed_now_reach_the_seat(seed: int, key: str) -> None:
    from seatcane.runners.sim_session import run_simulated_session
    from sim.venues import load_venue

    config = SeatcaneConfig()   # the study's own defaults, full camera, as the study runs
    trial = next(t for t in pilot.pilot_trials(config, PilotDesign(users=6), seed=seed)
                 if t.key == key)
    trial_config = pilot.trial_config(config, trial)
    report = run_simulated_session(trial_config, venue=load_venue(trial_config.venue)).report
    assert report["reached"] and report["final_state"] == "arrived"
    assert report["people_contacts"] == 0
    # The paper's mean is 45 s; these two now take 10–20 s.
    assert report["navigation_time_s"] < 45.0
