"""A semantic segmenter on the CPU: DeepLabV3-MobileNetV2 (PASCAL VOC), 8-bit TFLite, run
with ``ai-edge-litert``.

The model labels classes, not instances; inside a detector's box its class's pixels are that
object's mask (``semantics.masks``). Pre- and post-processing as the model was trained
(``shared/data/segmenter/README.md``): an aspect-preserving resize into its square input
with zero padding, raw 0–255 RGB (its input quantisation is the identity on them); the
output is already the argmax, cropped back and resized to the frame by nearest neighbour.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from semantics.detector import DetectorUnavailableError

logger = logging.getLogger(__name__)


class SegmenterUnavailableError(DetectorUnavailableError):
    """The segmenter's model file or runtime package is missing or unusable."""


def load_labels(path: Path) -> list[str]:
    """Class labels, one a line, index = class id; the list ends at the first blank line
    (the VOC file carries a note after it)."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise SegmenterUnavailableError(f"cannot read segmenter labels {path}: {exc}") from exc
    labels = []
    for line in lines:
        if not line.strip():
            break
        labels.append(line.strip())
    if len(labels) < 2:
        raise SegmenterUnavailableError(f"{path} lists no segmentation labels")
    return labels


def _interpreter_class() -> Any:
    if importlib.util.find_spec("ai_edge_litert") is None:
        raise SegmenterUnavailableError(
            "the segmenter needs the TFLite runtime: pip install ai-edge-litert (or set "
            "semantics.segmenter.kind: none to project detector boxes without masks)")
    try:
        return importlib.import_module("ai_edge_litert.interpreter").Interpreter
    except (ImportError, AttributeError) as exc:   # installed, but broken
        raise SegmenterUnavailableError(
            f"the TFLite runtime (ai-edge-litert) does not load: {exc}") from exc


class DeepLabSegmenter:
    """Image → per-pixel class ids (``labels`` names them)."""

    def __init__(self, model: Path | str, labels: list[str] | Path | str,
                 threads: int = 1) -> None:
        model = Path(model)
        if not model.is_file():
            raise SegmenterUnavailableError(f"segmenter model not found: {model}")
        interpreter_class = _interpreter_class()
        try:
            self.interpreter = interpreter_class(model_path=str(model), num_threads=threads)
            self.interpreter.allocate_tensors()
        except (ValueError, RuntimeError) as exc:
            raise SegmenterUnavailableError(
                f"{model} is not a TFLite model the runtime can load: {exc}") from exc
        inputs = self.interpreter.get_input_details()
        outputs = self.interpreter.get_output_details()
        if len(inputs) != 1:
            raise SegmenterUnavailableError(
                f"{model} is not a DeepLab segmenter: it takes {len(inputs)} inputs, not one "
                "image")
        [source] = inputs
        shape = tuple(int(v) for v in source["shape"])
        if (len(shape) != 4 or shape[0] != 1 or shape[1] != shape[2] or shape[3] != 3
                or source["dtype"] != np.uint8 or len(outputs) != 1
                or tuple(int(v) for v in outputs[0]["shape"]) != shape[:3]):
            raise SegmenterUnavailableError(
                f"{model} is not a DeepLab segmenter: input {shape} {source['dtype']}, outputs "
                f"{[tuple(o['shape']) for o in outputs]} (expected a [1, S, S, 3] uint8 input "
                "and one [1, S, S] class-id output)")
        self.size = shape[1]
        self._input, self._output = int(source["index"]), int(outputs[0]["index"])
        self.labels = labels if isinstance(labels, list) else load_labels(Path(labels))

    def class_id(self, label: str) -> int | None:
        return self.labels.index(label) if label in self.labels else None

    def segment(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """Class ids (H×W) of a BGR image (as ``cv2.imread`` gives it)."""
        if image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"expected an H×W×3 BGR image, got shape {image.shape}")
        height, width = image.shape[:2]
        scale = self.size / max(height, width)
        inner_h, inner_w = round(height * scale), round(width * scale)
        canvas = np.zeros((1, self.size, self.size, 3), dtype=np.uint8)
        canvas[0, :inner_h, :inner_w] = cv2.resize(image, (inner_w, inner_h),
                                                   interpolation=cv2.INTER_LINEAR)[:, :, ::-1]
        self.interpreter.set_tensor(self._input, canvas)
        self.interpreter.invoke()
        classes = self.interpreter.get_tensor(self._output)[0, :inner_h, :inner_w]
        return np.asarray(cv2.resize(classes.astype(np.uint8), (width, height),
                                     interpolation=cv2.INTER_NEAREST), dtype=np.uint8)
