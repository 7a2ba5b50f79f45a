"""Where the session's frames come from: one protocol, and a registry by name.

A source is named by a spec, ``NAME`` or ``NAME:ARGUMENT``: ``sim:VENUE`` (the simulator;
the venue by name, generator spec or file), ``realsense[:SERIAL]`` (a D4xx on the cane),
``recording:DIR`` (a session recording played back), ``tum:DIR`` (a TUM RGB-D folder),
``bag:FILE`` (a RealSense recording, .db3 or .bag, played back by librealsense).
Each opener is imported only when its source is opened, so a live run loads no simulator
and ``import seatcane.sources`` loads nothing heavy; ``register_source`` adds one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from seatcane_common.errors import SeatcaneError

if TYPE_CHECKING:
    from seatcane.config import SeatcaneConfig
    from seatcane.session.state import SessionFrame, SessionOutput
    from seatcane_common.pinhole import PinholeLike


class SourceError(SeatcaneError):
    """A source that cannot be opened or read (a bad spec, a missing folder or camera)."""


class FrameSource(Protocol):
    """What the loop reads frames from and plays outputs to."""

    @property
    def intrinsics(self) -> PinholeLike: ...

    def frame(self) -> SessionFrame | None:
        """The next frame, or None when the source has no more (a recording's end)."""

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None:
        """The session's output for the last frame (a simulated user walks by it; a real
        user feels the handle, so a live source does nothing)."""

    def close(self) -> None: ...


# name → opener(argument, config); an opener is given as "module:function" and imported on use.
SourceOpener = Callable[[str | None, "SeatcaneConfig"], FrameSource]
_SOURCES: dict[str, str | SourceOpener] = {
    "sim": "seatcane.sources.sim:open_sim",
    "realsense": "seatcane.sources.realsense:open_realsense",
    "recording": "seatcane.sources.recording:open_recording",
    "tum": "seatcane.sources.tum:open_tum",
    "bag": "seatcane.sources.realsense:open_bag",
}


def source_names() -> list[str]:
    return sorted(_SOURCES)


def register_source(name: str, opener: str | SourceOpener) -> None:
    """Add (or replace) a source: a callable, or a "module:function" imported on use."""
    _SOURCES[name] = opener


def parse_spec(spec: str) -> tuple[str, str | None]:
    """``NAME[:ARGUMENT]`` → (name, argument or None); an unknown name is a clear error."""
    name, _, argument = spec.partition(":")
    if name not in _SOURCES:
        raise SourceError(f"unknown source {name!r} in {spec!r} (known: "
                          f"{', '.join(source_names())}; e.g. sim:room2, tum:DIR)")
    return name, argument or None


def open_source(spec: str, config: SeatcaneConfig) -> FrameSource:
    """The source a spec names, opened with the run's configuration."""
    name, argument = parse_spec(spec)
    opener = _SOURCES[name]
    if isinstance(opener, str):
        module, _, function = opener.partition(":")
        opener = getattr(importlib.import_module(module), function)
        _SOURCES[name] = opener
    return opener(argument, config)


__all__ = ["FrameSource", "SourceError", "open_source", "parse_spec", "register_source",
           "source_names"]
