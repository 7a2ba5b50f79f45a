"""Typed configuration of the semantics stage, every default in one place."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from seatcane_common.config_base import FrozenModel
from semantics.detector import DetectorKind

# In development the YOLOX-Nano model lies in the shared data folder beside the repository.
DEVELOPMENT_MODEL_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "detector"


class DetectorSettings(FrozenModel):
    """The detector backend and its model files."""

    kind: DetectorKind = DetectorKind.OPENCV
    model_path: Path = DEVELOPMENT_MODEL_DIR / "yolox_nano.onnx"
    class_names_path: Path = DEVELOPMENT_MODEL_DIR / "coco80.names"
    input_size: int = Field(416, ge=32)
    score_threshold: float = Field(0.25, ge=0, le=1)
    nms_threshold: float = Field(0.45, ge=0, le=1)


class RoleConfig(FrozenModel):
    """Which COCO classes play which role (``semantics.roles``)."""

    seats: tuple[str, ...] = ("chair", "couch", "bench")
    humans: tuple[str, ...] = ("person",)
    occupied: tuple[str, ...] = ("backpack", "handbag", "suitcase", "laptop", "cell phone",
                                 "cup", "book")
    success: tuple[str, ...] = ("dining table",)
    # Classes not worth mapping at all (the detector's sky, say); empty by default.
    ignored: tuple[str, ...] = Field(default=())


class ProjectionConfig(FrozenModel):
    """Masks + depth → observations (``semantics.projection``)."""

    max_range_m: float = Field(5.0, gt=0)      # beyond, the D455's depth error passes 12 cm
    min_mask_pixels: int = Field(80, ge=1)
    min_depth_pixels: int = Field(40, ge=1)
    # Larger masks are sampled on a lattice (and thinned): 2,000 samples place an object as
    # well as 3,000 (4.5 vs 4.3 cm median on the rooms) at two thirds of the time.
    max_sample_pixels: int = Field(2000, ge=100)
    min_depth_fraction: float = Field(0.1, ge=0, le=1)
    # Depth noise model of the camera: σ = k·z² (the D455: 2 % at 4 m).
    depth_noise_k: float = Field(0.005, ge=0)
    # The depth histogram's bin: the larger of this and 3σ of the depth noise there.
    mode_bin_m: float = Field(0.06, gt=0)
    # The object's surface: the bins around the mode holding more than this share of its
    # count (0: any sample continues the surface; an empty bin ends it).
    mode_gap_share: float = Field(0.0, ge=0, lt=1)
    # How far behind the nearest visible surface the centre lies, in footprint radii.
    centre_offset: float = Field(1.0, ge=0)
    # The centre is a model guess: its error grows with the object's depth (σ = share × half
    # depth). 0.6 gives a mean NEES near 3 on the simulated rooms
    # (tests/semantics/test_projection_accuracy.py measures it).
    centre_sigma_share: float = Field(0.6, ge=0)
    height_sigma_share: float = Field(0.25, ge=0)
    border_margin_px: int = Field(2, ge=0)     # a mask this near the border is cut by it
    # A mask cut only by the top border is kept: the camera on the cane looks down (25°),
    # so beyond about 2 m everything above ~0.7 m is out of view — every person, standing or
    # seated, would be dropped. What is cut off is the object's top; its floor position comes
    # from the nearest surface and the horizontal spread, which the lower part still shows.
    keep_cut_at_top: bool = True
    occluded_quality: float = Field(0.25, gt=0, le=1)  # an occluded object: σ doubled
    pixel_sigma_px: float = Field(1.0, ge=0)   # mask edges are uncertain by about a pixel


class SemanticsConfig(FrozenModel):
    detector: DetectorSettings = Field(default_factory=DetectorSettings)
    projection: ProjectionConfig = Field(default_factory=ProjectionConfig)
    roles: RoleConfig = Field(default_factory=RoleConfig)
