"""Occupancy maps on disk: ROS ``map_server`` format (PGM + YAML) and PNG for reports.

The YAML carries map_server's keys (``image``, ``mode``, ``resolution``, ``origin``,
``negate``, ``occupied_thresh``, ``free_thresh``), so the map opens in the ROS tools users have.
The PGM is written trinary: 254 free, 0 occupied, 205 unknown, north up (row 0 is the largest
y), which map_server reads back to exactly the three states.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from seatcane_common.grid import CellState, GridMap
from slam.errors import MapFileError

FREE_VALUE = 254
OCCUPIED_VALUE = 0
UNKNOWN_VALUE = 205
OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196


def save_ros_map(grid: GridMap, directory: Path, name: str = "map") -> tuple[Path, Path]:
    """Write ``name.pgm`` and ``name.yaml``; return their paths."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MapFileError(f"cannot create {directory}: {exc}") from exc
    image_path = directory / f"{name}.pgm"
    yaml_path = directory / f"{name}.yaml"
    image = grid.to_image()  # 254 free, 0 occupied, 205 unknown, north up
    if not cv2.imwrite(str(image_path), image):
        raise MapFileError(f"cannot write {image_path}")
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(grid.origin[0]), float(grid.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": OCCUPIED_THRESH,
        "free_thresh": FREE_THRESH,
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return image_path, yaml_path


def save_png(grid: GridMap, path: Path, scale: int = 4) -> Path:
    """The map as a PNG, each cell ``scale`` pixels wide, north up."""
    image = cv2.resize(grid.to_image(), None, fx=scale, fy=scale,
                       interpolation=cv2.INTER_NEAREST)
    if not cv2.imwrite(str(path), image):
        raise MapFileError(f"cannot write {path}")
    return path


def load_ros_map(yaml_path: Path | str) -> GridMap:
    """Read a map_server map (PGM/PNG + YAML) into a :class:`GridMap`."""
    yaml_path = Path(yaml_path)
    try:
        meta: Any = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MapFileError(f"{yaml_path}: no such map file") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise MapFileError(f"{yaml_path}: cannot read map YAML: {exc}") from exc
    if not isinstance(meta, dict):
        raise MapFileError(f"{yaml_path}: a map YAML must be a mapping")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise MapFileError(f"{yaml_path}: missing key '{key}'")
    try:
        resolution = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        negate = int(meta.get("negate", 0))
        occupied_thresh = float(meta.get("occupied_thresh", OCCUPIED_THRESH))
        free_thresh = float(meta.get("free_thresh", FREE_THRESH))
    except (TypeError, ValueError) as exc:
        raise MapFileError(f"{yaml_path}: bad value: {exc}") from exc
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise MapFileError(f"{yaml_path}: key 'origin' must be [x, y, yaw]")
    if abs(origin[2]) > 1e-9:
        raise MapFileError(f"{yaml_path}: key 'origin': a rotated map (yaw {origin[2]}) is "
                           "not supported")
    if not (resolution > 0 and math.isfinite(resolution)):
        raise MapFileError(f"{yaml_path}: key 'resolution' must be positive")
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise MapFileError(f"{yaml_path}: need 0 ≤ free_thresh < occupied_thresh ≤ 1")
    mode = str(meta.get("mode", "trinary"))
    if mode not in ("trinary", "scale"):
        raise MapFileError(f"{yaml_path}: key 'mode': {mode!r} is not supported "
                           "(trinary or scale)")
    image_path = (yaml_path.parent / str(meta["image"])).resolve()
    image = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise MapFileError(f"{yaml_path}: key 'image': cannot read {image_path}")
    value = image.astype(np.float64) / 255.0
    occupancy = value if negate else 1.0 - value
    states = np.full(image.shape, CellState.UNKNOWN, dtype=np.int8)
    states[occupancy > occupied_thresh] = CellState.OCCUPIED
    states[occupancy < free_thresh] = CellState.FREE
    return GridMap(states[::-1].copy(), resolution, (origin[0], origin[1]))
