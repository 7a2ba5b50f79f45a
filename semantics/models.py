"""Where model files are found: model files are never part of the project, so a tool finds
them as real tools do, in a documented order (README, "Models"):

1. the path in the configuration (``semantics.detector.model_path`` …), when one is set —
   it must exist, nothing else is tried;
2. each folder in the environment variable ``SEATCANE_MODELS`` (``:``-separated);
3. the user's data folder, ``$XDG_DATA_HOME/seatcane/models`` (``~/.local/share/…``);
4. in a development checkout, the shared data folder beside the repository
   (``../shared/data``).

In each folder a file may lie flat or in its kind's subfolder (``detector/``,
``segmenter/``), as the shared data folder keeps them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from semantics.detector import DetectorUnavailableError

MODELS_ENV = "SEATCANE_MODELS"
# In development the models lie in the shared data folder beside the repository.
DEVELOPMENT_DATA_DIR = Path(__file__).resolve().parents[2] / "shared" / "data"


class ModelFile(StrEnum):
    """Every model file the stage can use: the value is its file name."""

    DETECTOR = "yolox_nano.onnx"
    DETECTOR_NAMES = "coco80.names"
    SEGMENTER = "deeplabv3_mnv2_pascal_quant.tflite"
    SEGMENTER_HALF_WIDTH = "deeplabv3_mnv2_dm05_pascal_quant.tflite"
    SEGMENTER_LABELS = "pascal_voc_segmentation_labels.txt"


# The subfolder each kind is kept in, and where each comes from (for the error message).
_SUBFOLDER = {ModelFile.DETECTOR: "detector", ModelFile.DETECTOR_NAMES: "detector",
              ModelFile.SEGMENTER: "segmenter", ModelFile.SEGMENTER_HALF_WIDTH: "segmenter",
              ModelFile.SEGMENTER_LABELS: "segmenter"}
_ORIGIN = {
    ModelFile.DETECTOR: "YOLOX-Nano (Megvii's YOLOX 0.1.1rc0 weights, Apache-2.0) "
                        "exported to ONNX: github.com/Megvii-BaseDetection/YOLOX",
    ModelFile.DETECTOR_NAMES: "the 80 COCO class names, one a line, in YOLOX's order",
    ModelFile.SEGMENTER: "DeepLabV3-MobileNetV2 PASCAL VOC, 8-bit TFLite, Apache-2.0: "
                         "github.com/google-coral/test_data",
    ModelFile.SEGMENTER_HALF_WIDTH: "the half-width DeepLabV3-MobileNetV2 (depth multiplier "
                                    "0.5), github.com/google-coral/test_data",
    ModelFile.SEGMENTER_LABELS: "the 21 PASCAL VOC labels, one a line (background first), "
                                "github.com/google-coral/test_data",
}


class SearchPlace(StrEnum):
    CONFIG = "configuration"
    ENVIRONMENT = f"${MODELS_ENV}"
    USER = "user data folder"
    DEVELOPMENT = "development data (../shared/data)"


@dataclass(frozen=True)
class FoundModel:
    file: ModelFile
    path: Path | None          # None: not found anywhere
    place: SearchPlace | None
    tried: tuple[Path, ...]


def user_models_dir() -> Path:
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "seatcane" / "models"


def search_folders() -> list[tuple[Path, SearchPlace]]:
    """The folders searched after the configuration, in order."""
    folders = [(Path(entry).expanduser(), SearchPlace.ENVIRONMENT)
               for entry in os.environ.get(MODELS_ENV, "").split(os.pathsep) if entry]
    folders.append((user_models_dir(), SearchPlace.USER))
    folders.append((DEVELOPMENT_DATA_DIR, SearchPlace.DEVELOPMENT))
    return folders


def locate(file: ModelFile, configured: Path | None = None) -> FoundModel:
    """Where ``file`` is, by the search order; ``path`` None when nowhere."""
    if configured is not None:
        configured = Path(configured).expanduser()
        found = configured if configured.is_file() else None
        return FoundModel(file, found, SearchPlace.CONFIG if found else None, (configured,))
    tried = []
    for folder, place in search_folders():
        for candidate in (folder / file.value, folder / _SUBFOLDER[file] / file.value):
            tried.append(candidate)
            if candidate.is_file():
                return FoundModel(file, candidate, place, tuple(tried))
    return FoundModel(file, None, None, tuple(tried))


def find_model(file: ModelFile, configured: Path | None = None) -> Path:
    """The path of ``file``, or a :class:`DetectorUnavailableError` naming the file, every
    place tried and where the file comes from."""
    found = locate(file, configured)
    if found.path is not None:
        return found.path
    if configured is not None:
        raise DetectorUnavailableError(
            f"model file not found: {configured} (set in the configuration; {file.value} is "
            f"{_ORIGIN[file]})")
    places = "\n  ".join(str(path) for path in found.tried)
    raise DetectorUnavailableError(
        f"model file {file.value} not found. It is {_ORIGIN[file]}. Put it in "
        f"{user_models_dir()}, or in a folder named by ${MODELS_ENV}, or set its path in the "
        f"configuration. Tried:\n  {places}")
