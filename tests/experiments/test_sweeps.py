"""The association sweep and the venue study, small, on a LocalCluster; the CLI's study
commands and their bad options."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from experiments.studies import association, venues
from experiments.studies.config import (
    AssociationDesign,
    StudyConfigError,
    VenueDesign,
    load_study_config,
)
from experiments.studies.drive import run_association_study, run_venue_study
from experiments.studies.runner import RunOptions, StudyError
from seatcane.cli import app
from sim.config import OdometryConfig

# The studies' machinery is under test, not the mapping: a quarter of the pixels (424×240).
SMALL_CAMERA = {"camera": {"width": 424, "height": 240}}
# Two cafés of two tables, scanned only: the sweep's machinery at a few seconds a trial.
SMALL_SWEEP = AssociationDesign(knobs={"miss_rate": (0.0, 0.3)}, seeds=1, tables=2, walk=False,
                                sim=SMALL_CAMERA)


def _deterministic(row: dict[str, Any]) -> dict[str, Any]:
    result = dict(row["result"] or {})
    result.pop("timing", None)
    return {**{k: v for k, v in row.items() if k != "run"}, "result": result}


def test_small_sweep_is_the_same_on_one_worker_and_on_two(tmp_path: Path) -> None:
    two = run_association_study(tmp_path / "two", SMALL_SWEEP, options=RunOptions(workers=2))
    one = run_association_study(tmp_path / "one", SMALL_SWEEP, options=RunOptions(workers=1))
    assert [_deterministic(r) for r in two.rows] == [_deterministic(r) for r in one.rows]
    data = two.data
    assert not data["failed"] and len(data["trials"]) == 2
    for backend in ("ours", "baseline_ekf"):
        for metric in association.METRICS:
            assert metric in data["headline"][backend]
        assert 0.5 <= data["headline"][backend]["association_precision"] <= 1.0
    entries = data["summary"]["miss_rate"]
    assert [e["value"] for e in entries] == [0.0, 0.3]
    # A detector that misses 30 % of what it sees confirms fewer observations.
    assert entries[1]["ours"]["association_recall"] <= entries[0]["ours"][
        "association_recall"] + 0.05
    names = {p.name for p in two.files}
    assert {f"association_{m}.png" for m in association.METRICS} <= names
    assert {"association.json", "association.csv", "results.jsonl"} <= names
    with (tmp_path / "two" / "association.csv").open() as source:
        header = next(csv.reader(source))
    assert "ours_association_precision" in header and "baseline_ekf_landmark_rmse_m" in header
    assert "factor graph (ours)" in two.table and "EKF baseline (paper)" in two.table


def test_sweep_design_and_knobs() -> None:
    design = AssociationDesign(seeds=2, tables=4)
    trials = association.association_trials(design)
    expected = sum(len(v) for v in design.knobs.values()) * 2
    assert len(trials) == expected and len({t.key for t in trials}) == expected
    cell = next(t for t in trials if t.params["knob"] == "cell")
    assert association.venue_spec(cell.params) == \
        f"cafe:size=4,seed=0,cell={cell.params['value']:g},loop=1"
    # Each knob value sees the same café layouts (the repeat is the layout's seed).
    miss = [association.venue_spec(t.params) for t in trials if t.params["knob"] == "miss_rate"]
    assert len(set(miss)) == 2
    doubled = association.scaled_odometry(OdometryConfig(), 2.0)
    assert doubled.yaw_bias_sigma_deg_s == pytest.approx(2 * OdometryConfig().
                                                         yaw_bias_sigma_deg_s)
    assert doubled.rate_hz == OdometryConfig().rate_hz     # not an error term
    with pytest.raises(StudyConfigError, match=r"association\.seeds"):
        load_study_config(overrides={"association": {"seeds": 0}})
    with pytest.raises(StudyError, match="unknown knob 'speed'"):
        association.association_trials(AssociationDesign(knobs={"speed": (1.0,)}))


def test_venue_study_with_and_without_loop_closure(tmp_path: Path) -> None:
    output = run_venue_study(tmp_path, VenueDesign(venues=("cafe:size=1,loop=1",), seeds=1,
                                                   sim=SMALL_CAMERA),
                             options=RunOptions(workers=2))
    data = output.data
    assert not data["failed"] and len(data["trials"]) == 2
    entry = data["summary"]["cafe:size=1,loop=1"]
    for side in ("with", "without"):
        assert entry[side]["ate_rmse_m"] is not None and entry[side]["ate_rmse_m"] > 0
        assert entry[side]["keyframes"] > 50
    assert entry["without"]["loop_closures"] == 0
    # Paired: the same walk and odometry with and without loop closure.
    assert entry["with"]["odometry_ate_rmse_m"] == entry["without"]["odometry_ate_rmse_m"]
    assert entry["ate_ratio"] == pytest.approx(entry["with"]["ate_rmse_m"]
                                               / entry["without"]["ate_rmse_m"])
    curve = next(r for r in output.rows if r["params"]["loop_closure"])["result"]["timing"][
        "by_keyframes"]
    assert [c[0] for c in curve] == sorted(c[0] for c in curve) and curve[0][1] > 0
    names = {p.name for p in output.files}
    assert {"venues_ate.png", "venues_landmark_rmse.png", "venues_step_time.png",
            "venues.json", "venues.csv"} <= names
    assert json.loads((tmp_path / "venues.json").read_text())["summary"] == data["summary"]
    assert "cafe:size=1,loop=1" in output.table


def test_step_curve_bins_by_keyframes() -> None:
    steps = [(k, float(k), math.nan if k % 2 else 0.5) for k in range(1, 60)]
    curve = venues.step_curve(steps, bin_size=25)
    assert [c[0] for c in curve] == [12.5, 37.5, 62.5]
    # Bin 0 holds keyframes 1–24: median step 12.5 ms; the steps without an update are
    # not in the iSAM2 median.
    assert curve[0][1] == pytest.approx(12.5) and curve[0][3] == pytest.approx(0.5)


def test_bad_venue_study_input_is_refused(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="without a seed"):
        venues.venue_trials(VenueDesign(venues=("floor:size=2,seed=3",)))
    with pytest.raises(StudyError, match="no walking route"):
        run_venue_study(tmp_path, VenueDesign(venues=("cafe:size=2",)))
    from sim.errors import VenueError

    with pytest.raises(VenueError, match="not a built-in venue"):
        run_venue_study(tmp_path, VenueDesign(venues=("hall:size=2",)))


def test_cli_study_commands_refuse_bad_options(tmp_path: Path) -> None:
    runner = CliRunner()
    cases = [
        (["study", "association", "--knob", "speed"], "unknown knob 'speed'"),
        (["study", "association", "--knob", "miss_rate=a,b"], "values must be numbers"),
        (["study", "pilot", "--rooms", "room9"], "rooms are room1, room2, room3"),
        (["study", "pilot", "--retry-failed"], "--retry-failed goes with --resume"),
        (["study", "venues", "--venue", "cafe:size=2"], "no walking route"),
    ]
    for args, message in cases:
        result = runner.invoke(app, [*args, "--out", str(tmp_path / "x")])
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)


def test_cli_runs_a_tiny_sweep_and_resumes(tmp_path: Path) -> None:
    runner = CliRunner()
    design = tmp_path / "design.yaml"
    design.write_text(json.dumps({"association": {"sim": SMALL_CAMERA}}))   # YAML reads JSON
    args = ["study", "association", "--knob", "false_positive_rate=0.5", "--seeds", "1",
            "--tables", "1", "--no-walk", "--workers", "1", "--design", str(design),
            "--out", str(tmp_path / "study")]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    assert "factor graph (ours)" in first.output and "association.json" in first.output
    again = runner.invoke(app, args)
    assert again.exit_code == 2 and "--resume" in again.output
    resumed = runner.invoke(app, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.output


def test_the_design_is_printed_and_read_back(tmp_path: Path) -> None:
    import yaml

    from experiments.studies.config import StudyConfig

    runner = CliRunner()
    printed = runner.invoke(app, ["study", "design"])
    assert printed.exit_code == 0, printed.output
    design = yaml.safe_load(printed.output)
    assert StudyConfig.model_validate(design) == StudyConfig()
    assert design["pilot"]["users"] == 6 and design["venues"]["odometry"]["yaw_bias_deg_s"] == 0.3
    broken = tmp_path / "broken.yaml"
    broken.write_text("venues: {seeds: zero}\n")
    result = runner.invoke(app, ["study", "venues", "--design", str(broken), "--out",
                                 str(tmp_path / "x")])
    assert result.exit_code == 2 and "broken.yaml" in result.output and "seeds" in result.output
    assert load_study_config(overrides={"venues": {"seeds": 3}}).venues.seeds == 3


def test_choice_study_compares_the_sessions_seat_with_the_truths(tmp_path: Path) -> None:
    """Two trials — a paper room, whose expected seat is the paper's, and a generated row,
    whose expected seat is the ground-truth scorer's — through the study's machinery; every
    trial's choice, its explanation and the people counted."""
    from experiments.studies.config import ChoiceDesign
    from experiments.studies.drive import run_choice_study

    design = ChoiceDesign(venues=2, families=("room3", "row:size=5"), sim=SMALL_CAMERA)
    output = run_choice_study(tmp_path, design, options=RunOptions(workers=2))
    rows = {row["key"]: row for row in output.rows}
    assert set(rows) == {"room3/r0", "row:size=5/r0"}
    for row in rows.values():
        assert row["status"] == "ok", row
        result = row["result"]
        assert result["expected"] and result["explanation"]
        assert 0 <= result["people_mapped"] <= result["people_in_reach"]
    assert rows["room3/r0"]["result"]["agrees"]        # the paper's room: its seat
    summary = output.data["summary"]
    assert set(summary) == {"room3", "row:size=5", "all"} and summary["all"]["trials"] == 2
    assert "agreement" in output.table and (tmp_path / "choice.csv").exists()
    with pytest.raises(StudyError, match="room9: not a venue family"):
        run_choice_study(tmp_path / "bad", ChoiceDesign(families=("room9",)))
    with pytest.raises(StudyError, match="the study sets the seed"):
        run_choice_study(tmp_path / "bad", ChoiceDesign(families=("row:seed=3",)))


