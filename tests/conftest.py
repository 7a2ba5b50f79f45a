"""Shared fixtures. Every random draw in the tests comes from an explicit seed."""

from __future__ import annotations

import os

# One OpenMP thread for Open3D, set before anything loads it. `make test` runs the suite on
# one pytest-xdist worker per core, and each worker's OpenMP threads would otherwise contend
# for the cores the other workers need. Results do not depend on it (test_place_recognition
# checks a registration in a process with one thread against one with the default).
os.environ.setdefault("OMP_NUM_THREADS", "1")

from pathlib import Path

import pytest

from sim.venues import Venue, load_venue

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


def shared_data(relative: str) -> Path:
    """A file of the shared real-data folder; fails (never skips) when it is absent."""
    path = SHARED_DATA / relative
    if not path.exists():
        pytest.fail(f"shared data file missing: {path} (see shared/data/MANIFEST.md)")
    return path


@pytest.fixture(scope="session")
def rooms() -> dict[str, Venue]:
    return {name: load_venue(name) for name in ("room1", "room2", "room3")}


# Property tests draw from a fixed seed, so a run in CI repeats a run on a laptop.
from hypothesis import settings  # noqa: E402

settings.register_profile("seatcane", derandomize=True, deadline=None)
settings.load_profile("seatcane")


def pytest_configure(config: pytest.Config) -> None:
    """OMPL's nanobind bindings report "leaked instances" at interpreter exit, after pytest's
    summary; silence standard error for that teardown only (see seatcane.cli.main). atexit
    runs after pytest has restored its captured descriptors and printed its summary."""
    import atexit

    from seatcane.cli import silence_exit_noise

    atexit.register(silence_exit_noise)
