"""The live source's clear errors (no package, no camera) and its levelling from gravity.
The camera itself is a hardware edge: a stand-in ``pyrealsense2`` with no device."""

from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest
from typer.testing import CliRunner

from seatcane.cli import app
from seatcane.config import SeatcaneConfig
from seatcane.sources.realsense import CameraError, RealSenseSource, levelling_pose


def test_without_pyrealsense2_live_says_what_to_install(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)   # import fails
    result = CliRunner().invoke(app, ["live"])
    assert result.exit_code == 2
    assert "pip install 'seatcane[realsense]'" in result.output


def test_no_camera_connected_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = types.ModuleType("pyrealsense2")
    fake.context = lambda: types.SimpleNamespace(query_devices=lambda: [])  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "pyrealsense2", fake)
    with pytest.raises(CameraError, match="no RealSense camera is connected"):
        RealSenseSource(SeatcaneConfig())
    result = CliRunner().invoke(app, ["live"])
    assert result.exit_code == 2 and "no RealSense camera" in result.output


def test_the_first_pose_is_levelled_from_gravity() -> None:
    # The camera pitched 25° down (optical: x right, y down, z forward); at rest the
    # accelerometer reads the specific force, 9.81 m/s² up: along −y, and against the
    # optical axis that now points below the horizon.
    pitch = math.radians(25.0)
    accel = 9.81 * np.array([0.0, -math.cos(pitch), -math.sin(pitch)])
    pose = levelling_pose(accel, 0.85)
    rotation = pose[:3, :3]
    assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.allclose(rotation @ (accel / 9.81), [0.0, 0.0, 1.0], atol=1e-12)  # up is up
    forward = rotation @ np.array([0.0, 0.0, 1.0])     # the optical axis, in the world
    assert forward[1] == pytest.approx(0.0, abs=1e-12) and forward[0] > 0
    assert math.degrees(math.atan2(-forward[2], forward[0])) == pytest.approx(25.0)
    assert pose[2, 3] == pytest.approx(0.85)
    with pytest.raises(CameraError, match="not at rest"):
        levelling_pose(np.array([0.0, 0.0, 0.0]), 0.85)
