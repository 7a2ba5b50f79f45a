"""The session — the product's loop — in small parts: its inputs, outputs and states
(``state``), the map it builds (``perception``), how it plans to a seat (``planning``), what
ends guidance (``monitors``), what it says (``messages``) and the state machine itself
(``session``). It imports no simulator and no runner: a live camera needs neither."""

from seatcane.session.session import Session, SessionError, map_objects
from seatcane.session.state import (
    FINAL_STATES,
    Goal,
    SessionFrame,
    SessionLog,
    SessionOutput,
    SessionState,
)

__all__ = ["FINAL_STATES", "Goal", "Session", "SessionError", "SessionFrame", "SessionLog",
           "SessionOutput", "SessionState", "map_objects"]
