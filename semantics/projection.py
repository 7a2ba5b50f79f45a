"""Masks + depth → object observations for the map.

The floor is removed first, where the caller knows it (``FloorPlane``: from the camera's
pose, or fitted to the frame): the floor under an object runs from in front of it to behind
it and would join every depth cluster. Then a mask's depth pixels are split at the dominant
depth mode: the object's own surface is the largest cluster of depths in its own mask, so
mask bleed onto the wall behind and an occluder in front fall outside it (a median would be
dragged by them; the tests compare). A box is not a mask: its pixels run from the object to
whatever is behind it, which is often larger (the wall behind an armchair holds half its
box), so a box is split at the nearest depth cluster with enough support. The surface points are
deprojected with the intrinsics; the object's centre lies behind its visible surface, by
about half its footprint along the line of sight. Every observation carries a 3×3 covariance
in the camera frame from the depth noise model, the points' spread and the mask's quality.
Detections too far, too small or with too little valid depth are dropped, with the reason
counted.
"""

from __future__ import annotations

import functools
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import cv2
import numpy as np
from numpy.typing import NDArray

from seatcane_common.pinhole import PinholeLike
from seatcane_common.planes import FloorPlane
from semantics.config import BoxSurface, CentreAcross, ProjectionConfig, RoleConfig
from semantics.detector import Detection
from semantics.errors import SemanticsError
from semantics.roles import ClassRole, role_of


class DropReason(StrEnum):
    TRUNCATED = "cut by the image border"
    TOO_SMALL = "mask too small"
    TOO_FEW_DEPTH = "too few valid depth pixels"
    TOO_FAR = "too far"
    ON_FLOOR = "nothing above the floor"
    NO_SURFACE = "no surface spans the box"
    TOO_HIGH = "too high above the floor for a seat"
    IGNORED_CLASS = "class ignored"


@dataclass(frozen=True)
class Observation:
    """One object seen in one frame, in the camera's optical frame."""

    t: float
    cls: str
    role: ClassRole
    score: float
    position: NDArray[np.float64]     # (x right, y down, z forward), metres
    covariance: NDArray[np.float64]   # 3×3, m²
    footprint_radius_m: float
    height_m: float
    mask_area: int
    detection_id: int
    true_object_id: str | None = None  # simulation only, for scoring the association


@dataclass
class ProjectionStats:
    kept: int = 0
    dropped: Counter[DropReason] = field(default_factory=Counter)


def depth_mode(depths: NDArray[np.floating], bin_width: float, gap_share: float = 0.0
               ) -> tuple[float, NDArray[np.bool_]]:
    """The dominant depth and which samples belong to its surface.

    The histogram's peak is the object (the largest surface in its own mask); its surface is
    the run of bins around the peak that stay above ``gap_share`` of the peak's count, so a
    deep object (a suitcase seen end-on, a table top) is kept whole, while the wall behind a
    bleeding mask and an occluder in front, beyond a gap in depth, are not.
    """
    low = float(depths.min())
    index = ((depths - low) * (1.0 / bin_width)).astype(np.int32)
    counts = np.bincount(index)
    peak = int(counts.argmax())
    tally = counts.tolist()
    floor = max(1.0, gap_share * tally[peak])
    first = peak
    while first > 0 and tally[first - 1] >= floor:
        first -= 1
    last = peak
    while last < len(tally) - 1 and tally[last + 1] >= floor:
        last += 1
    if first == 0 and last == len(tally) - 1:
        members = np.ones(depths.shape, dtype=bool)
    else:
        # first ≤ index ≤ last in one comparison: below first wraps round to a huge unsigned.
        members = (index - np.int32(first)).view(np.uint32) <= last - first
    return low + (peak + 0.5) * bin_width, members


def nearest_surface(depths: NDArray[np.floating], bin_width: float, min_support: int,
                    gap_share: float, accept: Callable[[NDArray[np.bool_]], bool] | None = None
                    ) -> tuple[float, NDArray[np.bool_]] | None:
    """The nearest depth cluster that holds at least ``min_support`` samples and that
    ``accept`` (given the cluster's members) takes, and which samples belong to it; None
    when no cluster passes.

    Clusters are runs of histogram bins separated by a bin holding fewer than ``gap_share``
    of the samples (at least one): stray samples between two surfaces (flying pixels at a
    depth edge) do not join them. The depth returned is the cluster's peak bin's centre.
    """
    low = float(depths.min())
    index = ((depths - low) * (1.0 / bin_width)).astype(np.int32)
    counts = np.bincount(index)
    occupied = counts >= max(1.0, gap_share * depths.size)
    start = None
    for bin_index, filled in enumerate([*occupied.tolist(), False]):
        if filled and start is None:
            start = bin_index
        elif not filled and start is not None:
            first, last = start, bin_index - 1
            start = None
            if int(counts[first:last + 1].sum()) < min_support:
                continue
            members = (index - np.int32(first)).view(np.uint32) <= last - first
            if accept is not None and not accept(members):
                continue
            peak = first + int(counts[first:last + 1].argmax())
            return low + (peak + 0.5) * bin_width, members
    return None


