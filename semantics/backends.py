"""The other two backends — torch and simulated — and the factory that picks one by name.

Every backend answers ``detect(frame)`` with :class:`~semantics.detector.Detection` objects;
switching is one configuration value (``semantics.config.DetectorSettings.kind``).
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from semantics.config import DetectorSettings, SegmenterKind, SegmenterSettings, SegmenterWidth
from semantics.detector import Detection, Detector, DetectorKind, DetectorUnavailableError
from semantics.masks import MaskedDetector
from semantics.models import ModelFile, find_model
from semantics.opencv_backend import OpenCvYoloxDetector, load_class_names
from semantics.segmenter import DeepLabSegmenter

logger = logging.getLogger(__name__)

# torchvision's COCO detection models number 91 categories (with gaps): index → name.
TORCHVISION_COCO = [
    "__background__", "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train",
    "truck", "boat", "traffic light", "fire hydrant", "N/A", "stop sign", "parking meter",
    "bench", "bird", "cat", "dog", "horse", "sheep", "cow", "elephant", "bear", "zebra",
    "giraffe", "N/A", "backpack", "umbrella", "N/A", "N/A", "handbag", "tie", "suitcase",
    "frisbee", "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove",
    "skateboard", "surfboard", "tennis racket", "bottle", "N/A", "wine glass", "cup", "fork",
    "knife", "spoon", "bowl", "banana", "apple", "sandwich", "orange", "broccoli", "carrot",
    "hot dog", "pizza", "donut", "cake", "chair", "couch", "potted plant", "bed", "N/A",
    "dining table", "N/A", "N/A", "toilet", "N/A", "tv", "laptop", "mouse", "remote",
    "keyboard", "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "N/A",
    "book", "clock", "vase", "scissors", "teddy bear", "hair drier", "toothbrush",
]


def _torch() -> Any:
    if importlib.util.find_spec("torch") is None:
        raise DetectorUnavailableError(
            "the torch backend needs PyTorch: pip install 'seatcane[torch]' (torch==2.13.0)")
    return importlib.import_module("torch")


class TorchDetector:
    """A TorchScript detection model, or torchvision's Mask R-CNN (the paper's detector).

    The model takes a list of float RGB images (3×H×W, 0–1) and returns, per image, a dict
    with ``boxes`` (N×4, x1 y1 x2 y2), ``labels`` (N), ``scores`` (N) and optionally
    ``masks`` (N×1×H×W, 0–1), as torchvision's detection models do; a scripted torchvision
    model's ``(losses, detections)`` pair is accepted too. Runs on CUDA when there is one.
    """

    def __init__(self, model: Any, class_names: list[str], score_threshold: float = 0.5,
                 mask_threshold: float = 0.5, device: str | None = None) -> None:
        torch = _torch()
        self.torch = torch
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        self.model = model.to(self.device).eval()
        self.names = class_names
        self.score_threshold = score_threshold
        self.mask_threshold = mask_threshold

    @classmethod
    def from_torchscript(cls, path: Path | str, class_names: list[str] | Path | str,
                         **kwargs: Any) -> TorchDetector:
        path = Path(path)
        if not path.is_file():
            raise DetectorUnavailableError(
                f"TorchScript model not found: {path} (export one with torch.jit.script or "
                "torch.jit.trace, e.g. a torchvision detection model)")
        torch = _torch()
        names = class_names if isinstance(class_names, list) else \
            load_class_names(Path(class_names))
        return cls(torch.jit.load(str(path), map_location="cpu"), names, **kwargs)

    @classmethod
    def mask_rcnn(cls, weights_path: Path | str, **kwargs: Any) -> TorchDetector:
        """torchvision's Mask R-CNN (ResNet-50 FPN) with weights from a local file."""
        if importlib.util.find_spec("torchvision") is None:
            raise DetectorUnavailableError(
                "Mask R-CNN needs torchvision; its PyPI wheel does not load beside torch "
                "2.13.0 here: install torch==2.14.1 torchvision==0.29.1 together")
        weights_path = Path(weights_path)
        if not weights_path.is_file():
            raise DetectorUnavailableError(
                f"Mask R-CNN weights not found: {weights_path} (torchvision's "
                "maskrcnn_resnet50_fpn COCO weights, saved as a state dict)")
        torch = _torch()
        detection = importlib.import_module("torchvision.models.detection")
        model = detection.maskrcnn_resnet50_fpn(weights=None, weights_backbone=None)
        model.load_state_dict(torch.load(str(weights_path), map_location="cpu"))
        return cls(model, TORCHVISION_COCO, **kwargs)

    def detect(self, image: NDArray[np.uint8]) -> list[Detection]:
        """Detections in a BGR image (as ``cv2.imread`` gives it)."""
        torch = self.torch
        rgb = np.ascontiguousarray(image[:, :, ::-1]).astype(np.float32) / 255.0
        tensor = torch.from_numpy(rgb).permute(2, 0, 1).to(self.device)
        with torch.no_grad():
            output = self.model([tensor])
        if isinstance(output, tuple):  # scripted torchvision models: (losses, detections)
            output = output[1]
        result = output[0]
        boxes = result["boxes"].cpu().numpy()
        labels = result["labels"].cpu().numpy()
        scores = result["scores"].cpu().numpy()
        masks = result["masks"].cpu().numpy()[:, 0] if "masks" in result else None
        detections = []
        for i in np.flatnonzero(scores >= self.score_threshold):
            label = int(labels[i])
            name = self.names[label] if 0 <= label < len(self.names) else f"class {label}"
            mask = masks[i] >= self.mask_threshold if masks is not None else None
            detections.append(Detection(name, float(scores[i]),
                                        tuple(float(v) for v in boxes[i]),  # type: ignore[arg-type]
                                        mask))
        detections.sort(key=lambda d: -d.score)
        return detections


