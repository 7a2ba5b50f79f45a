"""Typed configuration of the semantics stage, every default in one place."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

from pydantic import Field, model_validator

from seatcane_common.config_base import FrozenModel
from semantics.detector import DetectorKind


class DetectorSettings(FrozenModel):
    """The detector backend and its model files (None: found by ``semantics.models``'s
    search order)."""

    kind: DetectorKind = DetectorKind.OPENCV
    model_path: Path | None = None
    class_names_path: Path | None = None
    input_size: int = Field(416, ge=32)
    score_threshold: float = Field(0.25, ge=0, le=1)
    nms_threshold: float = Field(0.45, ge=0, le=1)


class SegmenterWidth(StrEnum):
    FULL = "full"   # deeplabv3_mnv2_pascal_quant.tflite, 2.2 MB
    HALF = "half"   # deeplabv3_mnv2_dm05_pascal_quant.tflite (depth multiplier 0.5), 0.76 MB


class SegmenterKind(StrEnum):
    DEEPLAB = "deeplab"   # DeepLabV3-MobileNetV2 (PASCAL VOC), TFLite on the CPU
    NONE = "none"         # boxes only: the projection takes the nearest surface in each


# COCO class (the detector's) → PASCAL VOC class (the segmenter's), where both have it.
COCO_TO_VOC = {
    "person": "person", "chair": "chair", "couch": "sofa", "dining table": "diningtable",
    "tv": "tvmonitor", "potted plant": "pottedplant", "bottle": "bottle", "cat": "cat",
    "dog": "dog", "bicycle": "bicycle", "motorcycle": "motorbike", "car": "car", "bus": "bus",
    "train": "train", "airplane": "aeroplane", "boat": "boat", "bird": "bird",
    "horse": "horse", "sheep": "sheep", "cow": "cow",
}


class SegmenterSettings(FrozenModel):
    """Masks for a detector that gives boxes (``semantics.masks``); unused where the
    detector gives masks of its own (Mask R-CNN, the simulator)."""

    kind: SegmenterKind = SegmenterKind.DEEPLAB
    # Which of the two models, when ``model_path`` does not name a file. The full-width one
    # places the real-frame objects tighter (p90 of the TUM chair's spread 0.13 against
    # 0.17 m; joinmap's head-of-table chair 0.12 against 0.20 m) and keeps the live worker
    # at 9.7 detections a second beside the session loop (the half-width one: 15.5; 69 vs
    # 34 ms a 640×480 frame on one core; DESIGN.md asks for 5).
    width: SegmenterWidth = SegmenterWidth.FULL
    model_path: Path | None = None
    labels_path: Path | None = None
    threads: int = Field(1, ge=1)
    voc_classes: dict[str, str] = Field(default_factory=lambda: dict(COCO_TO_VOC))
    # Fewer of the class's pixels in the box than this, or than this share of the box: the
    # segmenter has missed the object (it finds none of the dark office chair of the TUM
    # scan in most frames), and the box is projected by its nearest surface instead.
    min_mask_pixels: int = Field(150, ge=1)
    min_box_share: float = Field(0.1, ge=0, le=1)
    # A box with too few of its class's pixels is dropped where other classes the segmenter
    # knows cover this share of it (a "chair" box over a monitor: 77–89 % tvmonitor in the
    # TUM scan; the real dark office chair, which it half calls a monitor, 42 %), and where
    # the detector's score is below ``min_box_score`` (neither model confirms it).
    disagree_box_share: float = Field(0.45, gt=0, le=1)
    min_box_score: float = Field(0.4, ge=0, le=1)
    # Below ``min_box_score`` the segmenter confirms a detection only with this share of its
    # box (a 0.28 "chair" of 57×62 pixels with 15 % chair pixels, a fragment of the TUM
    # scan's chair, landed 0.23 m off it).
    confirm_box_share: float = Field(0.25, ge=0, le=1)
    # Boxes of two classes overlapping this much are one object (couch/chair, tv/laptop).
    duplicate_iou: float = Field(0.7, gt=0, le=1)


class RoleConfig(FrozenModel):
    """Which COCO classes play which role (``semantics.roles``)."""

    seats: tuple[str, ...] = ("chair", "couch", "bench")
    humans: tuple[str, ...] = ("person",)
    occupied: tuple[str, ...] = ("backpack", "handbag", "suitcase", "laptop", "cell phone",
                                 "cup", "book")
    success: tuple[str, ...] = ("dining table",)
    # Classes not worth mapping at all (the detector's sky, say); empty by default.
    ignored: tuple[str, ...] = Field(default=())


class BoxSurface(StrEnum):
    """Which depth cluster of a box (or a class mask) is the object."""

    NEAREST = "nearest"   # the nearest that spans the box (and rises from the floor)
    MODE = "mode"         # the largest, as for an instance mask (what the box was before)


class CentreAcross(StrEnum):
    """Where across the line of sight an object's centre is put."""

    EXTENT = "extent"  # the middle of what is seen, end to end (trimmed percentiles)
    MEAN = "mean"      # the mean of the surface's points (leans to a chair's back rest)


