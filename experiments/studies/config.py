"""The studies' designs, every default in one place (``seatcane study design`` prints them;
``--design FILE`` reads them from YAML, the command's options override them).

The RGB-D odometry noise profile — what the venue study, ``experiments/floor_loop.py`` and the
floor-loop test drive the walks with — is here too, as both halves it needs: how the
simulated odometry drifts, and what the backend is told of it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from seatcane_common.config_base import FrozenModel, read_yaml_mapping
from seatcane_common.errors import SeatcaneError
from sim.config import OdometryConfig
from slam.landmarks.config import OdometryNoise

Range = tuple[float, float]
# The paper's three study rooms (built-in venues of the same names).
PAPER_ROOMS = ("room1", "room2", "room3")


class StudyConfigError(SeatcaneError):
    """A study design file is unreadable or invalid."""


class RgbdOdometryProfile(FrozenModel):
    """RGB-D odometry without an IMU: its heading wanders (a yaw-rate bias) with a small scale
    error (the depth is metric); the backend is told so."""

    yaw_bias_deg_s: float = Field(0.3, ge=0)         # σ of the yaw-rate bias
    scale_sigma: float = Field(0.005, ge=0)          # σ of the distance scale error
    # The backend's model of that drift: 4 % of distance, 0.5°/√s of heading wander.
    backend_translation_sigma_per_m: float = Field(0.04, gt=0)
    backend_yaw_sigma_deg_per_sqrt_s: float = Field(0.5, ge=0)

    def simulated(self, base: OdometryConfig | None = None) -> OdometryConfig:
        """The simulated odometry with this drift."""
        return (base or OdometryConfig()).model_copy(update={
            "yaw_bias_sigma_deg_s": self.yaw_bias_deg_s, "scale_error_sigma": self.scale_sigma})

    def backend(self, base: OdometryNoise | None = None) -> OdometryNoise:
        """What the landmark backend is told of it."""
        return (base or OdometryNoise()).model_copy(update={
            "translation_sigma_per_m": self.backend_translation_sigma_per_m,
            "yaw_sigma_rad_per_s": math.radians(self.backend_yaw_sigma_deg_per_sqrt_s),
            "yaw_bias_sigma_rad_per_s": math.radians(self.yaw_bias_deg_s)})


class ParticipantRanges(FrozenModel):
    """Per-participant ranges (uniform). Blindfolded novices walk slower than the 0.7 m/s of a
    guided gait (PERF.md 6a); reactions to a tactile cue take 0.2–1 s (6d); the veer
    brackets the simulator's default 4°/√s; the scan turn brackets the default scan's 30°/s."""

    walking_speed_m_s: Range = (0.45, 0.85)
    turn_rate_deg_s: Range = (40.0, 80.0)
    reaction_delay_s: Range = (0.3, 1.0)
    heading_noise_deg_per_sqrt_s: Range = (2.0, 6.0)
    scan_turn_rate_deg_s: Range = (20.0, 40.0)


class PilotDesign(FrozenModel):
    """The paper's pilot study (Sec. VI): participants × rooms × verbal overview on/off."""

    users: int = Field(6, ge=1)        # the paper's n
    seeds: int = Field(1, ge=1)        # each scenario once, as in the paper
    rooms: tuple[str, ...] = PAPER_ROOMS
    # The verbal-overview conditions run (the simulated participant does not listen, so one
    # of them measures the walk at half the cost); the paper ran both.
    verbal: tuple[bool, ...] = (True, False)
    participants: ParticipantRanges = Field(default_factory=ParticipantRanges)


class AssociationDesign(FrozenModel):
    """One knob at a time from the defaults, on cafés walked around."""

    seeds: int = Field(3, ge=1)        # café layouts per knob value
    tables: int = Field(6, ge=1)
    walk: bool = True
    # The simulator's settings for every trial (``sim.config.SimConfig``, as a configuration
    # file's ``sim`` section); the knob's value goes on top.
    sim: dict[str, Any] = Field(default_factory=dict)
    knobs: dict[str, tuple[float, ...]] = Field(default_factory=lambda: {
        "miss_rate": (0.0, 0.1, 0.2, 0.35, 0.5),
        "false_positive_rate": (0.0, 0.2, 0.5, 1.0, 2.0),
        "cell": (4.0, 3.2, 2.6, 2.3),
        "drift": (0.5, 1.0, 2.0, 4.0, 8.0)})


class VenueDesign(FrozenModel):
    """Large generated venues walked once around their loop, with and without loop closure."""

    venues: tuple[str, ...] = ("floor:size=2", "floor:size=3", "floor:size=4",
                               "cafe:size=8,loop=1", "cafe:size=16,loop=1")
    seeds: int = Field(2, ge=1)        # layouts per venue
    odometry: RgbdOdometryProfile = Field(default_factory=RgbdOdometryProfile)
    # The step time's curve: the median over this many keyframes.
    keyframe_bin: int = Field(25, ge=1)
    # The simulator's settings for every trial (as the association design's); the odometry
    # profile goes on top.
    sim: dict[str, Any] = Field(default_factory=dict)


class ChoiceDesign(FrozenModel):
    """The session's seat against the ground truth's, over generated venues of several
    families and the paper's rooms."""

    venues: int = Field(21, ge=1)      # trials, the families in turn
    families: tuple[str, ...] = (*PAPER_ROOMS, "cafe:size=4", "row:size=8", "lounge:size=2",
                                 "classroom:size=2")
    # The simulator's settings for every trial (as the association design's).
    sim: dict[str, Any] = Field(default_factory=dict)


class StudyConfig(FrozenModel):
    seed: int = 0                      # every trial's seed derives from it and the trial's key
    pilot: PilotDesign = Field(default_factory=PilotDesign)
    association: AssociationDesign = Field(default_factory=AssociationDesign)
    venues: VenueDesign = Field(default_factory=VenueDesign)
    choice: ChoiceDesign = Field(default_factory=ChoiceDesign)


def load_study_config(path: Path | None = None, overrides: dict[str, Any] | None = None
                      ) -> StudyConfig:
    """A design from YAML (every key optional), with overrides (nested dicts) on top."""
    data = read_yaml_mapping(path, StudyConfigError, "study design") if path is not None else {}
    for section, values in (overrides or {}).items():
        if isinstance(values, dict):
            data[section] = {**data.get(section, {}), **values}
        else:
            data[section] = values
    try:
        return StudyConfig.model_validate(data)
    except ValidationError as exc:
        where = f"{path}: " if path is not None else ""
        raise StudyConfigError(f"{where}invalid study design:\n{exc}") from exc
