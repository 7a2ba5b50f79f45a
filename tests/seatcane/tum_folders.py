"""Small TUM folders for the tests, cut from the real scan (the first frames of its tail)."""

from __future__ import annotations

import shutil
from pathlib import Path

from tests.conftest import shared_data

TAIL = "rgbd/tum_fr1_rpy_tail"


def tum_subset(target: Path, frames: int, *, association: bool = True) -> Path:
    """The tail's first ``frames`` pairs with its motion capture and accelerometer, listed
    by an association file (or by rgb.txt and depth.txt alone)."""
    source = shared_data(TAIL)
    pairs = [line.split() for line in (source / "rgbd_assoc.txt").read_text().splitlines()
             if line.strip()][:frames]
    (target / "rgb").mkdir(parents=True)
    (target / "depth").mkdir()
    for _, rgb, _, depth in pairs:
        shutil.copy(source / rgb, target / rgb)
        shutil.copy(source / depth, target / depth)
    for name in ("groundtruth.txt", "accelerometer.txt"):
        shutil.copy(source / name, target / name)
    if association:
        (target / "rgbd_assoc.txt").write_text("".join(" ".join(p) + "\n" for p in pairs))
    (target / "rgb.txt").write_text("".join(f"{p[0]} {p[1]}\n" for p in pairs))
    (target / "depth.txt").write_text("".join(f"{p[2]} {p[3]}\n" for p in pairs))
    return target
