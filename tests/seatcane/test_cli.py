"""The command line: listing, rendering, the demo, and clear errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from seatcane.cli import app
from seatcane.config import ConfigError, SeatcaneConfig, load_config, write_config

runner = CliRunner()


def _small(tmp_path: Path) -> str:
    """A configuration rendering 424×240: the CLI's plumbing is under test, not the mapping
    (the session tests run the full 848×480), and a quarter of the pixels is 4× faster."""
    path = tmp_path / "small.yaml"
    path.write_text("sim: {camera: {width: 424, height: 240}}\n")
    return str(path)


def test_sim_venues_lists_the_built_in_venues() -> None:
    result = runner.invoke(app, ["sim", "venues"])
    assert result.exit_code == 0, result.output
    for name in ("room1", "room2", "room3", "cafe", "floor"):
        assert name in result.output


def test_sim_render_writes_the_four_pngs(tmp_path: Path) -> None:
    result = runner.invoke(app, ["sim", "render", "--venue", "room2", "--out", str(tmp_path),
                                 "--seed", "3"])
    assert result.exit_code == 0, result.output
    color = cv2.imread(str(tmp_path / "color.png"), cv2.IMREAD_UNCHANGED)
    depth = cv2.imread(str(tmp_path / "depth.png"), cv2.IMREAD_UNCHANGED)
    instances = cv2.imread(str(tmp_path / "instances.png"), cv2.IMREAD_UNCHANGED)
    topdown = cv2.imread(str(tmp_path / "topdown.png"), cv2.IMREAD_UNCHANGED)
    assert color.shape == (480, 848, 3) and color.dtype == np.uint8
    assert depth.dtype == np.uint16 and depth.shape == (480, 848)
    valid = depth[depth > 0]
    assert valid.min() >= 400 and valid.max() <= 6000  # millimetres within the D455's range
    assert instances.dtype == np.uint16 and instances.max() >= 2  # both chairs or more
    assert topdown.ndim == 3 and topdown.shape[0] > topdown.shape[1]  # the room is 5.18 × 3.66
    assert "c1" in result.output


def test_render_of_a_file_written_by_someone_else(tmp_path: Path) -> None:
    from tests.sim.test_venues import DESIGN_EXAMPLE

    venue = tmp_path / "their_room.yaml"
    venue.write_text(DESIGN_EXAMPLE)
    result = runner.invoke(app, ["sim", "render", "--venue", str(venue), "--out",
                                 str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "topdown.png").exists()


def test_malformed_venue_exits_2_naming_the_key(tmp_path: Path) -> None:
    venue = tmp_path / "broken.yaml"
    venue.write_text("walls: [[0, 0], [4, 0], [4, 4], [0, 4]]\n"
                     "objects:\n  - {id: c1, class: chair, pose: [1, 1, 0], colour: red}\n"
                     "start: {pose: [3, 3, 0]}\n")
    result = runner.invoke(app, ["sim", "render", "--venue", str(venue), "--out",
                                 str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "broken.yaml:3" in result.output and "key 'colour'" in result.output
    assert "object 'c1'" in result.output
    missing = runner.invoke(app, ["sim", "render", "--venue", str(tmp_path / "nope.yaml"),
                                  "--out", str(tmp_path / "out")])
    assert missing.exit_code == 2 and "no such venue file" in missing.output


def test_console_script_exit_status_is_2_on_a_bad_venue(tmp_path: Path) -> None:
    venue = tmp_path / "bad.yaml"
    venue.write_text("walls: [[0, 0], [4, 0], [4, 4], [0, 4]]\nobjects: []\n")
    script = Path(sys.executable).with_name("seatcane")
    done = subprocess.run([str(script), "sim", "render", "--venue", str(venue), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "key 'start'" in done.stderr


def test_demo_runs_the_session_and_writes_the_report(tmp_path: Path) -> None:
    result = runner.invoke(app, ["demo", "--venue", "room1", "--no-speech", "--no-verbal",
                                 "--config", _small(tmp_path), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "guiding" in result.output and "arrived" in result.output
    assert "chair c1 chosen, the socially preferred seat; reached in" in result.output
    for name in ("run.json", "config.yaml", "trajectory.tum", "map.png"):
        assert (tmp_path / name).exists()
    saved = load_config(tmp_path / "config.yaml")
    assert saved.venue == "room1" and saved.session.verbal_overview is False
    # The whole configuration is saved, the simulator's and the SLAM backend's included.
    assert saved.sim["frame_rate_hz"] == 10.0 and saved.slam.keyframes.distance_m == 0.4


def test_demo_on_a_venue_file_written_to_the_design_format(tmp_path: Path) -> None:
    venue = tmp_path / "office.yaml"
    venue.write_text("name: office\nwalls: [[0, 0], [5, 0], [5, 4], [0, 4]]\n"
                     "objects:\n  - {id: c1, class: chair, pose: [4.3, 3.4, -2.4]}\n"
                     "  - {id: t1, class: dining table, pose: [2.5, 2.0, 0]}\n"
                     "start: {pose: [1.0, 1.0, 0.8]}\n")
    result = runner.invoke(app, ["demo", "--venue", str(venue), "--no-speech", "--config",
                                 _small(tmp_path), "--out", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    assert "office: chair c1 chosen" in result.output


def test_demo_runs_the_example_venue_of_the_design(tmp_path: Path) -> None:
    """The venue in DESIGN.md (written by its authors, not by us) runs end to end: its only
    free seat, c1 (c2 has a person on it, c3 a backpack), in a corner boxed in by its table,
    is chosen and reached."""
    design = (Path(__file__).resolve().parents[3] / "shared" / "DESIGN.md").read_text()
    venue = tmp_path / "design.yaml"
    venue.write_text(design.split("## Venue files")[1].split("```yaml")[1].split("```")[0])
    result = runner.invoke(app, ["demo", "--venue", str(venue), "--no-speech", "--config",
                                 _small(tmp_path), "--out", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "run" / "run.json").read_text())
    assert report["venue"] == "room2" and report["states"][0]["state"] == "scanning"
    assert report["goal"]["matched_object_id"] == "c1" and report["socially_preferred"]
    assert report["reached"]


def test_demo_with_a_broken_venue_exits_2(tmp_path: Path) -> None:
    venue = tmp_path / "broken.yaml"
    venue.write_text("name: broken\nwalls: [[0, 0], [5, 0]]\nobjects: []\n")
    result = runner.invoke(app, ["demo", "--venue", str(venue), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "broken.yaml" in result.output


def test_generate_writes_a_valid_venue(tmp_path: Path) -> None:
    out = tmp_path / "cafe.yaml"
    result = runner.invoke(app, ["sim", "generate", "cafe", "--out", str(out), "--size", "5",
                                 "--seed", "2"])
    assert result.exit_code == 0, result.output
    again = runner.invoke(app, ["sim", "render", "--venue", str(out), "--out",
                                str(tmp_path / "r")])
    assert again.exit_code == 0, again.output
    unknown = runner.invoke(app, ["sim", "generate", "mall", "--out", str(out)])
    assert unknown.exit_code == 2
    # The new families, with the ground-truth scorer's seat as the expected one.
    lounge = tmp_path / "lounge.yaml"
    made = runner.invoke(app, ["sim", "generate", "lounge", "--out", str(lounge), "--seed", "3"])
    assert made.exit_code == 0, made.output
    from sim.venues import load_venue

    assert load_venue(lounge).expected_preferred == ("couch_left",)


def test_config_round_trip_and_errors(tmp_path: Path) -> None:
    config = SeatcaneConfig()
    path = tmp_path / "config.yaml"
    write_config(config, path)
    assert load_config(path) == config
    path.write_text("sim: {camera: {width: -3}}\n")
    with pytest.raises(ConfigError, match="width"):
        load_config(path, simulated=True)
    path.write_text("sim: {camera: {colour: true}}\n")
    with pytest.raises(ConfigError, match="colour"):
        load_config(path, simulated=True)
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_config(tmp_path / "missing.yaml")


def test_movable_sigma_is_keyed_by_role_and_never_negative(tmp_path: Path) -> None:
    path = tmp_path / "config.yaml"
    # A class name where a role belongs would loosen nothing, silently.
    path.write_text("slam: {association: {movable_sigma_m: {person: 0.3}}}\n")
    with pytest.raises(ConfigError, match=r"keyed by role .* not person"):
        load_config(path)
    path.write_text("slam: {association: {movable_sigma_m: {human: -0.3}}}\n")
    with pytest.raises(ConfigError, match="greater than or equal to 0"):
        load_config(path)
    path.write_text("slam: {association: {movable_sigma_m: {human: 0.3}}}\n")
    assert load_config(path).slam.association.extra_sigma_m("human") == 0.3
    assert load_config(path).slam.association.extra_sigma_m("seat") == 0.0


def test_haptics_commands() -> None:
    listing = runner.invoke(app, ["haptics", "ports"])
    assert listing.exit_code == 0, listing.output
    result = runner.invoke(app, ["haptics", "test", "--port", "sim", "--hold", "0.2"])
    assert result.exit_code == 0, result.output
    assert "hard left" in result.output and "start sequence" in result.output
    assert "simulated motors after hard_left: left 255, right   0" in result.output
    assert "simulated motors after soft_right: left   0, right 128" in result.output
    missing = runner.invoke(app, ["haptics", "test", "--port", "/dev/no-such-port"])
    assert missing.exit_code == 2 and "cannot open haptic device" in missing.output


def test_slam_grid_writes_the_map_and_metrics(tmp_path: Path) -> None:
    import json

    from slam.grid.map_io import load_ros_map

    out = tmp_path / "metrics.json"
    result = runner.invoke(app, ["slam", "grid", "--venue", "room1", "--map-out",
                                 str(tmp_path / "map"), "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert set(data["grid"]) >= {"occupied_iou", "free_precision", "seen_fraction"}
    assert data["grid"]["occupied_iou"] >= 0.8 and data["grid"]["free_precision"] >= 0.99
    assert len(data["world_in_venue"]) == 3 and data["poses"] == "truth"
    grid = load_ros_map(tmp_path / "map" / "map.yaml")
    assert grid.occupied.any() and grid.free.any()
    assert (tmp_path / "map" / "map.png").exists()
    assert load_config(tmp_path / "map" / "config.yaml").grid.stride == 4   # the whole config
    bad = runner.invoke(app, ["slam", "grid", "--venue", "room1", "--poses", "guess"])
    assert bad.exit_code == 2


def test_nav_plan_cli(tmp_path: Path) -> None:
    import json

    out = tmp_path / "plan.json"
    png = tmp_path / "plan.png"
    result = runner.invoke(app, ["nav", "plan", "--venue", "room3", "--seat", "c3", "--json",
                                 str(out), "--png", str(png)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    # The default path keeps clear of what it passes and comes straight at the seat's open
    # side: up to 15 % longer than the shortest on this 2.2 m walk (bench_nav: 4–7 %).
    assert data["found"] and data["length_m"] <= 1.15 * data["shortest_m"]
    assert data["overview"].startswith("Chair found about")
    assert {"waypoints", "plan_ms"} <= set(data)
    assert cv2.imread(str(png)) is not None
    goal = runner.invoke(app, ["nav", "plan", "--venue", "room1", "--goal", "3.2,1.2"])
    assert goal.exit_code == 0 and "overview" in goal.output
    from sim.groundtruth import rasterize_venue
    from sim.venues import load_venue
    from slam.grid.map_io import save_ros_map

    save_ros_map(rasterize_venue(load_venue("room2")), tmp_path / "map")
    on_map = runner.invoke(app, ["nav", "plan", "--map", str(tmp_path / "map" / "map.yaml"),
                                 "--start", "1.83,0.55,1.57", "--goal", "0.9,4.3"])
    assert on_map.exit_code == 0, on_map.output
    assert runner.invoke(app, ["nav", "plan", "--venue", "room1"]).exit_code == 2
    assert runner.invoke(app, ["nav", "plan", "--venue", "room1", "--seat", "zz"]).exit_code == 2
    assert runner.invoke(app, ["nav", "plan", "--venue", "room1", "--goal", "1"]).exit_code == 2


def test_social_score_cli(tmp_path: Path) -> None:
    import json

    out = tmp_path / "score.json"
    result = runner.invoke(app, ["social", "score", "--venue", "room3", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "chosen: c3" in result.output and "taken: a person sits on it" in result.output
    data = json.loads(out.read_text())
    assert data["chosen"] == "c3"
    assert {"id", "score", "anchor", "proximity", "available"} <= set(data["ranking"][0])
    moved = runner.invoke(app, ["social", "score", "--venue", "room2", "--user", "1.8,0.6,1.57"])
    assert moved.exit_code == 0 and "chosen: c1" in moved.output
    assert runner.invoke(app, ["social", "score", "--venue", "room2", "--user", "x"]).exit_code \
        == 2


def test_detect_cli(tmp_path: Path) -> None:
    import json

    from tests.conftest import shared_data

    office = shared_data("detector/images/tum_office_chairs.png")
    person = shared_data("detector/images/darknet_person.jpg")
    out = tmp_path / "detections.json"
    result = runner.invoke(app, ["detect", str(office), str(person), "--model",
                                 str(shared_data("detector/yolox_nano.onnx")), "--names",
                                 str(shared_data("detector/coco80.names")), "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert [entry["image"] for entry in data] == [str(office), str(person)]
    kept = [[d for d in entry["detections"] if "dropped" not in d] for entry in data]
    assert sum(d["class"] == "chair" for d in kept[0]) == 2
    assert any(d["class"] == "person" and len(d["box"]) == 4 and d["mask"] == "segmenter"
               for d in kept[1])
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"not an image")
    assert runner.invoke(app, ["detect", str(bad), "--model",
                               str(shared_data("detector/yolox_nano.onnx"))]).exit_code == 2
    missing = runner.invoke(app, ["detect", str(office), "--model", str(tmp_path / "no.onnx")])
    assert missing.exit_code == 2 and "model file not found" in missing.output


def test_detect_cli_places_detections_with_depth(tmp_path: Path) -> None:
    import json

    import cv2
    import numpy as np

    from tests.conftest import shared_data

    folder = shared_data("rgbd/slambook_joinmap")
    out, drawn = tmp_path / "d.json", tmp_path / "drawn"
    args = ["detect", str(folder / "color/5.png"), str(folder / "color/1.png"),
            "--depth", str(folder / "depth/5.pgm"), "--depth", str(folder / "depth/1.pgm"),
            "--depth-scale", "1000", "--intrinsics", "518,519,325.5,253.5",
            "--json", str(out), "--png", str(drawn)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    [frame5, _] = json.loads(out.read_text())
    # The armchair of frame 5: its back at 2.65 m (the wall behind it, in its box, at 4.3 m).
    armchair = max((d for d in frame5["detections"] if d["class"] == "chair"),
                   key=lambda d: d["score"])
    assert 2.5 <= armchair["position_m"][2] <= 3.0 and armchair["mask"] == "segmenter"
    assert armchair["mask_pixels"] > 10000
    assert any(d.get("dropped") for d in frame5["detections"])   # the couch's "chair" box
    assert sorted(p.name for p in drawn.iterdir()) == ["1.png", "5.png"]
    # Bad input: a depth image of another size, too few depth files, no intrinsics, a
    # segmenter that is not a model; an all-zero depth image is counted drops, not a crash.
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((240, 320), dtype=np.uint16))
    wrong = runner.invoke(app, ["detect", str(folder / "color/5.png"), "--depth", str(small),
                                "--intrinsics", "518,519,325.5,253.5"])
    assert wrong.exit_code == 2 and "must be registered" in wrong.output
    few = runner.invoke(app, args[:5] + args[9:11])
    assert few.exit_code == 2 and "one depth image per colour image" in few.output
    no_intrinsics = runner.invoke(app, args[:7])
    assert no_intrinsics.exit_code == 2 and "needs --intrinsics" in no_intrinsics.output
    nan = runner.invoke(app, [args[0], args[1], *args[3:5], "--intrinsics",
                              "nan,519,325.5,253.5"])
    assert nan.exit_code == 2 and "fx,fy,cx,cy" in nan.output
    eight_bit = tmp_path / "eight.png"
    cv2.imwrite(str(eight_bit), np.zeros((480, 640), dtype=np.uint8))
    shallow = runner.invoke(app, [args[0], args[1], "--depth", str(eight_bit), *args[9:11]])
    assert shallow.exit_code == 2 and "8-bit" in shallow.output
    not_model = tmp_path / "model.tflite"
    not_model.write_bytes(b"not a model")
    broken = runner.invoke(app, ["detect", str(folder / "color/5.png"), "--segmenter",
                                 str(not_model)])
    assert broken.exit_code == 2 and "not a TFLite model" in broken.output
    zeros = tmp_path / "zeros.png"
    cv2.imwrite(str(zeros), np.zeros((480, 640), dtype=np.uint16))
    empty = runner.invoke(app, ["detect", str(folder / "color/5.png"), "--depth", str(zeros),
                                "--intrinsics", "518,519,325.5,253.5", "--json", str(out)])
    assert empty.exit_code == 0, empty.output
    rows = json.loads(out.read_text())[0]["detections"]
    assert rows and all("dropped" in d for d in rows)


def test_models_cli_lists_where_each_model_is(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "coco80.names").write_text("person\n")
    monkeypatch.setenv("SEATCANE_MODELS", str(mine))
    result = runner.invoke(app, ["models"])
    assert result.exit_code == 0, result.output
    line = next(row for row in result.output.splitlines() if row.startswith("coco80.names"))
    assert str(mine) in line and "$SEATCANE_MODELS" in line
    assert "development data" in next(row for row in result.output.splitlines()
                                      if row.startswith("yolox_nano.onnx"))
    # A configured segmenter stands for the file of the configured width.
    mine_model = tmp_path / "seg.tflite"
    mine_model.write_bytes(b"x")
    config = tmp_path / "c.yaml"
    config.write_text(f"semantics:\n  segmenter:\n    width: half\n"
                      f"    model_path: {mine_model}\n")
    shown = runner.invoke(app, ["models", "--config", str(config)])
    assert shown.exit_code == 0, shown.output
    half = next(row for row in shown.output.splitlines()
                if row.startswith("deeplabv3_mnv2_dm05_pascal_quant.tflite"))
    assert str(mine_model) in half and "configuration" in half
    assert "half width" in shown.output


def test_dataset_cli(tmp_path: Path) -> None:
    from slam.datasets.loaders import load_landmark_dataset

    missing = runner.invoke(app, ["slam", "dataset", str(tmp_path / "none.txt")])
    assert missing.exit_code == 2 and "cannot read dataset" in missing.output
    small = tmp_path / "small.txt"
    lines = [f"ODOMETRY {i} {i + 1} 0.5 0 0.05 1e-4 0 0 1e-4 0 1e-4" for i in range(20)]
    lines += [f"LANDMARK {i} 100 {3.0 - 0.4 * i} 1.0 0.01 0 0.01" for i in range(0, 8, 2)]
    small.write_text("\n".join(lines) + "\n")
    out = tmp_path / "r.json"
    result = runner.invoke(app, ["slam", "dataset", str(small), "--strip-associations",
                                 "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "adjusted_rand_index" in out.read_text()
    assert load_landmark_dataset(small).poses == 21
