"""The root configuration: one typed model gathering every component's settings.

Defaults live in the component models (``sim/config.py`` and, as they land, the other stages'
``config.py``); this model only composes them, so each default is written once. Every run
saves the resolved configuration beside its results.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from haptics.config import HapticsConfig
from navigation.config import NavConfig
from seatcane_common.errors import SeatcaneError
from semantics.config import SemanticsConfig
from sim.config import (
    CameraConfig,
    CaneConfig,
    DetectorConfig,
    ImuConfig,
    OdometryConfig,
    ScanConfig,
    UserConfig,
)
from slam.config import GridConfig
from social.config import SocialConfig


class ConfigError(SeatcaneError):
    """A configuration file is unreadable or holds invalid settings."""


class SimSettings(BaseModel):
    """The simulator's components."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    camera: CameraConfig = Field(default_factory=CameraConfig)
    cane: CaneConfig = Field(default_factory=CaneConfig)
    scan: ScanConfig = Field(default_factory=ScanConfig)
    odometry: OdometryConfig = Field(default_factory=OdometryConfig)
    imu: ImuConfig = Field(default_factory=ImuConfig)
    detector: DetectorConfig = Field(default_factory=DetectorConfig)
    user: UserConfig = Field(default_factory=UserConfig)


class SessionConfig(BaseModel):
    """The session loop (``seatcane/session.py``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    frame_rate_hz: float = Field(10.0, gt=0)        # camera frames the loop processes
    verbal_overview: bool = True                      # the paper's study: on and off
    speech: bool = True                               # speak (espeak-ng) or print only
    select_every_s: float = Field(1.0, gt=0)          # seat scoring while scanning
    coverage_radius_m: float = Field(3.0, gt=0)       # for the explore/exploit policy
    min_observations: int = Field(3, ge=1)            # a landmark counts once seen this often
    # A seat landmark's footprint: a chair's half-diagonal (0.32 m) plus its position's error
    # (~7 cm): the approach point must clear the whole chair, wherever it turns.
    seat_radius_m: float = Field(0.4, gt=0)
    # Unknown ground this close to where the camera has been is free: the user stood there.
    stood_radius_m: float = Field(0.6, gt=0)
    taken_radius_m: float = Field(0.45, gt=0)         # a person this close: seat taken
    navigation_timeout_s: float = Field(150.0, gt=0)  # the paper's 2.5 min cut-off
    start_snap_m: float = Field(0.6, gt=0)            # plan from the nearest free spot
    heading_window_s: float = Field(1.2, gt=0)        # over one sweep of the cane
    plan_retry_budget_s: float = Field(1.0, gt=0)     # when the first budget found no path
    # A recorded session plans by iterations, not time, so that its replay plans the same.
    record_plan_iterations: int = Field(3000, ge=1)
    # Odometry faster than a person moves in one frame, or frozen while walking: lost.
    tracking_jump_m: float = Field(0.5, gt=0)
    tracking_jump_rad: float = Field(1.0, gt=0)
    tracking_frozen_s: float = Field(1.5, gt=0)


class SeatcaneConfig(BaseModel):
    """Everything a seatcane run can be told."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    venue: str = "room2"
    seed: int = 0
    sim: SimSettings = Field(default_factory=SimSettings)
    haptics: HapticsConfig = Field(default_factory=HapticsConfig)
    grid: GridConfig = Field(default_factory=GridConfig)
    social: SocialConfig = Field(default_factory=SocialConfig)
    navigation: NavConfig = Field(default_factory=NavConfig)
    session: SessionConfig = Field(default_factory=SessionConfig)
    semantics: SemanticsConfig = Field(default_factory=SemanticsConfig)


def load_config(path: Path | None = None, overrides: dict[str, Any] | None = None
                ) -> SeatcaneConfig:
    """Read a YAML configuration (every key optional) and apply overrides on top."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            loaded = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{path}: no such configuration file") from None
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"{path}: cannot read configuration: {exc}") from exc
        if loaded is not None and not isinstance(loaded, dict):
            raise ConfigError(f"{path}: a configuration must be a YAML mapping")
        data = loaded or {}
    if overrides:
        data = {**data, **overrides}
    try:
        return SeatcaneConfig.model_validate(data)
    except ValidationError as exc:
        where = f"{path}: " if path is not None else ""
        raise ConfigError(f"{where}invalid configuration:\n{exc}") from exc


def write_config(config: SeatcaneConfig, path: Path) -> None:
    """Save the resolved configuration (every default spelled out) as YAML."""
    path.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
