"""The root configuration: one typed model gathering every component's settings.

Defaults live in the component models (each stage's ``config.py``, the cane's mount in
``seatcane_common/cane.py``); this model only composes them, so each default is written
once. Every run saves the resolved configuration beside its results, and that file given
back with ``--config`` reproduces the run.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from pydantic import Field, PositiveFloat, ValidationError, model_validator

from haptics.config import HapticsConfig
from navigation.config import NavConfig
from seatcane_common.cane import CaneGeometry
from seatcane_common.config_base import FrozenModel, read_yaml_mapping
from seatcane_common.errors import SeatcaneError
from semantics.config import SemanticsConfig
from semantics.roles import ClassRole
from slam.grid.config import GridConfig
from slam.landmarks.config import SlamConfig
from slam.odometry.config import TrackingConfig
from social.config import SocialConfig

if TYPE_CHECKING:
    from sim.config import SimConfig


class ConfigError(SeatcaneError):
    """A configuration file is unreadable or holds invalid settings."""


class SessionConfig(FrozenModel):
    """The session loop (``seatcane/session/``)."""

    verbal_overview: bool = True                      # the paper's study: on and off
    # BLAS (OpenBLAS, NumPy's) threads while the loop runs. Its matrices are small; a second
    # BLAS thread only spins on the other core — the detection worker's — and took it: beside
    # the worker the loop's p95 frame went from 41 to 110–150 ms and the worker ran at 6–9
    # detections a second; with one, 42 ms and 9.5–15.5 (bench_semantics). None: BLAS's own.
    blas_threads: int | None = Field(1, ge=1)
    speech: bool = True                               # speak (espeak-ng) or print only
    select_every_s: float = Field(1.0, gt=0)          # seat scoring while scanning
    # On the way to the seat, the seats are scored again this often, at most this many times
    # a better one is gone to instead (``social.rechoose_margin``), and not once the seat is
    # this near: the cane is about to find it.
    rechoose_every_s: float = Field(1.0, gt=0)
    max_rechoices: int = Field(2, ge=0)
    rechoose_min_goal_m: float = Field(1.2, ge=0)
    # A seat landmark's footprint: a chair's half-diagonal (0.32 m) plus its position's error
    # (~7 cm): the approach point must clear the whole chair, wherever it turns.
    seat_radius_m: float = Field(0.4, gt=0)
    # Larger seats, larger footprints: a couch (1.8 × 0.85 m) has a half-diagonal of 1.0 m;
    # its landmark, placed from a front seen flat-on, may sit 0.3 m behind its middle. With a
    # chair's radius no approach point reached past a couch's front (lounge venues: the best
    # couch had "no free spot near it where the body fits").
    seat_radius_by_class_m: dict[str, PositiveFloat] = Field(
        default_factory=lambda: {"couch": 0.9, "bench": 0.8})

    def seat_radius(self, cls: str) -> float:
        """The footprint radius of a seat of this class."""
        return self.seat_radius_by_class_m.get(cls, self.seat_radius_m)
    # Unknown ground this close to where the camera has been is free: the user stood there.
    stood_radius_m: float = Field(0.6, gt=0)
    # Where the body, told to walk, made no way (``navigation.stuck_s``): a disc this wide
    # just ahead of it is an obstacle in the grid (a chair seat below the camera's view).
    bump_radius_m: float = Field(0.2, gt=0)
    # A person mapped this close to the goal while walking there: the seat is taken. Wider
    # than the scorer's availability radius (``social.taken_radius_m``): a seated person's
    # landmark sits in front of the seat's.
    goal_taken_radius_m: float = Field(0.45, gt=0)
    navigation_timeout_s: float = Field(150.0, gt=0)  # the paper's 2.5 min cut-off
    start_snap_m: float = Field(0.6, gt=0)            # plan from the nearest free spot
    # The body's heading is the camera's averaged over one sweep of the cane while the user
    # walks (the camera swings with the sweep); standing or turning in place, the cane is
    # held ahead and the camera's heading is the body's: averaged over this short window
    # only, or a turn would be seen half a sweep window late (at 80°/s and 1.2 s: 48°).
    # Walking: the body (behind the grip, at the camera's latest heading) has moved faster
    # than walking_m_s over walking_window_s.
    heading_window_s: float = Field(1.2, gt=0)
    standing_heading_window_s: float = Field(0.15, ge=0)
    walking_window_s: float = Field(0.4, gt=0)
    walking_m_s: float = Field(0.15, gt=0)
    plan_retry_budget_s: float = Field(1.0, gt=0)     # when the first budget found no path
    # A recorded or simulated session plans by iterations, not time, unless told how many
    # (``navigation.max_iterations``): its replay, or its saved configuration, plans the same.
    reproducible_plan_iterations: int = Field(3000, ge=1)
    # Odometry faster than a person moves in one frame, or frozen while walking: lost.
    tracking_jump_m: float = Field(0.5, gt=0)
    tracking_jump_rad: float = Field(1.0, gt=0)
    tracking_frozen_s: float = Field(1.5, gt=0)
    # Keyframe clouds for place recognition are made from the session's frames (off: a
    # room-sized session closes no loop, and a cloud costs milliseconds per keyframe).
    place_recognition_clouds: bool = False


class RealSenseConfig(FrozenModel):
    """The live source: a RealSense D4xx on the cane (``seatcane/sources/realsense.py``)."""

    width: int = Field(848, ge=16)
    height: int = Field(480, ge=16)
    fps: int = Field(30, ge=1)
    # The accelerometer is averaged over this many samples at start (the user holds still).
    levelling_samples: int = Field(30, ge=1)
    # The D455's BMI085 gyro: white noise about 0.014 °/s/√Hz; with its bias unmodelled, 0.1°
    # per frame pair at 30 Hz is an honest σ for the heading increment.
    gyro_yaw_sigma_deg: float = Field(0.1, gt=0)
    # RGB-D odometry uses depth up to this range (the D455's error passes 8 cm beyond 4 m).
    odometry_depth_max_m: float = Field(4.0, gt=0)


class PoseMode(StrEnum):
    """Where a real source's camera poses come from."""

    ODOMETRY = "odometry"          # the camera's own RGB-D odometry: what a live cane has
    GROUNDTRUTH = "groundtruth"    # the source's motion capture (evaluating the mapping)


