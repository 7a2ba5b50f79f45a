"""Render a venue to image files: what ``seatcane sim render`` writes."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from seatcane_common.cane import CaneGeometry
from sim.camera import CameraImage, SimCamera
from sim.config import CameraConfig
from sim.errors import SimError
from sim.kinematics import CaneMount
from sim.scene import LABELS, VenueScene
from sim.topdown import draw_plan
from sim.venues.model import Venue

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RenderSummary:
    """What one rendered frame shows."""

    venue: str
    out_dir: Path
    files: tuple[Path, ...]
    visible: dict[str, int]           # object id → pixels
    valid_depth_fraction: float
    camera_pose: tuple[float, float, float]


def render_venue(venue: Venue, out_dir: Path, *, seed: int = 0,
                 camera: CameraConfig | None = None, cane: CaneGeometry | None = None
                 ) -> tuple[RenderSummary, CameraImage]:
    """Render the view from the venue's start pose and write the four PNGs.

    ``color.png`` (RGB), ``depth.png`` (16-bit, millimetres, 0 = no depth), ``instances.png``
    (16-bit, 0 = no object, k = the k-th object of the venue; ``instances.json`` names them),
    ``topdown.png`` (the plan with the start pose and the expected seat).
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SimError(f"cannot create output folder {out_dir}: {exc}") from exc
    rng = np.random.default_rng(seed)
    scene = VenueScene(venue)
    sim_camera = SimCamera(scene, camera or CameraConfig(render_color=True), rng)
    mount = CaneMount(cane)
    image = sim_camera.render(mount.camera_pose(venue.start.pose))
    files = []
    depth_mm = np.round(image.depth * 1000.0).astype(np.uint16)
    instances = (image.instance + 1).astype(np.uint16)
    plan = draw_plan(venue)
    outputs: dict[str, np.ndarray] = {"depth.png": depth_mm, "instances.png": instances,
                                      "topdown.png": plan}
    if image.color is not None:
        outputs["color.png"] = image.color[:, :, ::-1]
    for name, data in outputs.items():
        path = out_dir / name
        if not cv2.imwrite(str(path), data):
            raise SimError(f"cannot write {path}")
        files.append(path)
    legend = {
        "0": None,
        **{str(i + 1): {"id": obj.id, "class": obj.cls} for i, obj in enumerate(venue.objects)},
    }
    meta = {
        "venue": venue.name,
        "seed": seed,
        "instances": legend,
        "labels": list(LABELS),
        "intrinsics": {
            "width": image.intrinsics.width, "height": image.intrinsics.height,
            "fx": image.intrinsics.fx, "fy": image.intrinsics.fy,
            "ppx": image.intrinsics.ppx, "ppy": image.intrinsics.ppy,
        },
        "depth_scale_m": 0.001,
        "T_venue_camera": image.T_venue_camera.tolist(),
    }
    meta_path = out_dir / "instances.json"
    meta_path.write_text(json.dumps(meta, indent=2))
    files.append(meta_path)
    summary = RenderSummary(
        venue=venue.name,
        out_dir=out_dir,
        files=tuple(files),
        visible=image.visible_objects(),
        valid_depth_fraction=float(np.count_nonzero(image.depth) / image.depth.size),
        camera_pose=venue.start.pose,
    )
    logger.info("rendered %s to %s", venue.name, out_dir)
    return summary, image