class SimulatedBackend:
    """The simulator's detector behind the same interface. ``frame`` is the simulator's
    camera image (with its instance labels); ``detector`` anything with ``detect(frame)``
    returning detections with ``cls``, ``score``, ``box``, ``mask``, ``true_object_id``."""

    def __init__(self, detector: Any) -> None:
        self.detector = detector

    def detect(self, frame: Any) -> list[Detection]:
        return [Detection(d.cls, float(d.score), tuple(d.box), d.mask, d.true_object_id)
                for d in self.detector.detect(frame)]


def make_detector(settings: DetectorSettings | None = None,
                  simulated: Any = None, segmenter: SegmenterSettings | None = None) -> Any:
    """The configured backend: ``opencv``, ``torch`` (a TorchScript file at ``model_path``)
    or ``simulated`` (pass the simulator's detector). A real backend is followed by the
    configured segmenter (``segmenter``; none when not given), which gives masks to the
    boxes that have none; the simulator's detections have their own."""
    settings = settings or DetectorSettings()
    builders: dict[DetectorKind, Callable[[], Any]] = {
        DetectorKind.OPENCV: lambda: OpenCvYoloxDetector(
            find_model(ModelFile.DETECTOR, settings.model_path),
            find_model(ModelFile.DETECTOR_NAMES, settings.class_names_path),
            settings.input_size, settings.score_threshold, settings.nms_threshold),
        DetectorKind.TORCH: lambda: TorchDetector.from_torchscript(
            _required(settings.model_path, "semantics.detector.model_path (a TorchScript "
                      "file)"),
            find_model(ModelFile.DETECTOR_NAMES, settings.class_names_path),
            score_threshold=settings.score_threshold),
        DetectorKind.SIMULATED: lambda: _simulated(simulated),
    }
    detector = builders[settings.kind]()
    if settings.kind == DetectorKind.SIMULATED or segmenter is None \
            or segmenter.kind == SegmenterKind.NONE:
        return detector
    return with_segmenter(detector, segmenter)


def make_segmenter(settings: SegmenterSettings) -> DeepLabSegmenter:
    """The configured segmenter's model, found by the search order."""
    return DeepLabSegmenter(find_model(segmenter_file(settings), settings.model_path),
                            find_model(ModelFile.SEGMENTER_LABELS, settings.labels_path),
                            settings.threads)


def segmenter_file(settings: SegmenterSettings) -> ModelFile:
    """The model file of the configured width."""
    return ModelFile.SEGMENTER if settings.width == SegmenterWidth.FULL \
        else ModelFile.SEGMENTER_HALF_WIDTH


def with_segmenter(detector: Detector, settings: SegmenterSettings) -> MaskedDetector:
    return MaskedDetector(detector, make_segmenter(settings), settings)


def _required(path: Path | None, what: str) -> Path:
    if path is None:
        raise DetectorUnavailableError(f"the torch backend needs {what}")
    return path


def _simulated(detector: Any) -> SimulatedBackend:
    if detector is None:
        raise DetectorUnavailableError("the simulated backend needs the simulator's detector")
    return SimulatedBackend(detector)
