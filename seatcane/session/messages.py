"""Every sentence the session says (beside the verbal overview, which navigation words):
one place to read, translate or test them."""

from __future__ import annotations

from enum import StrEnum


class Message(StrEnum):
    TRACKING_LOST = "Tracking lost. Stop, please, and scan the room again."
    HANDLE_DISCONNECTED = "The handle is disconnected. Guidance is paused; please stand still."
    HANDLE_BACK = "The handle is back. Guidance resumes."
    NO_SEAT = "No free seat found. Turn slowly in place to scan again."
    NO_PATH = ("Seats were found, but no free path to any of them. Turn slowly in place to "
               "scan again.")
    WALK_TIMED_OUT = "Guidance stopped: the walk took too long. Please ask for help."
    ARRIVED = "You have reached the seat."
    SEAT_TAKEN_NONE_LEFT = "Someone sat down on the seat, and no other free seat is known."
    SEAT_TAKEN_NEXT = "Someone sat down on the seat. Going to the next best seat."
    BETTER_SEAT = "A better seat has come into view. Going there instead."
    LOOKING_FURTHER = "No good seat in view; walking further to look."
    LOOKING_FURTHER_UNSEEN = "Much of the room is not yet seen; walking further to look."
    LOOK_AROUND = "Turn slowly in place, as the handle leads, to look around."
    OBSTACLE_AHEAD = "Stop: something is in the way."
    OBSTACLE_STAYS = "It is still there; going round it."