class FloorFitConfig(FrozenModel):
    """The floor fitted to one frame when no pose gives it (``semantics.floor``)."""

    max_points: int = Field(3000, ge=3)
    iterations: int = Field(200, ge=1)
    distance_m: float = Field(0.03, gt=0)       # the floor's depth noise at 3–4 m
    max_depth_m: float = Field(6.0, gt=0)
    min_inliers: int = Field(200, ge=3)
    # The floor's normal within this of the expected up (a hand-held camera tilts).
    max_tilt_deg: float = Field(35.0, gt=0, le=90)
    min_height_m: float = Field(0.2, ge=0)      # below: a table top under a low camera
    max_height_m: float = Field(2.5, gt=0)
    attempts: int = Field(4, ge=1)              # planes set aside before giving up

    @model_validator(mode="after")
    def _consistent(self) -> FloorFitConfig:
        if self.min_height_m >= self.max_height_m:
            raise ValueError(f"min_height_m {self.min_height_m} must be below max_height_m "
                             f"{self.max_height_m}")
        if self.min_inliers > self.max_points:
            raise ValueError(f"min_inliers {self.min_inliers} exceeds max_points "
                             f"{self.max_points}: no floor could ever be found")
        return self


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
    # A detection without a mask (a box) is split at its nearest depth cluster holding this
    # share of its samples; a histogram bin with fewer than ``box_gap_share`` of them parts
    # two clusters.
    box_surface: BoxSurface = BoxSurface.NEAREST
    box_support_share: float = Field(0.15, gt=0, le=1)
    box_gap_share: float = Field(0.01, ge=0, lt=1)
    # … and spanning this share of the box's columns and of its rows (what intrudes into a
    # box from a side or across its foot spans less; the object itself spans its box).
    box_min_coverage: float = Field(0.5, ge=0, le=1)
    # Where the floor is known, points less than this above it are the floor (its noise at
    # 4 m is about 3 cm; a chair's seat is 0.45 m up, a foot 0.08 m).
    floor_clearance_m: float = Field(0.06, ge=0)
    # Where the floor is known, a seat's or a person's surface in a box rises at least this
    # (10th–90th height percentile): a desk top across the foot of the box does not.
    min_rise_m: float = Field(0.12, ge=0)
    # Where the floor is known, the middle of what is seen of a seat lies at most this high:
    # the middle of a tall chair's back seen over a desk is 0.96 m up in the TUM scan; a
    # "chair" higher stands on something (the monitor on the desk, which YOLOX names a chair).
    max_seat_height_m: float = Field(1.05, gt=0)
    # How far behind the nearest visible surface the centre lies, in footprint radii; for a
    # box or a class mask, whose surface is taken wider (it may hold an armrest, the next
    # chair's edge), less.
    centre_offset: float = Field(1.0, ge=0)
    box_centre_offset: float = Field(0.6, ge=0)
    # Across the line of sight, the middle of the surface's extent: a centrally symmetric
    # footprint (a chair's, a person's) projects to an extent centred on its centre from any
    # side, while the mean of its pixels leans to what has most of them — a chair seen from
    # 50° off its axis has the back rest at one end and was put 0.09 m towards it.
    centre_across: CentreAcross = CentreAcross.EXTENT
    # The centre is a model guess: its error grows with the object's depth (σ = share × half
    # depth). 0.6 gives a mean NEES near 3 on the simulated rooms
    # (tests/semantics/test_projection_accuracy.py measures it).
    centre_sigma_share: float = Field(0.6, ge=0)
    height_sigma_share: float = Field(0.25, ge=0)
    # Where the floor is known and the camera is at least ``min_top_view_m`` above a
    # table's top, its width and its middle across the line of sight come from the top (the
    # points within ``top_band_m`` of its highest, ``min_top_points`` at least), not from
    # its legs and near edge (``projection._table_top``).
    table_top: bool = True
    min_top_view_m: float = Field(0.05, ge=0)
    top_band_m: float = Field(0.05, gt=0)
    min_top_points: int = Field(8, ge=1)
    border_margin_px: int = Field(2, ge=0)     # a mask this near the border is cut by it
    # A mask cut only by the top border is kept: the camera on the cane looks down (25°),
    # so beyond about 2 m everything above ~0.7 m is out of view — every person, standing or
    # seated, would be dropped. What is cut off is the object's top; its floor position comes
    # from the nearest surface and the horizontal spread, which the lower part still shows.
    keep_cut_at_top: bool = True
    occluded_quality: float = Field(0.25, gt=0, le=1)  # an occluded object: σ doubled
    # The half width of a whole object of these classes, as seen from any side (a 0.45 m
    # chair: 0.23 face-on, 0.32 corner-on). Seen narrower, with something nearer beside
    # one end of its mask (on ``side_occluded_share`` of the mask's rows or more), the end
    # there is the occluder's edge, not the object's: its centre is put the half width in
    # from the other, true end, and its position across the line of sight is uncertain by
    # half the width not seen. (Only the half of a chair behind a table's corner, or behind
    # the person beside it, is in view from a café's start: its mean was 0.2 m off.)
    whole_half_width_m: dict[str, float] = Field(
        default_factory=lambda: {"chair": 0.25, "dining table": 0.3})
    side_occluded_share: float = Field(0.3, gt=0, le=1)
    # What hides an end is looked for this many pixels past it (at least three cells of
    # the sampling lattice): two masks that touch in the image lie apart by what each lost at
    # its edge — a segmenter's boundary is a few pixels off, and the simulator's masks shrink
    # by up to 2 px each. A stranger seated on a café chair 4 m out, their mask 3-4 px from
    # the chair's, hid its left end unseen at 3 px, and the chair went 0.18 m to its right
    # (generated cafés' seat RMSE, scan only: 0.0895 -> 0.0831 m at 5 px; 7 px no better).
    # Not for a table top's hidden ends (``hidden_end_half_width_m``), which stay at three
    # cells: looked for as far past them, two of the choice study's 8 cafés and classrooms
    # re-run chose other seats (classroom r0, café r1; not traced) and the cafés' seat RMSE
    # was no better (0.0831 m either way).
    occluder_gap_px: int = Field(5, ge=1)
    # A table whose top is seen (``table_top``) but hidden at one end by something nearer (on
    # ``side_occluded_share`` of its rows): the end there is the occluder's edge, and the
    # table is taken to be this half width at least, its middle that far in from the end
    # seen. From the back of a classroom, the chairs at a desk hide one end of its top and
    # the desk was mapped 0.15-0.25 m toward the other (a 1.2 m desk; a café's 0.8 m table
    # 0.1 m): typical of the tables of the venues, between the two, 0.5 placed both best
    # (per-object bias with true poses over 6 classrooms 0.29 -> 0.20 m; over 6 cafés, 2
    # lounges and the rooms 0.17 -> 0.11 m).
    hidden_end_half_width_m: dict[str, float] = Field(
        default_factory=lambda: {"dining table": 0.5})
    # A backed seat's centre lies this far in front of its back rest's middle (a 0.45 m deep
    # chair with a 0.05 m back: 0.2); where the floor is known and the back rest shows, the
    # centre is put from it (``projection._back_rest_centre``).
    back_to_centre_m: dict[str, float] = Field(default_factory=lambda: {"chair": 0.2})
    # … from the back rest's middle: what the camera sees is its face toward it, half this
    # nearer (a moulded or wooden back rest is 2-6 cm thick; the simulator's is 0.05).
    back_rest_thickness_m: float = Field(0.05, ge=0)
    # … where what stands above the seat runs at least this far on the floor plan: a back rest
    # is a chair's width (0.4-0.45 m) from any side, while a chair seen in profile shows only
    # its back post, a few centimetres edge-on, whose "slab" points nowhere in particular (a
    # café's chair seen so from 1.5 m was put 0.2 m off, in 9 of its 12 frames).
    min_back_rest_width_m: float = Field(0.2, ge=0)
    # … and with no seat seen beside the back rest, it is hidden behind it where the back rest
    # is turned at most this far from the camera (a chair at a desk seen from behind and 45°
    # off: at 37°, the old limit, its seat was not looked for behind it and the chair was put
    # 0.15 m near; `slam run` seat RMSE, the classroom at seeds 0 and 1: 0.116/0.113 ->
    # 0.102/0.087 m, a generated café's 0.091 -> 0.078 m; 90° did no better).
    max_back_rest_turn_deg: float = Field(72.0, ge=0, le=90)
    # A back rest facing the camera with part of it hidden (a café's chair behind a
    # neighbour's, seen from behind at 3.5 m) is too short for the spreads' ratio, but its
    # spread along the line of sight, the depth noise taken out, is a back rest's thickness:
    # up to this (0: no such back rest), and at least this wide.
    face_on_back_rest_thickness_m: float = Field(0.03, ge=0)
    min_face_on_back_rest_width_m: float = Field(0.1, ge=0)
    pixel_sigma_px: float = Field(1.0, ge=0)   # mask edges are uncertain by about a pixel