class SourceConfig(FrozenModel):
    """How a real source (``tum:``, ``bag:``, ``realsense``) is read
    (``seatcane/sources/camera.py``); ``seatcane run``'s options set these."""

    poses: PoseMode = PoseMode.ODOMETRY
    # fx, fy, cx, cy for a source that does not carry them (a TUM folder without its
    # intrinsics.txt); None: the folder's file, else the ``tum`` section.
    intrinsics: tuple[float, float, float, float] | None = None
    # Frames at the recording's rate, dropped when the loop is late (a live camera's way),
    # the detector on its worker. Off: every frame, detected inline (reproducible).
    realtime: bool = False
    # With ``realtime``, a folder of image files is decoded before it plays when its frames
    # fit in this much memory (a camera does not decode PNGs; see ``sources.tum``).
    realtime_preload_mb: float = Field(1024.0, ge=0)
    # The camera's height above the floor at the first frame; None: the floor's distance in
    # that frame where a floor is seen, else the source's default (the cane's mount, or a
    # hand-held camera's ``tum.camera_height_m``).
    camera_height_m: float | None = Field(None, gt=0)
    # A RealSense source records what it streams to this .db3 (librealsense's recorder).
    record_file: str | None = None


class TumConfig(FrozenModel):
    """A TUM RGB-D folder as a source (``seatcane/sources/tum.py``): the folder does not say
    which camera took it. The defaults are the benchmark's published freiburg1 calibration
    (its distortion left out: the images are used as they are); freiburg2 is fx 520.9,
    fy 521.0, ppx 325.1, ppy 249.7; freiburg3 fx 535.4, fy 539.2, ppx 320.1, ppy 247.6."""

    width: int = Field(640, ge=16)
    height: int = Field(480, ge=16)
    fx: float = Field(517.3, gt=0)
    fy: float = Field(516.5, gt=0)
    ppx: float = 318.6
    ppy: float = 255.3
    # TUM's sequences are hand-held by a standing person (the mocap puts the camera 1.3–1.6 m
    # up) and the first frame rarely sees the floor (a desk top is the lowest plane): the
    # height the odometry starts from, which the grid's floor estimate then refines.
    camera_height_m: float = Field(1.4, gt=0)


