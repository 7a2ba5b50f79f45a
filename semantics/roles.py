"""Class roles: what each detected class means for seat choice — the one taxonomy every stage
uses (the paper's: targets, humans, occupancy- and success-correlated classes). Configurable
(``RoleConfig``); a class with no role is kept as a generic obstacle, never dropped."""

from __future__ import annotations

from enum import StrEnum

from semantics.config import RoleConfig


class ClassRole(StrEnum):
    SEAT = "seat"
    HUMAN = "human"
    OCCUPIED = "occupied"   # belongings: a sign a seat near them has an owner
    SUCCESS = "success"     # where seats are chosen (tables)
    OBSTACLE = "obstacle"   # anything else: kept, to be walked around


def role_of(cls: str, config: RoleConfig | None = None) -> ClassRole | None:
    """The role of a class; None only for a class configured as ignored."""
    config = config or RoleConfig()
    if cls in config.ignored:
        return None
    for role, names in ((ClassRole.SEAT, config.seats), (ClassRole.HUMAN, config.humans),
                        (ClassRole.OCCUPIED, config.occupied),
                        (ClassRole.SUCCESS, config.success)):
        if cls in names:
            return role
    return ClassRole.OBSTACLE
