"""Detectors behind one interface: image → detections (COCO class, score, box, mask).

Backends, chosen by name (:class:`DetectorKind`): ``opencv`` (an ONNX model through
``cv2.dnn``, the CPU default for a laptop: YOLOX with its real letterbox, decoding and NMS),
``torch`` (torchvision Mask R-CNN, as in the paper, or any TorchScript detection model; CUDA
when present; the optional extra ``seatcane[torch]``) and ``simulated`` (the simulator's
detector, so the pipeline runs without a model). Model files are given by path; nothing is
downloaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from semantics.errors import SemanticsError


class DetectorKind(StrEnum):
    OPENCV = "opencv"
    TORCH = "torch"
    SIMULATED = "simulated"


@dataclass
class Detection:
    """One detected object in image coordinates."""

    cls: str                                  # COCO class name
    score: float
    box: tuple[float, float, float, float]    # x1, y1, x2, y2 in pixels
    mask: NDArray[np.bool_] | None = None     # H×W instance mask, when the backend gives one
    true_object_id: str | None = None         # simulation only: the venue object it came from
    # False for a class mask cut out by the box (``semantics.masks``): it holds every object
    # of the class in the box, the neighbouring chair too, so it is projected as a box is.
    instance_mask: bool = True

    def region(self, shape: tuple[int, int]) -> NDArray[np.bool_]:
        """The mask, or the box as a mask when the backend gives none."""
        if self.mask is not None:
            return self.mask
        height, width = shape
        x1, y1, x2, y2 = self.box
        region = np.zeros((height, width), dtype=bool)
        region[max(int(y1), 0):min(int(np.ceil(y2)), height),
               max(int(x1), 0):min(int(np.ceil(x2)), width)] = True
        return region


class Detector(Protocol):
    """What every backend does: a BGR (or RGB, as the backend documents) image → detections."""

    def detect(self, image: NDArray[np.uint8]) -> list[Detection]: ...


class DetectorUnavailableError(SemanticsError):
    """A backend's model file or package is missing."""
