"""Detector boxes → object masks, from a class segmentation (``semantics.segmenter``).

A segmenter labels classes, a detector finds instances: inside a detection's box, the pixels
of the detection's class (mapped COCO → VOC) are its mask. Where the segmenter finds too
few of them (a dark office chair, a class it does not know), the detection keeps its box and
the projection takes the nearest surface in it — unless the segmenter sees another class it
knows over most of the box (the detector named the monitor a chair), or the detector itself
was unsure. Two boxes of different classes over the same
object (YOLOX calls a couch "chair" and "couch" at once, a monitor "tv" and "laptop") are one
object: the class the segmenter sees more of in their overlap wins, else the higher score.
Pure functions, and the stage that runs them behind a detector.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from semantics.config import SegmenterSettings
from semantics.detector import Detection, Detector

logger = logging.getLogger(__name__)


class MaskOutcome(StrEnum):
    DETECTOR = "the detector's own mask"
    SEGMENTER = "segmenter mask"
    TOO_FEW_PIXELS = "box: the segmenter found too few of its pixels"
    UNMAPPED = "box: a class the segmenter does not know"
    DISAGREES = "the segmenter sees another class over the box"
    UNCONFIRMED = "a low score the segmenter does not confirm"
    DUPLICATE = "a box of another class over the same object"


DROPPED = frozenset({MaskOutcome.DUPLICATE, MaskOutcome.DISAGREES, MaskOutcome.UNCONFIRMED})


@dataclass
class MaskStats:
    outcomes: Counter[MaskOutcome] = field(default_factory=Counter)


class Segmenter(Protocol):
    labels: list[str]

    def segment(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]: ...


def _clipped_box(box: tuple[float, float, float, float], shape: tuple[int, int]
                 ) -> tuple[int, int, int, int]:
    height, width = shape
    x1, y1, x2, y2 = box
    return (max(int(x1), 0), max(int(y1), 0), min(int(np.ceil(x2)), width),
            min(int(np.ceil(y2)), height))


def box_iou(a: tuple[float, float, float, float], b: tuple[float, float, float, float]
            ) -> float:
    width = min(a[2], b[2]) - max(a[0], b[0])
    height = min(a[3], b[3]) - max(a[1], b[1])
    if width <= 0 or height <= 0:
        return 0.0
    overlap = width * height
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - overlap
    return overlap / union if union > 0 else 0.0


def segmenter_class_ids(labels: list[str], settings: SegmenterSettings) -> dict[str, int]:
    """COCO class → the segmenter's class id, for the mapped classes it has."""
    return {coco: labels.index(voc) for coco, voc in settings.voc_classes.items()
            if voc in labels}


def class_pixels(classes: NDArray[np.uint8], class_id: int,
                 box: tuple[float, float, float, float]) -> int:
    x1, y1, x2, y2 = _clipped_box(box, classes.shape[:2])
    return int(np.count_nonzero(classes[y1:y2, x1:x2] == class_id))


def resolve_duplicates(detections: list[Detection], iou_threshold: float,
                       classes: NDArray[np.uint8] | None = None,
                       class_ids: dict[str, int] | None = None) -> list[bool]:
    """Which detections to keep: of two boxes of different classes overlapping by
    ``iou_threshold`` or more, the one whose class the segmenter sees more of in their
    overlap (the higher score where it sees neither, or there is no segmentation)."""
    keep = [True] * len(detections)
    order = sorted(range(len(detections)), key=lambda i: -detections[i].score)
    for rank, i in enumerate(order):
        if not keep[i]:
            continue
        for j in order[rank + 1:]:
            a, b = detections[i], detections[j]
            if not keep[j] or a.cls == b.cls or box_iou(a.box, b.box) < iou_threshold:
                continue
            overlap = (max(a.box[0], b.box[0]), max(a.box[1], b.box[1]),
                       min(a.box[2], b.box[2]), min(a.box[3], b.box[3]))
            votes = [0, 0]
            if classes is not None and class_ids is not None:
                votes = [class_pixels(classes, class_ids[d.cls], overlap)
                         if d.cls in class_ids else 0 for d in (a, b)]
            if votes[1] > votes[0]:
                keep[i] = False
                break
            keep[j] = False
    return keep