class SeatcaneConfig(FrozenModel):
    """Everything a seatcane run can be told."""

    venue: str = "room2"
    seed: int = 0
    cane: CaneGeometry = Field(default_factory=CaneGeometry)
    # The simulated source's settings (``sim.config.SimConfig``), held as given: the product
    # does not depend on the simulator, so a simulated run validates and completes them
    # (``resolve_simulation``) and any other keeps them as they are, unread.
    sim: dict[str, Any] = Field(default_factory=dict)
    semantics: SemanticsConfig = Field(default_factory=SemanticsConfig)
    slam: SlamConfig = Field(default_factory=SlamConfig)
    grid: GridConfig = Field(default_factory=GridConfig)
    social: SocialConfig = Field(default_factory=SocialConfig)
    navigation: NavConfig = Field(default_factory=NavConfig)
    haptics: HapticsConfig = Field(default_factory=HapticsConfig)
    session: SessionConfig = Field(default_factory=SessionConfig)
    realsense: RealSenseConfig = Field(default_factory=RealSenseConfig)
    tum: TumConfig = Field(default_factory=TumConfig)
    source: SourceConfig = Field(default_factory=SourceConfig)
    odometry: TrackingConfig = Field(default_factory=TrackingConfig)

    @model_validator(mode="after")
    def _movable_roles_are_roles(self) -> SeatcaneConfig:
        # The backend knows roles only as the perception's strings: a class name there
        # ("person" for "human") would loosen nothing, silently.
        roles = {str(role) for role in ClassRole}
        unknown = sorted(set(self.slam.association.movable_sigma_m) - roles)
        if unknown:
            raise ValueError(f"slam.association.movable_sigma_m is keyed by role "
                             f"({', '.join(sorted(roles))}), not {', '.join(unknown)}")
        return self


def load_config(path: Path | None = None, overrides: dict[str, Any] | None = None, *,
                simulated: bool = False) -> SeatcaneConfig:
    """Read a YAML configuration (every key optional) and apply overrides on top. For a
    simulated run (``simulated``) the ``sim`` section is validated and completed too; any
    other run keeps it as given, unread (a live run loads nothing of the simulator)."""
    data = read_yaml_mapping(path, ConfigError, "configuration") if path is not None else {}
    if overrides:
        data = {**data, **overrides}
    try:
        config = SeatcaneConfig.model_validate(data)
    except ValidationError as exc:
        where = f"{path}: " if path is not None else ""
        raise ConfigError(f"{where}invalid configuration:\n{exc}") from exc
    return resolve_simulation(config, path) if simulated else config


def simulation(config: SeatcaneConfig, path: Path | None = None) -> SimConfig:
    """The configuration's ``sim`` section as the simulator's settings (validated)."""
    from sim.config import SimConfig  # only a simulated run loads the simulator's settings

    try:
        return SimConfig.model_validate(config.sim)
    except ValidationError as exc:
        where = f"{path}: " if path is not None else ""
        raise ConfigError(f"{where}invalid configuration of the simulator (sim):\n{exc}") \
            from exc


def with_simulation(config: SeatcaneConfig, sim: SimConfig) -> SeatcaneConfig:
    """The configuration with these simulator settings, every default spelled out."""
    return config.model_copy(update={"sim": sim.model_dump(mode="json")})


def resolve_simulation(config: SeatcaneConfig, path: Path | None = None) -> SeatcaneConfig:
    """The configuration with its ``sim`` section validated by the simulator and every
    default spelled out (what a simulated run saves)."""
    return with_simulation(config, simulation(config, path))


def write_config(config: SeatcaneConfig, path: Path) -> None:
    """Save the resolved configuration (every default spelled out) as YAML."""
    path.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