class WorkerSettings(FrozenModel):
    """Detection off the control loop (``semantics.worker``), for the live camera."""

    enabled: bool = True
    # YOLOX-Nano and the segmenter take about 100 ms a 640×480 frame together on one core
    # here; ten a second is what a scan needs (the camera turns 3–6° a frame at 30 Hz).
    max_rate_hz: float | None = Field(10.0, gt=0)
    # OpenCV's threads (process-wide: ``cv2.setNumThreads``) while the worker runs. One keeps
    # the detector on the worker's core: with OpenCV's default (every core) its pool ran on
    # the loop's core too, and the loop's p95 frame time went from 51 to 139 ms beside it
    # (bench_semantics). None: OpenCV's default.
    opencv_threads: int | None = Field(1, ge=1)
    # The worker thread's niceness above the process's (Linux): when the loop and the
    # detector both want a core, the loop's frame → motor command latency wins.
    nice: int = Field(5, ge=0, le=19)
    # The worker on the last core the process may use, the loop on the others (Linux, two
    # cores or more): the frame → motor command p99 went from 37–70 ms to 29–31 ms here
    # (seatcane_common.affinity).
    pin_cores: bool = True


class SemanticsConfig(FrozenModel):
    detector: DetectorSettings = Field(default_factory=DetectorSettings)
    floor_fit: FloorFitConfig = Field(default_factory=FloorFitConfig)
    segmenter: SegmenterSettings = Field(default_factory=SegmenterSettings)
    worker: WorkerSettings = Field(default_factory=WorkerSettings)
    projection: ProjectionConfig = Field(default_factory=ProjectionConfig)
    roles: RoleConfig = Field(default_factory=RoleConfig)