def segmenter_masks(detections: list[Detection], classes: NDArray[np.uint8],
                    class_ids: dict[str, int], settings: SegmenterSettings
                    ) -> tuple[list[Detection], list[MaskOutcome]]:
    """Each detection with its mask from the class segmentation (or its box kept, when the
    segmenter finds too few of its pixels), duplicates across classes dropped; the outcome of
    every input detection, in order."""
    keep = resolve_duplicates(detections, settings.duplicate_iou, classes, class_ids)
    kept: list[Detection] = []
    outcomes: list[MaskOutcome] = []
    for detection, wanted in zip(detections, keep, strict=True):
        if not wanted:
            outcomes.append(MaskOutcome.DUPLICATE)
            continue
        outcome, mask = _mask_of(detection, classes, class_ids, settings)
        outcomes.append(outcome)
        if outcome in DROPPED:
            continue
        kept.append(detection if mask is None
                    else replace(detection, mask=mask, instance_mask=False))
    return kept, outcomes


def _mask_of(detection: Detection, classes: NDArray[np.uint8], class_ids: dict[str, int],
             settings: SegmenterSettings) -> tuple[MaskOutcome, NDArray[np.bool_] | None]:
    if detection.mask is not None:
        return MaskOutcome.DETECTOR, None
    class_id = class_ids.get(detection.cls)
    if class_id is None:
        return MaskOutcome.UNMAPPED, None
    x1, y1, x2, y2 = _clipped_box(detection.box, classes.shape[:2])
    window = classes[y1:y2, x1:x2]
    inside = window == class_id
    count = int(np.count_nonzero(inside))
    box_area = max((x2 - x1) * (y2 - y1), 1)
    # Another class over most of the box: the detector has named the monitor a chair, or
    # drawn a person's box round the desk in front of them.
    others = box_area - count - int(np.count_nonzero(window == 0))
    if others >= settings.disagree_box_share * box_area and others >= 2 * count:
        return MaskOutcome.DISAGREES, None
    if detection.score < settings.min_box_score \
            and count < settings.confirm_box_share * box_area:
        # A detector unsure of it and a segmenter that sees little of it: neither confirms.
        return MaskOutcome.UNCONFIRMED, None
    if count < max(settings.min_mask_pixels, settings.min_box_share * box_area):
        if detection.score < settings.min_box_score:
            return MaskOutcome.UNCONFIRMED, None
        return MaskOutcome.TOO_FEW_PIXELS, None
    mask = np.zeros(classes.shape[:2], dtype=bool)
    mask[y1:y2, x1:x2] = inside
    return MaskOutcome.SEGMENTER, mask


class MaskedDetector:
    """A detector followed by the segmenter: detections with masks (``detect``), the
    outcomes counted in ``stats``."""

    def __init__(self, detector: Detector, segmenter: Segmenter,
                 settings: SegmenterSettings | None = None) -> None:
        self.detector = detector
        self.segmenter = segmenter
        self.settings = settings or SegmenterSettings()
        self.class_ids = segmenter_class_ids(segmenter.labels, self.settings)
        self.stats = MaskStats()
        self.last_outcomes: list[MaskOutcome] = []
        # The last frame's detections this stage dropped, with why.
        self.last_dropped: list[tuple[Detection, MaskOutcome]] = []

    def detect(self, image: NDArray[np.uint8]) -> list[Detection]:
        """The detections with their masks; what became of each (``last_outcomes``, and
        ``last_dropped``: those dropped, with why) stays readable until the next call. One
        thread calls it (the loop's, or the detection worker's)."""
        self.last_outcomes, self.last_dropped = [], []
        detections = self.detector.detect(image)
        if all(detection.mask is not None for detection in detections):
            outcomes = [MaskOutcome.DETECTOR] * len(detections)
            kept = detections
        else:
            kept, outcomes = segmenter_masks(detections, self.segmenter.segment(image),
                                             self.class_ids, self.settings)
        self.stats.outcomes.update(outcomes)
        self.last_outcomes = outcomes
        self.last_dropped = [(detection, outcome) for detection, outcome
                             in zip(detections, outcomes, strict=True) if outcome in DROPPED]
        return kept
