"""Typed configuration of the mapping, every default in one place."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field, model_validator

from seatcane_common.config_base import FrozenModel


class FloorMode(StrEnum):
    """Where the floor plane comes from."""

    ESTIMATE = "estimate"  # RANSAC on the lowest points, refined over frames
    GIVEN = "given"        # z = ``floor_height_m`` in the world frame


class GridConfig(FrozenModel):
    """The occupancy grid from depth."""

    resolution_m: float = Field(0.05, gt=0.005, le=1.0)
    # Height band (above the floor) of what is an obstacle: a chair seat (0.45 m) and a table
    # top (0.75 m) are, the ceiling (2.5 m) is not; 5 cm keeps floor noise (σ = 2 cm at 2 m)
    # out, and still catches a threshold or a cable tray.
    obstacle_min_height_m: float = Field(0.05, ge=0.0)
    obstacle_max_height_m: float = Field(1.9, gt=0.0)
    # ... and at least this much per metre of range (0: off; it hides low things far off).
    obstacle_height_per_m: float = Field(0.0, ge=0.0)
    # A point this far below the floor plane is a drop-off (a step down), an obstacle too;
    # 8 cm is 4σ of the depth noise at 2 m.
    drop_min_depth_m: float = Field(0.08, gt=0.0)
    # Floor points lie within this below the floor plane (height noise is ~1 cm at 3 m).
    floor_tolerance_m: float = Field(0.04, gt=0.0)
    depth_max_m: float = Field(6.0, gt=0.0)
    # Open3D's depth-to-cloud stride: 4 keeps one pixel in 16 (24k points at 848×480), 3.6 cm
    # apart at 4 m, finer than a cell. experiments/bench/bench_grid.py prints what each stride
    # costs and gives: stride 4 meets the 10 ms p95 budget on one core, stride 3 does not.
    stride: int = Field(4, ge=1, le=16)
    # Free space is carved per angular bin around the camera (see slam/grid/occupancy.py).
    angular_bin_deg: float = Field(0.5, gt=0.0, le=10.0)
    # Log-odds per observation, the clamp that lets the map change, and the state thresholds.
    log_odds_hit: float = Field(0.85, gt=0.0)
    log_odds_miss: float = Field(-0.4, lt=0.0)
    log_odds_min: float = Field(-2.0, lt=0.0)
    log_odds_max: float = Field(3.5, gt=0.0)
    # Free space must be checked up to this height (see OccupancyGrid._verified_range): above
    # a chair seat (0.45 m), so a seat the camera looks under is never declared free.
    verify_height_m: float = Field(0.5, ge=0.0)
    # Cells within this many cells of a hit are not freed by the same frame (0 or 1).
    free_guard_cells: int = Field(1, ge=0, le=1)
    # Hits beyond this range weigh (range_full / range)²: the D455's error grows with z².
    hit_full_weight_range_m: float = Field(2.0, gt=0.0)
    occupied_above: float = Field(0.4, gt=0.0)
    free_below: float = Field(-0.2, lt=0.0)
    growth_chunk_m: float = Field(2.0, gt=0.0)  # the grid grows by this much at a time
    # Keyframe scans are kept voxel-downsampled (Open3D) for rebuilds after loop closure.
    keyframe_voxel_m: float = Field(0.03, gt=0.0)
    floor_mode: FloorMode = FloorMode.ESTIMATE
    # Heights are taken above the floor plane each frame sees (when it sees one), not above
    # the level floor: on the real TUM scan the pose's tilt lifted the floor 2–3.5 m away to
    # 0.13–0.22 m, and the grid walled the user in.
    frame_floor: bool = True
    floor_height_m: float = 0.0            # the given floor, and the first guess
    floor_search_band_m: float = Field(0.25, gt=0.0)  # RANSAC looks this far around it
    floor_ransac_distance_m: float = Field(0.02, gt=0.0)
    # RANSAC looks at no more points than this per frame (a random subset): the floor is the
    # dominant plane of the band, and 3000 points find it as surely as 40000, ten times faster.
    floor_ransac_max_points: int = Field(3000, ge=3)
    floor_ransac_iterations: int = Field(100, ge=1)
    floor_min_inliers: int = Field(300, ge=3)
    floor_max_tilt_deg: float = Field(8.0, gt=0.0)  # a steeper "floor" is not the floor
    floor_smoothing: float = Field(0.2, gt=0.0, le=1.0)  # weight of each new estimate
    # A plane higher than this above the known floor is not the floor but something standing
    # on it (a platform, a seat, a desk): 5 cm (2.5 RANSAC tolerances; the odometry's height
    # drifts millimetres a frame), plus what this much tilt of the pose lifts the floor at
    # the plane's distance (the mocap's tilt on the TUM scan: 2–3 cm a metre).
    floor_max_rise_m: float = Field(0.05, gt=0.0)
    floor_rise_tilt_deg: float = Field(2.0, ge=0.0, lt=45.0)

    @model_validator(mode="after")
    def _consistent(self) -> GridConfig:
        if self.obstacle_max_height_m <= self.obstacle_min_height_m:
            raise ValueError("obstacle_max_height_m must exceed obstacle_min_height_m")
        if not self.log_odds_min < self.free_below < 0 < self.occupied_above < \
                self.log_odds_max:
            raise ValueError("need log_odds_min < free_below < 0 < occupied_above < "
                             "log_odds_max")
        return self
