"""Typed configuration of the simulator, every default in one place.

Each model configures one component and :class:`SimConfig` gathers them; the root
``seatcane.config.SeatcaneConfig`` holds it, so a run saves its whole configuration. Where the
camera sits on the cane is not here: ``seatcane_common.cane.CaneGeometry`` is shared with the
session, which reads the user's body from the camera's pose. Defaults are chosen to match the
paper's hardware (RealSense D455 on the cane, T265 odometry) and published figures
(shared/anchors/PERF.md).
"""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from seatcane_common.config_base import FrozenModel as _Model


class RenderMode(StrEnum):
    """How the camera finds the first surface along each pixel's ray."""

    # The room's prism (floor, walls, ceiling) analytically, rays cast only where an object's
    # bounding box projects: same image, a fraction of the rays (about 2× faster here).
    HYBRID = "hybrid"
    # Every pixel's ray cast against the full scene: the reference the hybrid is tested against.
    RAYCAST = "raycast"


class CameraConfig(_Model):
    """A RealSense D455-like RGB-D camera (depth aligned to colour)."""

    width: int = Field(848, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    fps: float = Field(30.0, gt=0)
    # Horizontal field of view; pixels are square, so 87° at 848×480 gives about 56° vertically.
    hfov_deg: float = Field(87.0, gt=10, lt=170)
    min_range_m: float = Field(0.4, ge=0)    # D455 min-Z is about 0.52 m at full resolution
    max_range_m: float = Field(6.0, gt=0)    # Intel's ideal range 0.6–6 m
    # Stereo depth error grows with z²: σ = k·z²; 0.005 /m gives 2 % at 4 m (the datasheet's
    # ±2 % at 4 m) and 5 mm at 1 m.
    depth_noise_k: float = Field(0.005, ge=0)
    depth_unit_m: float = Field(0.001, gt=0)  # depth is quantised to 1 mm, like the D455's z16
    # Stereo baseline; the D4xx has no depth in a left band of width fx·baseline/z pixels
    # (seen by the left imager only).
    baseline_m: float = Field(0.095, ge=0)
    # Pixels next to a depth jump larger than this fraction of their depth are invalidated
    # (the camera's filters drop the flying pixels at object edges).
    edge_jump_fraction: float = Field(0.06, ge=0)
    edge_invalid_probability: float = Field(0.6, ge=0, le=1)
    dropout_fraction: float = Field(0.003, ge=0, le=1)  # fill rate ≥ 99 % on plain surfaces
    # Colour costs a third of a frame's rendering; the simulated detector reads the instance
    # labels, so only ``sim render`` (and a real detector on simulated frames) asks for it.
    render_color: bool = False
    renderer: RenderMode = RenderMode.HYBRID


class CaneMotionConfig(_Model):
    """How the cane moves in the hand (its mount: ``seatcane_common.cane.CaneGeometry``)."""

    # The cane sweeps side to side while walking (two-point touch, about one arc per step),
    # the tip 0.25–0.33 m to each side of the body's centre line as O&M instruction teaches
    # it (anchors/CANE.md: an inch or two beyond the shoulders): ±15° at 1.1 m is 0.29 m.
    # (The first wave's ±22°, 0.41 m, swept a body's width wider than taught.)
    sweep_amplitude_deg: float = Field(15.0, ge=0, le=60)
    sweep_frequency_hz: float = Field(0.9, ge=0)
    # While turning in place the hand still wobbles a little.
    scan_wobble_deg: float = Field(3.0, ge=0)
    tilt_sway_deg: float = Field(2.5, ge=0)  # pitch/roll sway of the handle while walking


class ScanConfig(_Model):
    """The scan the paper asks for: the user turns in place, with gradual movement."""

    turn_rate_deg_s: float = Field(30.0, gt=0)
    total_turn_deg: float = Field(400.0, gt=0)   # a full turn with some overlap
    rate_variation: float = Field(0.35, ge=0, lt=1)  # the turn speeds up and slows down
    rate_period_s: float = Field(5.0, gt=0)
    shuffle_m: float = Field(0.04, ge=0)  # the body's centre moves a little while turning
    clockwise: bool = False


class OdometryConfig(_Model):
    """A T265-like 6-DoF pose stream: 200 Hz, drift about 1 % of the distance travelled.

    Error sources, each a knob: a per-run scale error of distance, a per-run scale error of
    turning, a slowly wandering yaw-rate bias, and white noise on each increment. Roll and pitch
    are observed against gravity by the T265's IMU and so do not drift.
    """

    rate_hz: float = Field(200.0, gt=0)
    # Together these give a median end-point error of 1.2 % (mean 1.3 %) of the distance over
    # ~67 m open walks with turns (tests/sim/test_odometry.py measures it, 20 seeds).
    scale_error_sigma: float = Field(0.007, ge=0)
    yaw_scale_error_sigma: float = Field(0.0025, ge=0)
    yaw_bias_sigma_deg_s: float = Field(0.02, ge=0)
    yaw_bias_walk_deg_s_per_sqrt_s: float = Field(0.002, ge=0)
    translation_noise_m_per_sqrt_m: float = Field(0.004, ge=0)
    yaw_noise_deg_per_sqrt_s: float = Field(0.02, ge=0)
    tilt_noise_deg: float = Field(0.2, ge=0)


class ImuConfig(_Model):
    """The D455's IMU (gyro 200 Hz, accelerometer 100 Hz)."""

    gyro_rate_hz: float = Field(200.0, gt=0)
    accel_rate_hz: float = Field(100.0, gt=0)
    gyro_noise_rad_s: float = Field(0.003, ge=0)
    gyro_bias_sigma_rad_s: float = Field(0.002, ge=0)
    accel_noise_m_s2: float = Field(0.03, ge=0)
    accel_bias_sigma_m_s2: float = Field(0.05, ge=0)


class DetectorConfig(_Model):
    """The simulated detector: detections from the instance image, failing like a real one."""

    miss_rate: float = Field(0.05, ge=0, le=1)
    # False positives per frame (Poisson), drawn as blobs on walls, floor or furniture.
    false_positive_rate: float = Field(0.05, ge=0)
    false_positive_classes: tuple[str, ...] = ("chair", "person", "backpack", "dining table")
    # chair ↔ couch confusion, the error the paper names.
    confusion: dict[str, dict[str, float]] = Field(
        default_factory=lambda: {"chair": {"couch": 0.03}, "couch": {"chair": 0.1, "bed": 0.1}}
    )
    mask_erosion_px: int = Field(2, ge=0)      # masks shrink from the object's edge …
    mask_bleed_px: int = Field(3, ge=0)        # … or bleed onto what is behind it
    bleed_probability: float = Field(0.3, ge=0, le=1)
    min_pixels: int = Field(150, ge=1)        # smaller objects are not detected
    # Occlusion: an object seen at less than this visible fraction of its projected box is
    # missed with a probability that grows as the fraction falls.
    occlusion_visible_fraction: float = Field(0.35, ge=0, le=1)
    score_hit_mean: float = Field(0.85, gt=0, lt=1)
    score_false_positive_mean: float = Field(0.55, gt=0, lt=1)
    score_concentration: float = Field(20.0, gt=0)  # Beta(a, b) with a + b = this
    classes: tuple[str, ...] | None = None  # limit to these classes (None: every COCO class)


class UserConfig(_Model):
    """A simulated walking user who follows the five haptic codes of the paper."""

    walking_speed_m_s: float = Field(0.7, ge=0.1, le=2.0)   # typical guided gait (PERF.md 6a)
    turn_rate_deg_s: float = Field(60.0, gt=0)              # at full (hard) vibration
    reaction_delay_s: float = Field(0.4, ge=0, le=3)        # PERF.md 6d: ~0.2–1 s
    heading_noise_deg_per_sqrt_s: float = Field(4.0, ge=0)  # veer while walking blind
    body_radius_m: float = Field(0.22, gt=0)
    contact_debounce_s: float = Field(0.7, ge=0)  # a contact held or repeated this soon is one
    step_s: float = Field(0.02, gt=0)             # integration step of the walk


class RouteConfig(_Model):
    """How a scripted walk along a venue's ``route`` goes (the generated floors' corridors)."""

    speed_m_s: float = Field(0.8, gt=0)
    turn_rate_deg_s: float = Field(60.0, gt=0)   # turning in place towards the next waypoint


class SimConfig(_Model):
    """The simulator's components, and how often a simulated walk delivers a frame."""

    # Frames the simulated camera hands the loop per second. The D455 streams 30; the loop's
    # figures do not change above 10 and simulation costs scale with it.
    frame_rate_hz: float = Field(10.0, gt=0)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    cane: CaneMotionConfig = Field(default_factory=CaneMotionConfig)
    scan: ScanConfig = Field(default_factory=ScanConfig)
    route: RouteConfig = Field(default_factory=RouteConfig)
    odometry: OdometryConfig = Field(default_factory=OdometryConfig)
    imu: ImuConfig = Field(default_factory=ImuConfig)
    detector: DetectorConfig = Field(default_factory=DetectorConfig)
    user: UserConfig = Field(default_factory=UserConfig)
