"""The runs on simulated venues: one walk per seed whichever command asks for it, and a run
reproduced from the configuration it saved."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from seatcane.cli import app
from seatcane.config import load_config
from seatcane.runners.grid_scan import PoseSource, run_grid_scan
from seatcane.runners.sim_session import run_simulated_session
from seatcane.runners.slam_walk import run_slam
from seatcane.speech import TextSpeaker
from sim.venues import load_venue

# A quarter of the pixels: the walk's identity does not depend on the image size, and a
# quarter renders four times faster.
SMALL = {"sim": {"camera": {"width": 424, "height": 240}}}
# Two seconds of frames, all of them scan (the scan takes over 13 s).
FRAMES = 20


def test_slam_run_slam_grid_and_the_demo_see_the_same_walk(tmp_path: Path) -> None:
    """The same venue, seed and configuration give the same true poses and the same
    odometry, frame for frame — the seed is split in one place (``sim.walk``)."""
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump({**SMALL, "seed": 3, "venue": "room3",
                                    "session": {"speech": False}}))
    config = load_config(path, simulated=True)
    venue = load_venue("room3")
    slam = run_slam(venue, config).walk_poses
    grid = run_grid_scan(venue, config, poses=PoseSource.ODOMETRY).walk_poses
    demo = run_simulated_session(config, speaker=TextSpeaker()).source.walk_poses
    assert len(slam) > FRAMES and len(grid) > FRAMES and len(demo) > FRAMES
    # Exactly equal: one generator per stream, drawn in one order, the same frame times.
    assert slam[:FRAMES] == grid[:FRAMES] == demo[:FRAMES]
    (t0, truth0, odometry0), (t1, truth1, odometry1) = slam[0], slam[FRAMES - 1]
    assert t0 == 0.0 and t1 == pytest.approx((FRAMES - 1) / 10.0)   # 10 frames a second
    assert truth1 != truth0 and odometry1 != odometry0              # the walk moves
    # Another seed is another walk.
    other = load_config(path, {"seed": 4}, simulated=True)
    assert run_grid_scan(venue, other).walk_poses[:FRAMES] != grid[:FRAMES]


def test_a_saved_configuration_reproduces_the_run(tmp_path: Path) -> None:
    """``seatcane demo --config runs/demo/config.yaml`` decides as the run that saved it:
    the configuration holds every setting (the SLAM backend's included) and planning is
    bounded by iterations."""
    runner = CliRunner()
    first, again = tmp_path / "first", tmp_path / "again"
    given = tmp_path / "given.yaml"
    given.write_text(yaml.safe_dump({**SMALL, "slam": {"keyframes": {"distance_m": 0.3}}}))
    result = runner.invoke(app, ["demo", "--venue", "room2", "--seed", "5", "--no-speech",
                                 "--config", str(given), "--out", str(first)])
    assert result.exit_code == 0, result.output
    saved = yaml.safe_load((first / "config.yaml").read_text())
    assert saved["venue"] == "room2" and saved["seed"] == 5
    assert saved["slam"]["keyframes"]["distance_m"] == 0.3     # the SLAM section, as given
    assert set(saved["slam"]) >= {"odometry", "keyframes", "association", "loop_closure",
                                  "place_recognition"}
    assert saved["sim"]["camera"]["width"] == 424 and saved["sim"]["frame_rate_hz"] == 10.0
    assert saved["navigation"]["max_iterations"] is not None
    result = runner.invoke(app, ["demo", "--config", str(first / "config.yaml"),
                                 "--no-speech", "--out", str(again)])
    assert result.exit_code == 0, result.output
    before = json.loads((first / "run.json").read_text())
    after = json.loads((again / "run.json").read_text())
    assert before["goal"] is not None and before["states"][-1]["state"] == "arrived"
    for report in (before, after):
        report.pop("timing_ms")          # the machine's, not the run's
    assert after == before
    assert yaml.safe_load((again / "config.yaml").read_text()) == saved


def test_a_broken_simulator_setting_names_the_file(tmp_path: Path) -> None:
    broken = tmp_path / "broken.yaml"
    broken.write_text("sim: {frame_rate_hz: 0}\n")
    result = CliRunner().invoke(app, ["slam", "run", "--venue", "room1", "--config",
                                      str(broken)])
    assert result.exit_code == 2
    assert "broken.yaml" in result.output and "frame_rate_hz" in result.output


def test_slam_run_writes_its_map_and_its_configuration(tmp_path: Path) -> None:
    given = tmp_path / "given.yaml"
    given.write_text(yaml.safe_dump({**SMALL, "slam": {"association": {"gate_chi2": 12.0}}}))
    out = tmp_path / "map"
    result = CliRunner().invoke(app, ["slam", "run", "--venue", "room1", "--seed", "2",
                                      "--config", str(given), "--out", str(out), "--json",
                                      str(tmp_path / "run.json")])
    assert result.exit_code == 0, result.output
    assert "ate_rmse_m (EKF: odometry)" in result.output
    for name in ("trajectory.tum", "landmarks.json", "graph.g2o", "config.yaml"):
        assert (out / name).exists(), name
    saved = load_config(out / "config.yaml")
    assert saved.seed == 2 and saved.slam.association.gate_chi2 == 12.0
    assert saved.sim["camera"]["width"] == 424
    figures = json.loads((tmp_path / "run.json").read_text())
    assert figures["odometry_ate_rmse_m"] == figures["baseline_ekf"]["ate_rmse_m"]
