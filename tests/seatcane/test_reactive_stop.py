"""The reactive stop: someone steps in front of the walking user, whom the map does not
have; the session stops the user with the start/stop pattern, goes on once they have gone,
or plans round them when they stay — and the user's body never touches them."""

from __future__ import annotations

import numpy as np
import pytest

from navigation.config import ReactiveConfig
from navigation.reactive import blocking_points
from seatcane.config import SeatcaneConfig, load_config
from seatcane.runners.sim_session import run_simulated_session
from seatcane.session.messages import Message
from seatcane.sources.sim import STEPPED_IN_ID, SimEvents
from seatcane.speech import TextSpeaker
from seatcane_common.grid import CellState, GridMap


def _config(seed: int = 0) -> SeatcaneConfig:
    config = load_config(overrides={"venue": "room2", "seed": seed,
                                    "sim": {"camera": {"width": 424, "height": 240}}})
    return config.updated(session={**config.session.model_dump(), "speech": False})


def _touched_passer_by(run: object, part: str) -> int:
    contacts = run.report["contacts"]  # type: ignore[attr-defined]
    return sum(1 for c in contacts if c["object_id"] == STEPPED_IN_ID and c["part"] == part)


@pytest.mark.parametrize(("stays_s", "replans"), [(1.5, False), (8.0, True)])
def test_someone_stepping_in_front_stops_the_user(stays_s: float, replans: bool) -> None:
    speaker = TextSpeaker()
    run = run_simulated_session(_config(), speaker=speaker,
                                events=SimEvents(steps_in_front=(6.0, stays_s)))
    report = run.report
    assert report["reactive_stops"], "the user was not stopped"
    stepped_in_t = run.source.stepped_in_t
    assert stepped_in_t is not None
    # Stopped at the next frames (a frame is 0.1 s here; the user then reacts).
    assert 0.0 <= min(report["reactive_stops"]) - stepped_in_t < 0.35
    assert Message.OBSTACLE_AHEAD in speaker.said
    assert (Message.OBSTACLE_STAYS in speaker.said) is replans
    assert _touched_passer_by(run, "body") == 0
    assert report["reached"], report["final_state"]


def test_what_the_map_has_does_not_block_what_it_has_not_does() -> None:
    states = np.full((60, 60), CellState.FREE, dtype=np.int8)
    states[30:34, 40:44] = CellState.OCCUPIED     # a box the map has, 0.5 m ahead at x 2.0
    grid = GridMap(states, 0.05, (0.0, 0.0))
    config = ReactiveConfig()
    body = (1.5, 1.6, 0.0)    # facing +x, the box's near edge 0.5 m ahead
    rng = np.random.default_rng(3)
    box = np.column_stack([rng.uniform(2.0, 2.2, 200), rng.uniform(1.5, 1.7, 200),
                           rng.uniform(0.2, 0.8, 200)])
    assert blocking_points(box, 0.0, body, 0.35, grid, config) == 0
    # The same points where the map has floor: someone stepped in.
    assert blocking_points(box + np.array([0.0, 0.6, 0.0]), 0.0, (1.5, 2.2, 0.0), 0.35, grid,
                           config) == 200
    # Beside the corridor, behind the user, or on the floor: not in the way.
    assert blocking_points(box + np.array([0.0, 1.5, 0.0]), 0.0, body, 0.35, grid, config) == 0
    assert blocking_points(box - np.array([1.5, 0.0, 0.0]), 0.0, body, 0.35, grid, config) == 0
    floor = box * np.array([1, 1, 0]) + np.array([0.0, 0.6, 0.02])
    assert blocking_points(floor, 0.0, (1.5, 2.2, 0.0), 0.35, grid, config) == 0
