"""The live viewer: meshcat bound to loopback only, and a scene Chromium actually draws."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import psutil
import pytest

from seatcane.config import load_config
from seatcane.runners.sim_session import run_simulated_session
from seatcane.session import Session
from seatcane.speech import TextSpeaker
from seatcane.viewer import Viewer


@pytest.fixture(scope="module")
def session() -> Session:
    config = load_config(overrides={"venue": "room1", "seed": 0})
    config = config.model_copy(update={"session": config.session.model_copy(
        update={"speech": False})})
    return run_simulated_session(config, speaker=TextSpeaker()).session


@pytest.fixture
def viewer() -> Iterator[Viewer]:
    opened = Viewer()
    try:
        yield opened
    finally:
        opened.close()


def test_the_viewer_listens_on_loopback_only(viewer: Viewer) -> None:
    listening = [c for c in psutil.Process(viewer.pid).net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN]
    # The web server (HTTP + websocket) and ZeroMQ: both there, both on 127.0.0.1.
    assert len(listening) >= 2
    assert {c.laddr.ip for c in listening} == {"127.0.0.1"}
    assert viewer.web_url.startswith("http://127.0.0.1:")


def test_chromium_draws_the_scene(viewer: Viewer, session: Session, tmp_path: Path) -> None:
    chromium = shutil.which("chromium")
    assert chromium is not None, "Debian's chromium is needed (make viewer-deps installs it)"
    viewer.draw(session)
    centre = session.user_pose()
    viewer.top_down((centre[0], centre[1]))
    shot = tmp_path / "viewer.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                        "--disable-background-networking", "--disable-component-update",
                        "--disable-sync", "--no-first-run", "--disable-dev-shm-usage",
                        f"--user-data-dir={profile}", "--window-size=1000,700",
                        "--virtual-time-budget=5000", f"--screenshot={shot}", viewer.web_url],
                       check=True, capture_output=True, timeout=120)
    image = cv2.imread(str(shot))
    assert image is not None
    rgb = image[:, :, ::-1].reshape(-1, 3).astype(int)
    # Not a blank canvas: the grid's free cells (dark purple) and the map's other layers.
    purple = np.all(np.abs(rgb - np.array([60, 20, 70])) < 40, axis=1).mean()
    assert purple > 0.01, f"free floor covers {purple:.1%} of the screenshot"
    assert len(np.unique(rgb // 16, axis=0)) > 20


def test_the_viewer_explains_the_choice_as_run_json_does(session: Session) -> None:
    """The panel beside the map: run.json's explanation and ranking, readable from above
    (drawn upside down, since the floor texture's first row lies at the map's south edge)."""
    from seatcane.run import choice_report
    from seatcane.viewer import PANEL_PX, choice_panel_image

    choice = choice_report(session)
    assert choice["ranking"] and choice["explanation"]
    image = choice_panel_image(choice)
    assert image.shape == (PANEL_PX[1], PANEL_PX[0], 3)
    text = np.all(image > 200, axis=2)
    rows = np.flatnonzero(text.any(axis=1))
    # The first line (the sentence) at the image's bottom, one row per seat above it.
    assert rows.max() > PANEL_PX[1] - 60
    lines = 1 + (rows[:-1] - rows[1:] < -8).sum()
    assert lines >= 2 + len(choice["ranking"][:12])
    # A choice with nothing scored still draws its sentence.
    empty = choice_panel_image({"ranking": [], "explanation": "No seat was scored."})
    assert np.all(empty > 200, axis=2).any()