def test_the_cells_where_the_ekf_does_better_are_named_as_printed() -> None:
    def figures(precision: float, recall: float, duplicates: float, rmse: float
                ) -> dict[str, float]:
        return {"association_precision": precision, "association_recall": recall,
                "duplicate_landmarks": duplicates, "landmark_rmse_m": rmse,
                "missed_landmarks": 0.0, "seat_rmse_m": rmse}

    summary = {"miss_rate": [
        {"value": 0.0, "trials": 3, "failed": 0, "ours": figures(0.999, 0.995, 0.0, 0.097),
         "baseline_ekf": figures(0.989, 0.9953, 1.3, 0.161)},      # 0.9953 prints as 0.995
        {"value": 0.5, "trials": 3, "failed": 0, "ours": figures(0.977, 0.968, 0.0, 0.254),
         "baseline_ekf": figures(0.969, 0.983, 1.0, 0.187)},
        {"value": 0.9, "trials": 3, "failed": 3}]}
    lost = association.losses(summary)
    assert [(loss["value"], loss["metric"]) for loss in lost] == [
        (0.5, "association_recall"), (0.5, "landmark_rmse_m")]
    data = {"summary": summary, "losses": lost, "failed": [],
            "headline": {backend: figures(0.99, 0.99, 0.0, 0.1)
                         for backend in association.BACKENDS}}
    text = association.table(data)
    assert "miss_rate=0.5: association_recall 0.968 against 0.983" in text
    data["losses"] = []
    assert "at least as good as the EKF in every cell" in association.table(data)
