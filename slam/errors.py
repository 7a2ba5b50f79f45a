"""Errors of the SLAM stage."""

from seatcane_common.errors import SeatcaneError


class SlamError(SeatcaneError):
    """Base of the SLAM stage's errors."""


class MapFileError(SlamError):
    """A map file (ROS map_server PGM + YAML) is missing, unreadable or malformed."""


class DatasetError(SlamError):
    """A SLAM dataset file (GTSAM/g2o text) is missing, unreadable or malformed."""