def spans_box(lines: Sequence[tuple[NDArray[np.integer], int]], min_coverage: float,
              members: NDArray[np.bool_]) -> bool:
    """Whether the samples ``members`` span ``min_coverage`` of the box's columns and of its
    rows (``lines``: each sample's column and the box's column count, each sample's row and
    its row count).

    A detector's box is as wide and as tall as its object, so the object's surface spans the
    box, while what intrudes into it — the next chair's corner in front, the desk's edge
    across the foot of a box of the chair behind it — covers a few columns or a few rows; the
    wall behind spans the box too, but lies behind the object, and the nearest surface is
    taken."""
    return all(np.unique(line[members]).size >= min_coverage * count for line, count in lines)


def rises(heights: NDArray[np.floating], min_rise_m: float, members: NDArray[np.bool_]
          ) -> bool:
    """Whether the samples ``members`` rise ``min_rise_m`` (between their 10th and 90th
    height percentiles): a chair's seat and back do, a person does; a desk's top seen across
    the foot of the box, a flat slab, does not."""
    chosen = heights[members]
    if chosen.size == 0:
        return False
    low, high = np.percentile(chosen, (10, 90))
    return bool(high - low >= min_rise_m)


def project(detection: Detection, depth: NDArray[np.floating], intrinsics: PinholeLike,
            t: float = 0.0, detection_id: int = 0, config: ProjectionConfig | None = None,
            roles: RoleConfig | None = None, floor: FloorPlane | None = None,
            instances: NDArray[np.uint8] | None = None) -> Observation | DropReason:
    """One detection's observation, or why it was dropped. ``floor``, when known, is removed
    from the detection's pixels first. ``instances``: how many of the frame's instance masks
    cover each pixel (this detection's among them), where the backend gives instance masks:
    another object's mask beside an end of this one hides that end even at the same depth
    (the stranger seated on a chair, in front of its back rest)."""
    config = config or _DEFAULT_CONFIG
    role = role_of(detection.cls, roles or _DEFAULT_ROLES)
    if role is None:
        return DropReason.IGNORED_CLASS
    height_px, width_px = depth.shape[:2]
    x1, y1, x2, y2 = detection.box
    # Work in the detection's window (plus a margin for the occlusion test), not the image:
    # every array below is the size of the object, and the calls are few (this runs for
    # every detection of every frame).
    margin = config.border_margin_px + 3
    top, left = max(int(y1) - margin, 0), max(int(x1) - margin, 0)
    bottom = min(int(np.ceil(y2)) + margin, height_px)
    right = min(int(np.ceil(x2)) + margin, width_px)
    if bottom <= top or right <= left:
        return DropReason.TOO_SMALL
    window = _window(detection, top, left, bottom, right)
    window_top, window_left = top, left
    area = int(np.count_nonzero(window))
    if area < config.min_mask_pixels:
        return DropReason.TOO_SMALL
    # A large mask is sampled on a coarser lattice: a few thousand pixels pin down a surface
    # as well as ninety thousand, at a fraction of the cost. (A lattice, not every n-th pixel
    # of the list: that aliases with the row length and leans the samples to one side.)
    step = max(1, math.ceil(math.sqrt(area / config.max_sample_pixels)))
    if _truncated(window, top, left, (height_px, width_px), config.border_margin_px,
                  config.keep_cut_at_top):
        # Only part of it is in view: its centre cannot be told from what is seen. The scan
        # sees it whole in another frame.
        return DropReason.TRUNCATED
    # The lattice is centred on the box, so its samples do not lean to one side of the mask.
    top += (max(int(y1), 0) - top + (step - 1) // 2) % step
    left += (max(int(x1), 0) - left + (step - 1) // 2) % step
    lattice = np.ascontiguousarray(window[top - window_top::step, left - window_left::step])
    # Flat indices into a contiguous copy: several times faster than np.nonzero on a view.
    flat = np.flatnonzero(lattice)
    if flat.size == 0:
        return DropReason.TOO_SMALL
    depth_lattice = np.ascontiguousarray(depth[top:bottom:step, left:right:step])
    # Single precision is ample for metres (1e-7 relative) and halves the memory traffic.
    z = depth_lattice.ravel().take(flat).astype(np.float32, copy=False)
    valid = (z > 0) & (z < np.inf)   # NaN compares false: it drops out here too
    count = int(np.count_nonzero(valid))
    if count < max(config.min_depth_pixels, config.min_depth_fraction * flat.size):
        return DropReason.TOO_FEW_DEPTH
    if count < flat.size:
        flat, z = flat[valid], z[valid]
    rows, cols = np.divmod(flat, lattice.shape[1])
    # Camera-frame points as three rows; the third row is replaced below by the distance along
    # the line of sight, so one sort gives every percentile.
    # The normalised image coordinate of each lattice column and row, looked up per sample.
    across_of_col = ((np.arange(lattice.shape[1], dtype=np.float32) * step
                      + (left - intrinsics.ppx)) / intrinsics.fx).astype(np.float32)
    down_of_row = ((np.arange(lattice.shape[0], dtype=np.float32) * step
                    + (top - intrinsics.ppy)) / intrinsics.fy).astype(np.float32)
    points = np.empty((3, z.size), dtype=np.float32)
    np.multiply(across_of_col.take(cols), z, out=points[0])
    np.multiply(down_of_row.take(rows), z, out=points[1])
    points[2] = z
    heights = None
    if floor is not None:
        heights = floor.heights(points[0], points[1], points[2])
        above = heights > config.floor_clearance_m
        count = int(np.count_nonzero(above))
        if count < config.min_depth_pixels:
            return DropReason.ON_FLOOR
        if count < z.size:
            points, z, heights = points[:, above], z[above], heights[above]
            rows, cols = rows[above], cols[above]
    # The histogram's bin only needs the depth roughly: the median of a few hundred samples.
    sparse = z[:: max(1, z.size // 256)]
    rough = float(np.partition(sparse, sparse.size // 2)[sparse.size // 2])
    bin_width = max(config.mode_bin_m, 3.0 * config.depth_noise_k * rough * rough)
    centre_offset = config.centre_offset
    if (detection.mask is not None and detection.instance_mask) \
            or config.box_surface == BoxSurface.MODE:
        mode, members = depth_mode(z, bin_width, config.mode_gap_share)
    else:
        centre_offset = config.box_centre_offset
        # A box, or a class mask (which holds the neighbouring chair too): the nearest
        # surface that spans the box (and, for what stands on the floor, rises from it).
        support = max(config.min_depth_pixels, round(config.box_support_share * z.size))
        lines = ((cols, _lattice_lines(left, step, lattice.shape[1], x1, x2, width_px)),
                 (rows, _lattice_lines(top, step, lattice.shape[0], y1, y2, height_px)))
        accept: Callable[[NDArray[np.bool_]], bool] = functools.partial(
            spans_box, lines, config.box_min_coverage)
        if heights is not None and role in (ClassRole.SEAT, ClassRole.HUMAN):
            accept = _both(accept, functools.partial(rises, heights, config.min_rise_m))
        surface = nearest_surface(z, bin_width, support, config.box_gap_share, accept)
        if surface is not None:
            mode, members = surface
        elif detection.mask is not None:
            # A class mask of a deep object (a table top running away from the camera, seen
            # past the chairs in front of it): its largest surface, as for an instance mask.
            mode, members = depth_mode(z, bin_width, config.mode_gap_share)
        else:
            return DropReason.NO_SURFACE
    if mode > config.max_range_m:
        return DropReason.TOO_FAR
    kept = int(np.count_nonzero(members))
    if kept < config.min_depth_pixels:
        return DropReason.TOO_FEW_DEPTH
    table_top: NDArray[np.float32] | None = None
    top_cells: tuple[NDArray[np.intp], NDArray[np.intp]] | None = None
    if floor is not None and heights is not None and role is ClassRole.SUCCESS \
            and config.table_top:
        # A table's top, from every point of the mask not in front of its surface: seen at
        # a grazing angle, its far rows lie a pixel row apart by more than a depth bin, and
        # the surface's run of depths ends before them.
        beyond = z >= float(z[members].min()) - bin_width
        band = _table_top(heights[beyond], floor, config)
        if band is not None:
            on_top = np.flatnonzero(beyond)[band]
            table_top = points[:, on_top]
            top_cells = (rows[on_top], cols[on_top])
    if kept < z.size:
        points, z = points[:, members], z[members]
        if heights is not None:
            heights = heights[members]
    surface = np.add.reduce(points, axis=1) / z.size
    sx, sy, sz = (float(value) for value in surface)
    norm = math.sqrt(sx * sx + sy * sy + sz * sz)
    ray = (sx / norm, sy / norm, sz / norm)
    # Level and across the line of sight: square to the floor's normal where it is known,
    # else to the image's vertical.
    across_axis = np.cross(np.asarray(floor.normal) if floor is not None
                           else np.array([0.0, 1.0, 0.0]), ray)
    across_axis /= np.linalg.norm(across_axis)
    top_across = None
    # Which end of a table's top (-1: the low end across the line of sight, +1: the high
    # end) is hidden by something nearer, where one is and the other is not.
    top_hidden_end = 0
    prior_half_width = config.hidden_end_half_width_m.get(detection.cls)
    if table_top is not None and floor is not None:
        ordered_top = np.sort(across_axis @ table_top)
        trim = min(_TOP_EXTENT_TRIM, (ordered_top.size - 1) // 2)
        top_across = (float(ordered_top[trim]), float(ordered_top[-1 - trim]))
        if prior_half_width is not None and top_cells is not None:
            region = np.zeros(lattice.shape, dtype=bool)
            region[top_cells] = True
            image_left, image_right = _top_ends_hidden(region, depth_lattice, bin_width)
            share = config.side_occluded_share
            if (image_left >= share) != (image_right >= share):
                # The image's right is +across where the axis points right.
                right_is_high = across_axis[0] >= 0
                top_hidden_end = 1 if (image_right >= share) == right_is_high else -1
    across_of_points = across_axis.astype(np.float32) @ points
    # Depth is measured level where the floor is known: along a ray pitched down to a near
    # chair, its back rest's top lies 0.1 m nearer than its foot, and the floor position
    # is what is wanted.
    depth_axis = _level(np.asarray(ray), floor) if floor is not None else np.asarray(ray)
    along_of_points = depth_axis.astype(np.float32) @ points
    sigma_depth = config.depth_noise_k * mode * mode
    back: tuple[float | None, float] | None = None
    to_centre = config.back_to_centre_m.get(detection.cls)
    if to_centre is not None and floor is not None and heights is not None:
        back = _back_rest_centre(points[2], across_of_points, along_of_points, heights,
                                 to_centre, sigma_depth, config.min_back_rest_width_m,
                                 math.cos(math.radians(config.max_back_rest_turn_deg)),
                                 config.face_on_back_rest_thickness_m,
                                 config.min_face_on_back_rest_width_m,
                                 config.back_rest_thickness_m)
    points[2] = along_of_points
    points[0] = across_of_points
    # The footprint from the spread across the line of sight, the height from the spread in
    # y (the image's vertical), the depth from the spread along the ray.
    k_low, k_high = _order_statistics(z.size)
    ordered = np.sort(points, axis=1)   # SIMD sort: faster than a two-rank partition
    radius = 0.5 * float(ordered[0, k_high] - ordered[0, k_low])
    height = float(ordered[1, k_high] - ordered[1, k_low])
    # The centre lies one footprint radius behind the nearest surface along the line of sight
    # (a box's front face, a chair's front legs, a person's chest): the mode itself may be the
    # front face (a box) or the back rest (a chair), so it cannot stand for the centre.
    # How deep it reaches: the visible depth extent (a box's top, a chair's seat and back) or,
    # seen flat-on, as deep as it is wide.
    near, far = float(ordered[2, k_low]), float(ordered[2, k_high])
    # The depth's own noise widens the spread along the ray: a flat back rest's 5th
    # percentile lies 1.6 σ in front of it (7 cm at 3 m), its 95th as far behind. Taken
    # out as for normal spreads (the seen spread is the surface's and the noise's in
    # quadrature), so a surface deep in itself, whose ends are not noise, keeps them.
    noise_spread = 0.5 * ((far - near) - _denoised_extent(far - near, sigma_depth,
                                                           _LOW_SHARE_Z))
    near, far = near + noise_spread, far - noise_spread
    half_depth = max(radius, 0.5 * (far - near))
    if top_across is not None:
        # A table is as wide as its top across the line of sight, and at least as deep.
        radius = max(radius, 0.5 * (top_across[1] - top_across[0]))
        if top_hidden_end and prior_half_width is not None:
            # One end of it is hidden (a desk behind the chairs at it, seen across a corner
            # of them): it is as wide as a typical table at least.
            radius = max(radius, prior_half_width)
        half_depth = max(half_depth, radius)
    shift = near + centre_offset * half_depth - float(depth_axis @ surface)
    centre = surface.astype(float) + shift * depth_axis
    seen_low, seen_high = float(ordered[0, k_low]), float(ordered[0, k_high])
    middle: float | None = None
    if top_across is not None:
        # A table is centred on its top across the line of sight: the legs and the top's
        # edge that face the camera, most of its pixels, show the part the chairs round it
        # leave in view, not where its middle is.
        middle = 0.5 * (top_across[0] + top_across[1])
        if top_hidden_end:
            # Its middle lies that half width in from the end that is seen.
            middle = top_across[0] + radius if top_hidden_end > 0 else top_across[1] - radius
    elif config.centre_across == CentreAcross.EXTENT:
        middle = 0.5 * (seen_low + seen_high)
    unseen_width = unseen_depth = 0.0
    whole = config.whole_half_width_m.get(detection.cls)
    if whole is not None and radius < whole:
        unseen_width = 2.0 * (whole - radius)   # part of it is hidden across the ray
    # What hides it, and on which side, matters only where its top (a table's) does not
    # already place it.
    if whole is not None and top_across is None:
        is_floor = None
        if floor is not None:
            def is_floor(r: NDArray[np.intp], c: NDArray[np.intp], d: NDArray[np.floating]
                         ) -> NDArray[np.bool_]:
                return floor.heights(across_of_col[c] * d, down_of_row[r] * d, d) \
                    <= config.floor_clearance_m
        beside = None
        if instances is not None and detection.mask is not None and detection.instance_mask:
            beside = instances[top:bottom:step, left:right:step] > lattice
        ends = _end_occlusion(lattice, depth_lattice, mode, bin_width, is_floor, beside,
                              _look_cells(config.occluder_gap_px, step))
        share = config.side_occluded_share
        if radius < whole:
            # Hidden by what is nearer beside one end, the background past the other?
            left = ends.left[0] >= share and ends.right[1] >= 0.5
            right = ends.right[0] >= share and ends.left[1] >= 0.5
            if left != right:
                # The image's right is +across where the axis points right.
                right_sign = 1.0 if across_axis[0] >= 0 else -1.0
                seen_end_is_high = (right_sign > 0) == left   # the end not hidden
                middle = seen_high - whole if seen_end_is_high else seen_low + whole
        whole_depth = max(half_depth, whole)
        if ends.bottom_near >= share and far - near < 2.0 * whole_depth:
            # Its foot is hidden (a chair behind its table, behind the chair in front of
            # it): how deep it reaches is not seen, and along the line of sight it is
            # uncertain by what is not. Not moved: taking what is seen for its far end put
            # it nearer than the near surface's offset does in 71 of the 84 frames where the
            # two differ (cafés, classrooms, lounge, row: 0.157 -> 0.211 m RMS).
            unseen_depth = 2.0 * whole_depth - (far - near)
    if middle is not None:
        centre = centre + (middle - float(across_axis @ centre)) * across_axis
    if back is not None:
        # The back rest found: it stands at the rear edge, whatever else is hidden (across
        # the line of sight only where all of it shows).
        if back[0] is not None:
            centre = centre + (back[0] - float(across_axis @ centre)) * across_axis
        centre = centre + (back[1] - float(depth_axis @ centre)) * depth_axis
    if floor is not None and role is ClassRole.SEAT \
            and floor.height(centre) > config.max_seat_height_m:
        return DropReason.TOO_HIGH
    sigma_pixel = config.pixel_sigma_px * mode / intrinsics.fx
    sigma_model = config.centre_sigma_share * half_depth
    # Fewer of the mask's pixels on the surface: more bleed or occlusion, less trust; and an
    # occluder right beside the mask (nearer depth just outside it) hides part of the object.
    quality = max(kept / count, 0.2)
    if _occluded(lattice, depth_lattice, mode, bin_width, step):
        quality *= config.occluded_quality
    along = (sigma_depth**2 + sigma_model**2 + (unseen_depth / 2) ** 2) / quality
    across = (sigma_pixel**2 + (sigma_model / 2) ** 2 + (unseen_width / 2) ** 2) / quality
    # The visible part (a chair's back, a person's torso) says little of where the object's
    # middle height is: the vertical is uncertain by a share of the object's height.
    vertical = across + (config.height_sigma_share * height) ** 2 / quality
    basis = _basis(ray)
    covariance = (basis * (across, vertical, along)) @ basis.T
    return Observation(t, detection.cls, role, detection.score, centre, covariance, radius,
                       height, area, detection_id, detection.true_object_id)


def project_all(detections: list[Detection], depth: NDArray[np.floating],
                intrinsics: PinholeLike, t: float = 0.0, config: ProjectionConfig | None = None,
                stats: ProjectionStats | None = None, roles: RoleConfig | None = None,
                floor: FloorPlane | None = None) -> list[Observation]:
    """Every detection projected (``detection_id``: its index in ``detections``); those
    dropped are counted in ``stats`` by reason."""
    observations = []
    for index, detection in enumerate(detections):
        if detection.mask is not None and detection.mask.shape != depth.shape[:2]:
            raise SemanticsError(
                f"the depth image is {depth.shape[1]}×{depth.shape[0]} but detection {index}'s "
                f"mask is {detection.mask.shape[1]}×{detection.mask.shape[0]}: colour and "
                "depth must be registered to the same size")
    instances = _instance_counts(detections, depth.shape[:2])
    for index, detection in enumerate(detections):
        result = project(detection, depth, intrinsics, t, index, config, roles, floor,
                         instances)
        if isinstance(result, DropReason):
            if stats is not None:
                stats.dropped[result] += 1
            continue
        if stats is not None:
            stats.kept += 1
        observations.append(result)
    return observations


_DEFAULT_CONFIG = ProjectionConfig()
_DEFAULT_ROLES = RoleConfig()
# The ring just outside a mask, two pixels wide, where an occluder would show.
_RING_KERNEL = np.ones((5, 5), dtype=np.uint8)
_LATTICE_RING_KERNEL = np.ones((3, 3), dtype=np.uint8)
# The spread of the points is taken between these percentiles (robust to stray pixels).
_LOW_SHARE, _HIGH_SHARE = 0.05, 0.95
# A back rest's ends along it: its points this many percent from either end, and how far the
# depth noise moves them (the standard normal's 98th percentile).
_END_LOW_PERCENT = 2.0
_END_Z = 2.054
_LOW_SHARE_Z = 1.645   # the standard normal's 95th percentile: how far noise moves the 5th
# A table top's extent: between its points this many from either end (a stray pixel or
# two does not stretch it; its far rows are few, and a share of the points would drop them).
_TOP_EXTENT_TRIM = 2


def _table_top(heights: NDArray[np.floating], floor: FloorPlane, config: ProjectionConfig
               ) -> NDArray[np.bool_] | None:
    """Which points are a table's top: those within ``top_band_m`` of its highest (the 95th
    height percentile); None when the camera is not at least ``min_top_view_m`` above it or
    fewer than ``min_top_points`` lie on it."""
    top = float(np.percentile(heights, 95))
    if floor.height_m - top < config.min_top_view_m:
        return None
    band = heights >= top - config.top_band_m
    if int(np.count_nonzero(band)) < config.min_top_points:
        return None
    return band


def _top_ends_hidden(region: NDArray[np.bool_], depth: NDArray[np.floating], bin_width: float
                     ) -> tuple[float, float]:
    """The shares of a table top's rows (``region``, on the lattice of ``depth``) whose left
    and whose right end have something nearer just past them — nearer than the top's own
    depth at that end by more than a depth bin, within three cells: a chair's back in front of
    the desk, not the background or the floor beyond it. (The top is a thin band seen at a
    grazing angle, its depth running along it: a single surface depth, as the mask's end test
    uses, would call a near end hidden and miss a far one's occluder.)"""
    rows, first, last = _row_ends(region)
    if rows.size == 0:
        return 0.0, 0.0
    width = region.shape[1]
    shares = []
    for ends, direction in ((first, -1), (last, 1)):
        limit = depth[rows, ends] - bin_width
        hidden = np.zeros(rows.size, dtype=bool)
        for offset in (1, 2, 3):
            cells = ends + direction * offset
            inside = (cells >= 0) & (cells < width)
            values = np.zeros(rows.size)
            values[inside] = depth[rows[inside], cells[inside]]
            hidden |= inside & (values > 0) & (values < limit)
        shares.append(float(np.count_nonzero(hidden)) / rows.size)
    return shares[0], shares[1]


def _row_ends(region: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp],
                                                  NDArray[np.intp]]:
    """The rows that hold any of ``region``, and each one's first and last column in it."""
    rows = np.flatnonzero(region.any(axis=1))
    by_row = region[rows]
    first = np.argmax(by_row, axis=1)
    last = region.shape[1] - 1 - np.argmax(by_row[:, ::-1], axis=1)
    return rows, first, last


def _window(detection: Detection, top: int, left: int, bottom: int, right: int
            ) -> NDArray[np.bool_]:
    """The detection's mask inside the window, or its box when the backend gives no mask."""
    if detection.mask is not None:
        return detection.mask[top:bottom, left:right]
    x1, y1, x2, y2 = detection.box
    window = np.zeros((bottom - top, right - left), dtype=bool)
    window[max(int(y1), 0) - top:min(int(np.ceil(y2)), bottom) - top,
           max(int(x1), 0) - left:min(int(np.ceil(x2)), right) - left] = True
    return window


def _truncated(window: NDArray[np.bool_], top: int, left: int, shape: tuple[int, int],
               edge: int, keep_cut_at_top: bool = False) -> bool:
    """Whether the mask (its ``window`` at ``top``, ``left``) has pixels within ``edge`` pixels
    of the image border (of the other three, with ``keep_cut_at_top``). Only a window that
    reaches that band needs looking at."""
    height_px, width_px = shape
    rows, cols = window.shape
    near_top, near_left = edge - top, edge - left
    near_bottom, near_right = top + rows - (height_px - edge), left + cols - (width_px - edge)
    return bool((not keep_cut_at_top and near_top > 0 and window[:near_top].any())
                or (near_bottom > 0 and window[rows - near_bottom:].any())
                or (near_left > 0 and window[:, :near_left].any())
                or (near_right > 0 and window[:, cols - near_right:].any()))


def _lattice_lines(origin: int, step: int, count: int, low: float, high: float,
                   size: int) -> int:
    """How many of the lattice's ``count`` lines (at ``origin + k·step``) lie in the box's
    span [low, high) of an image ``size`` pixels across (at least one)."""
    start, stop = max(int(low), 0), min(math.ceil(high), size)
    positions = origin + step * np.arange(count)
    return max(1, int(np.count_nonzero((positions >= start) & (positions < stop))))


def _both(first: Callable[[NDArray[np.bool_]], bool],
          second: Callable[[NDArray[np.bool_]], bool]) -> Callable[[NDArray[np.bool_]], bool]:
    return lambda members: first(members) and second(members)


def _denoised_extent(seen: float, sigma: float, z: float) -> float:
    """An extent between two percentiles (``z`` standard deviations from the middle each)
    with Gaussian noise of ``sigma`` taken out, as spreads in quadrature."""
    spread = seen / (2.0 * z)
    return 2.0 * z * math.sqrt(max(spread * spread - sigma * sigma, 0.0))


def _order_statistics(count: int) -> tuple[int, int]:
    """The sample ranks of the low and high percentiles among ``count`` sorted samples."""
    return round(_LOW_SHARE * (count - 1)), round(_HIGH_SHARE * (count - 1))


def _occluded(region: NDArray[np.bool_], depth: NDArray[np.floating], mode: float,
              bin_width: float, step: int = 1) -> bool:
    """Whether something nearer touches the mask on a fifth or more of its outline.

    ``region`` and ``depth`` may be sampled every ``step`` pixels: the ring is then one
    lattice cell wide, which is at least two pixels.
    """
    inside = np.ascontiguousarray(region).view(np.uint8)  # cv2 needs contiguous 8-bit
    grown = cv2.dilate(inside, _RING_KERNEL if step == 1 else _LATTICE_RING_KERNEL) > inside
    ring = depth[grown]
    valid = ring > 0
    total = int(np.count_nonzero(valid))
    if total == 0:
        return False
    nearer = int(np.count_nonzero(valid & (ring < mode - 3 * bin_width)))
    return nearer >= 0.2 * total


def _level(direction: NDArray[np.float64], floor: FloorPlane) -> NDArray[np.float64]:
    """``direction`` made level (its part along the floor's normal removed), unit length."""
    up = np.asarray(floor.normal, dtype=float)
    flat = direction - float(direction @ up) * up
    return flat / np.linalg.norm(flat)


def _back_rest_centre(depths: NDArray[np.float32], across: NDArray[np.float32],
                      along: NDArray[np.float32], heights: NDArray[np.floating],
                      to_centre: float, sigma_depth: float, min_width: float = 0.0,
                      min_facing: float = 0.8, face_on_thickness: float = 0.0,
                      min_face_on_width: float = 0.0, back_thickness: float = 0.0
                      ) -> tuple[float | None, float] | None:
    """A backed seat's centre from its back rest, as (across, level along) coordinates, or
    None where no back rest shows. ``depths`` are the points' camera depths, ``across`` and
    ``along`` their level coordinates across and along the line of sight.

    The back rest is what stands above the seat: the points in the top third of the
    object's height. Seen from any side it is a thin upright slab along the footprint's
    rear edge, so on the floor its points lie along a line (their spread across the line,
    the depth noise taken out, under a third of that along it); the seat and legs lie to
    one side of it (or, none seen beside it, hidden behind it), and the centre ``to_centre``
    from the line's middle on that side; a "slab" shorter than ``min_width`` is a back post
    seen edge-on, not a back rest, unless it faces the camera as thin as a back rest is
    (``face_on_thickness``, at least ``min_face_on_width`` wide: a back rest partly hidden;
    then only its along coordinate is given, the across one None); with no seat seen beside
    it, the seat is taken to lie behind it where the slab faces the camera within
    ``min_facing`` (the cosine: its normal's share along the line of sight). The trimmed
    extents the other estimates use lean
    to what has most pixels (the back rest seen from the front put a chair 0.1–0.2 m too
    far; seen from behind, a classroom's chairs 0.13 m too near); its own middle does not.
    """
    top = float(np.percentile(heights, 98))
    high = heights > top * (2.0 / 3.0)
    low = ~high
    if np.count_nonzero(high) < 12 or np.count_nonzero(low) < 12 or top < 0.6:
        return None
    plan = np.vstack([across[high], along[high]]).astype(float)   # on the floor plan
    # Each pixel weighs the area it covers (∝ depth²): the image holds more pixels per
    # square metre of the near end of a slab running away from the camera.
    weights = np.square(depths[high].astype(float))
    mean = np.average(plan, axis=1, weights=weights)
    cov = np.cov(plan, aweights=weights)
    cov[1, 1] = max(cov[1, 1] - sigma_depth**2, 1e-6)   # the noise is along the ray
    values, vectors = np.linalg.eigh(cov)
    normal, direction = vectors[:, 0], vectors[:, 1]
    # Its ends along it: the middle is halfway between them (the near end of a slab seen at
    # a slant holds far more pixels per metre than the far end: a mean leans to it, 0.1 m at
    # 1.5 m).
    ends = np.percentile(direction @ plan, (_END_LOW_PERCENT, 100.0 - _END_LOW_PERCENT))
    # How long it is, the depth noise taken out: the noise runs along the ray and widens the
    # ends by its share along the slab. A back post or a back rest seen edge-on, a few
    # centimetres deep, spreads 4 σ along the ray by the noise alone (0.24 m at 4 m) and
    # passed for a back rest running away from the camera, its near edge taken for the
    # middle. (A chair side-on 4.5 m out: 0.14 -> 0.12 m near. What is left is a back rest
    # that does run away from the camera, its near edge holding most of its pixels.)
    length = _denoised_extent(float(ends[1] - ends[0]), sigma_depth * abs(float(direction[1])),
                              _END_Z)
    # Spreads' ratio 1:3 or rounder, or the depth noise accounting for more than the spread
    # along the line of sight holds (a real chair's 0.3 m blob was put 0.24 m off by its
    # "turn"), is no slab to read a turn from; one shorter than ``min_width`` is a back post.
    if values[0] > values[1] / 9.0 or values[0] < 0.0 or length < min_width:
        # A back rest facing the camera with part of it hidden is short, but as thin along
        # the line of sight as a back rest is.
        if face_on_thickness <= 0.0 or cov[1, 1] > face_on_thickness**2:
            return None
        normal, direction = np.array([0.0, 1.0]), np.array([1.0, 0.0])
        ends = np.percentile(plan[0], (2.0, 98.0))
        if float(ends[1] - ends[0]) < min_face_on_width:
            return None
        partial = True   # its middle across is not the seat's: what is hidden says that
    else:
        partial = False
    mean = 0.5 * float(ends[0] + ends[1]) * direction + float(mean @ normal) * normal
    low_weights = np.square(depths[low].astype(float))
    low_mean = np.array([np.average(across[low], weights=low_weights),
                         np.average(along[low], weights=low_weights)])
    offset = float((low_mean - mean) @ normal)
    if abs(offset) < 0.5 * to_centre:
        # No seat to either side: it is behind the back rest, hidden by it (a camera above
        # a seat in front of the back rest sees it) — where it is seen from behind.
        if abs(float(normal[1])) < min_facing or low_mean[1] < mean[1]:
            return None   # seen from the side, or something low in front of it
        offset = float(normal[1])   # the side away from the camera (+ along)
    centre = mean + math.copysign(to_centre, offset) * normal
    # What is seen of it is its face toward the camera; its middle, from which the centre is
    # measured, lies half ``back_thickness`` behind (seen from the front or from behind
    # alike, a chair 4.5 m out had been put that much near: 0.025 m).
    centre = centre + math.copysign(0.5 * back_thickness, float(normal[1])) * normal
    return (None if partial else float(centre[0])), float(centre[1])


@dataclass(frozen=True)
class _EndOcclusion:
    """What borders the mask just past its ends: shares of the rows (for the left and right
    ends) and of the columns (for the bottom end) where it is nearer than the surface, or
    farther."""

    left: tuple[float, float]
    right: tuple[float, float]
    bottom_near: float


def _end_occlusion(region: NDArray[np.bool_], depth: NDArray[np.floating], mode: float,
                   bin_width: float, is_floor: Callable[[NDArray[np.intp], NDArray[np.intp],
                                                          NDArray[np.floating]],
                                                         NDArray[np.bool_]] | None,
                   beside: NDArray[np.bool_] | None = None, look_cells: int = 3
                   ) -> _EndOcclusion:
    """``region`` and ``depth`` on the same lattice; ``is_floor`` tells the floor's cells
    (by lattice row, column and depth), which lie nearer just below anything on it and hide
    nothing; ``beside``, the cells of other objects' instance masks, which hide what they
    border unless they lie beyond the surface. ``look_cells`` past each end are looked at: the
    camera drops the flying pixels at a depth jump, the edge's own pixels are mixed, and two
    masks that touch lie apart by what each lost at its edge."""
    nearer, farther = mode - 3 * bin_width, mode + 3 * bin_width
    height, width = region.shape

    def shares(lines: NDArray[np.intp], ends: NDArray[np.intp], step: int, along_rows: bool
               ) -> tuple[float, float]:
        near = np.zeros(lines.size, dtype=bool)
        far = np.zeros(lines.size, dtype=bool)
        limit = width if along_rows else height
        for offset in range(1, look_cells + 1):
            cells = ends + step * offset
            inside = (cells >= 0) & (cells < limit)
            values = np.zeros(lines.size)
            rows, cols = (lines, cells) if along_rows else (cells, lines)
            values[inside] = depth[rows[inside], cols[inside]]
            closer = inside & (values > 0) & (values < nearer)
            if is_floor is not None and closer.any():
                closer[closer] = ~is_floor(rows[closer], cols[closer], values[closer])
            if beside is not None:
                other = np.zeros(lines.size, dtype=bool)
                other[inside] = beside[rows[inside], cols[inside]]
                closer |= other & (values > 0) & (values < mode + bin_width)
            near |= closer
            # No depth counts as the background: beyond the camera's range (6 m) there is
            # none, and at 5 m a surface must lie 1 m further (3 bins) to count as farther
            # — the wall behind a far chair rarely does.
            far |= inside & ((values > farther) | (values <= 0))
        far &= ~near
        return (float(np.count_nonzero(near)) / max(lines.size, 1),
                float(np.count_nonzero(far)) / max(lines.size, 1))

    rows, first, last = _row_ends(region)
    cols = np.flatnonzero(region.any(axis=0))
    if rows.size == 0:
        return _EndOcclusion((0.0, 0.0), (0.0, 0.0), 0.0)
    lowest = height - 1 - np.argmax(region[::-1, cols], axis=0)
    return _EndOcclusion(shares(rows, first, -1, True), shares(rows, last, 1, True),
                         shares(cols, lowest, 1, False)[0])


def _look_cells(gap_px: int, step: int) -> int:
    """How many cells of a lattice of ``step`` pixels cover ``gap_px`` past an end: three at
    least (the edge's mixed pixels and the camera's dropped ones at a depth jump)."""
    return max(3, math.ceil(gap_px / step))


def _instance_counts(detections: Sequence[Detection], shape: tuple[int, ...]
                     ) -> NDArray[np.uint8] | None:
    """How many of the detections' instance masks cover each pixel; None where none has
    one (a box or a class mask says nothing of where one object ends). The masks are
    ``shape``'s (``project_all`` checks)."""
    counts = None
    for detection in detections:
        if detection.mask is None or not detection.instance_mask:
            continue
        if counts is None:
            counts = np.zeros(shape, dtype=np.uint8)
        counts += detection.mask
    return counts


def _basis(ray: tuple[float, float, float]) -> NDArray[np.float64]:
    """Columns: a horizontal-ish unit vector across the ray, the other one, then the ray."""
    x, y, z = ray
    if abs(y) < 0.9:  # (0, 1, 0) × ray
        norm = math.hypot(z, x)
        first = (z / norm, 0.0, -x / norm)
    else:             # (1, 0, 0) × ray
        norm = math.hypot(z, y)
        first = (0.0, -z / norm, y / norm)
    second = (y * first[2] - z * first[1], z * first[0] - x * first[2],
              x * first[1] - y * first[0])
    return np.array([[first[0], second[0], x], [first[1], second[1], y],
                     [first[2], second[2], z]])
