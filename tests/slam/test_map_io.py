"""ROS map_server files: lossless round trip, map_server's keys, a real building map, errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from seatcane_common.grid import CellState, GridMap
from slam.errors import MapFileError
from slam.grid.map_io import load_ros_map, save_png, save_ros_map
from tests.conftest import shared_data


def _random_grid(seed: int) -> GridMap:
    rng = np.random.default_rng(seed)
    states = rng.choice(np.array([-1, 0, 1], dtype=np.int8), size=(37, 53))
    return GridMap(states, 0.05, (-1.25, 3.5))


def test_round_trip_is_lossless(tmp_path: Path) -> None:
    for seed in range(3):
        grid = _random_grid(seed)
        image, meta = save_ros_map(grid, tmp_path / str(seed))
        back = load_ros_map(meta)
        np.testing.assert_array_equal(back.states, grid.states)
        assert back.resolution == grid.resolution and back.origin == grid.origin
        assert image.suffix == ".pgm"


def test_yaml_has_map_servers_keys_and_north_up_pgm(tmp_path: Path) -> None:
    states = np.zeros((4, 5), dtype=np.int8)
    states[0, 0] = CellState.OCCUPIED   # south-west corner
    states[3, 4] = CellState.UNKNOWN    # north-east corner
    image_path, yaml_path = save_ros_map(GridMap(states, 0.1, (2.0, -1.0)), tmp_path)
    meta = yaml.safe_load(yaml_path.read_text())
    assert set(meta) == {"image", "mode", "resolution", "origin", "negate", "occupied_thresh",
                         "free_thresh"}
    assert meta["image"] == image_path.name and meta["origin"] == [2.0, -1.0, 0.0]
    assert image_path.read_bytes().startswith(b"P5")
    pixels = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
    assert pixels[-1, 0] == 0 and pixels[0, -1] == 205 and pixels[1, 1] == 254
    png = save_png(GridMap(states, 0.1, (0.0, 0.0)), tmp_path / "map.png", scale=2)
    assert cv2.imread(str(png)).shape[:2] == (8, 10)


def test_real_building_map_loads_with_map_servers_thresholds() -> None:
    path = shared_data("maps/willow_turtlebot/willow-2010-02-18-0.10.yaml")
    grid = load_ros_map(path)
    pixels = cv2.imread(str(path.with_suffix(".pgm")), cv2.IMREAD_GRAYSCALE)
    occupancy = 1.0 - pixels / 255.0
    assert grid.shape == (608, 566) and grid.resolution == pytest.approx(0.1)
    # map_server's trinary rule: occupied above 0.65, free below 0.196, unknown between.
    assert grid.occupied.sum() == (occupancy > 0.65).sum()
    assert grid.free.sum() == (occupancy < 0.196).sum()
    assert grid.unknown.sum() == grid.states.size - grid.occupied.sum() - grid.free.sum()
    np.testing.assert_array_equal(grid.occupied[::-1], occupancy > 0.65)  # row 0 = south


@pytest.mark.parametrize(("text", "message"), [
    ("image: map.pgm\nresolution: 0.05\n", "origin"),
    ("image: map.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution"),
    ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "rotated"),
    ("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "cannot read"),
    ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: raw\n", "mode"),
    ("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n", "thresh"),
    ("- not a mapping\n", "mapping"),
])
def test_bad_map_files(tmp_path: Path, text: str, message: str) -> None:
    save_ros_map(_random_grid(0), tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(MapFileError, match=message):
        load_ros_map(bad)
    with pytest.raises(MapFileError, match="no such map file"):
        load_ros_map(tmp_path / "nothing.yaml")
