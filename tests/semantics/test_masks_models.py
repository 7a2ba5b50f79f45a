"""The segmenter stage (class masks for detector boxes), the model search order, the floor
fit, the box projection and the detection worker — on small data the tests make, and the
real segmenter on a real photo."""

from __future__ import annotations

import importlib.util
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from seatcane_common.pinhole import Intrinsics
from seatcane_common.planes import FloorPlane
from semantics.backends import make_segmenter
from semantics.config import ProjectionConfig, SegmenterSettings
from semantics.detector import Detection, DetectorUnavailableError
from semantics.errors import SemanticsError
from semantics.floor import estimate_floor, floor_from_mount
from semantics.masks import MaskOutcome, resolve_duplicates, segmenter_masks
from semantics.models import MODELS_ENV, ModelFile, SearchPlace, find_model, locate
from semantics.projection import DropReason, Observation, project, project_all
from semantics.segmenter import DeepLabSegmenter, SegmenterUnavailableError
from semantics.worker import DetectionJob, DetectionWorker
from tests.conftest import shared_data

CHAIR, SOFA, TV = 9, 18, 20
IDS = {"chair": CHAIR, "couch": SOFA, "tv": TV}
K = Intrinsics(160, 120, 100.0, 100.0, 80.0, 60.0)


def _classes() -> np.ndarray:
    classes = np.zeros((120, 160), dtype=np.uint8)
    classes[20:80, 20:60] = CHAIR
    classes[20:80, 100:150] = TV
    return classes


def test_a_class_mask_inside_the_box_is_the_objects_mask() -> None:
    chair = Detection("chair", 0.9, (10.0, 10.0, 70.0, 90.0))
    [masked], [outcome] = segmenter_masks([chair], _classes(), IDS, SegmenterSettings())
    assert outcome is MaskOutcome.SEGMENTER and masked.mask is not None
    assert masked.mask.sum() == 60 * 40 and not masked.instance_mask


def test_too_few_pixels_unknown_classes_disagreement_and_low_scores() -> None:
    settings = SegmenterSettings()
    dark_chair = Detection("chair", 0.8, (70.0, 85.0, 100.0, 118.0))   # no chair pixels
    unsure = Detection("chair", 0.3, (70.0, 85.0, 100.0, 118.0))
    cup = Detection("cup", 0.9, (25.0, 30.0, 40.0, 50.0))               # no VOC class
    monitor_chair = Detection("chair", 0.9, (100.0, 20.0, 150.0, 80.0))  # all tvmonitor
    kept, outcomes = segmenter_masks([dark_chair, unsure, cup, monitor_chair], _classes(),
                                     IDS, settings)
    assert outcomes == [MaskOutcome.TOO_FEW_PIXELS, MaskOutcome.UNCONFIRMED,
                        MaskOutcome.UNMAPPED, MaskOutcome.DISAGREES]
    assert [d.mask for d in kept] == [None, None]   # boxes kept, for the nearest surface


def test_cross_class_duplicates_go_to_the_class_the_segmenter_sees() -> None:
    classes = np.zeros((120, 160), dtype=np.uint8)
    classes[20:80, 20:100] = SOFA
    chair = Detection("chair", 0.6, (20.0, 20.0, 100.0, 80.0))
    couch = Detection("couch", 0.5, (22.0, 21.0, 100.0, 80.0))
    assert resolve_duplicates([chair, couch], 0.7, classes, IDS) == [False, True]
    # Without a segmentation the higher score wins; boxes apart are both kept.
    assert resolve_duplicates([chair, couch], 0.7) == [True, False]
    apart = Detection("couch", 0.5, (110.0, 20.0, 150.0, 80.0))
    assert resolve_duplicates([chair, apart], 0.7, classes, IDS) == [True, True]


@pytest.mark.parametrize(("width", "chair_pixels"), [("full", 23314), ("half", 27340)])
def test_the_real_segmenter_labels_a_real_photo(width: str, chair_pixels: int) -> None:
    segmenter = make_segmenter(SegmenterSettings(width=width))
    image = cv2.imread(str(shared_data("rgbd/slambook_joinmap/color/5.png")))
    classes = segmenter.segment(np.asarray(image, dtype=np.uint8))
    assert classes.shape == (480, 640) and classes.dtype == np.uint8
    # The armchair's box (YOLOX's, frame 5): the segmenter's chair pixels there (full width:
    # 23,314, as shared/data/segmenter/README.md says; half width, which spills onto the
    # floor under the seat: 27,340, measured here); ±10 % for another runtime's rounding.
    chair = segmenter.class_id("chair")
    assert chair == CHAIR
    found = int(np.count_nonzero(classes[97:354, 299:498] == chair))
    assert 0.9 * chair_pixels <= found <= 1.1 * chair_pixels


def test_a_file_that_is_not_a_segmenter_is_a_clear_error(tmp_path: Path) -> None:
    labels = shared_data("segmenter/pascal_voc_segmentation_labels.txt")
    junk = tmp_path / "junk.tflite"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(SegmenterUnavailableError, match="not a TFLite model"):
        DeepLabSegmenter(junk, labels)
    with pytest.raises(SegmenterUnavailableError, match="segmenter model not found"):
        DeepLabSegmenter(tmp_path / "none.tflite", labels)
    empty = tmp_path / "labels.txt"
    empty.write_text("\n")
    with pytest.raises(SegmenterUnavailableError, match="no segmentation labels"):
        DeepLabSegmenter(shared_data("segmenter/deeplabv3_mnv2_pascal_quant.tflite"), empty)


def test_a_missing_runtime_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ai_edge_litert" else real(name, *a))
    with pytest.raises(SegmenterUnavailableError, match="pip install ai-edge-litert"):
        make_segmenter(SegmenterSettings())
    monkeypatch.setattr(importlib.util, "find_spec", real)
    import importlib as loader

    load = loader.import_module

    def broken(name: str, *args: object) -> object:
        if name.startswith("ai_edge_litert"):
            raise ImportError("libtensorflowlite.so: cannot open shared object file")
        return load(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(loader, "import_module", broken)
    with pytest.raises(SegmenterUnavailableError, match="does not load"):
        make_segmenter(SegmenterSettings())


def test_models_are_found_in_the_documented_order(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    user, mine = tmp_path / "data", tmp_path / "mine"
    monkeypatch.setenv("XDG_DATA_HOME", str(user))
    monkeypatch.delenv(MODELS_ENV, raising=False)
    assert locate(ModelFile.DETECTOR).place is SearchPlace.DEVELOPMENT
    (user / "seatcane" / "models" / "detector").mkdir(parents=True)
    (user / "seatcane" / "models" / "detector" / "yolox_nano.onnx").write_bytes(b"x")
    assert locate(ModelFile.DETECTOR).place is SearchPlace.USER
    mine.mkdir()
    (mine / "yolox_nano.onnx").write_bytes(b"x")
    monkeypatch.setenv(MODELS_ENV, f"{tmp_path / 'nothing'}:{mine}")
    assert find_model(ModelFile.DETECTOR) == mine / "yolox_nano.onnx"
    configured = tmp_path / "elsewhere.onnx"
    configured.write_bytes(b"x")
    assert find_model(ModelFile.DETECTOR, configured) == configured
    with pytest.raises(DetectorUnavailableError, match=r"model file not found: .*none\.onnx"):
        find_model(ModelFile.DETECTOR, tmp_path / "none.onnx")


def test_a_model_found_nowhere_names_the_file_and_the_places(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import semantics.models as models

    monkeypatch.setattr(models, "DEVELOPMENT_DATA_DIR", tmp_path / "no-shared")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv(MODELS_ENV, str(tmp_path / "env"))
    with pytest.raises(DetectorUnavailableError) as caught:
        find_model(ModelFile.SEGMENTER)
    text = str(caught.value)
    assert "deeplabv3_mnv2_pascal_quant.tflite" in text and "google-coral" in text
    assert str(tmp_path / "env") in text and str(tmp_path / "data") in text


def _room(object_depth: float = 2.0) -> np.ndarray:
    """A wall at 4 m and, in front of it at ``object_depth``, a chair in its box (columns
    60–100, rows 40–90): a back across the top and two legs, the wall seen between them
    filling more of the box than the chair — the armchair's case."""
    depth = np.full((120, 160), 4.0, dtype=np.float32)
    depth[40:55, 60:100] = object_depth
    depth[55:90, 60:64] = object_depth
    depth[55:90, 96:100] = object_depth
    return depth


def test_a_box_is_placed_at_its_nearest_surface_not_its_largest() -> None:
    box = Detection("chair", 0.9, (60.0, 40.0, 100.0, 90.0))
    seen = project(box, _room(), K)
    assert isinstance(seen, Observation)
    # Centre: the surface at 2.0 m plus 0.6 of its footprint radius behind it (0.36 m: half
    # the 5–95 % spread of its 0.8 m width); 0.05 m: a lattice sample's worth.
    assert seen.position[2] == pytest.approx(2.0 + 0.6 * 0.36, abs=0.05)
    # The same box as an instance mask over everything: the dominant depth, the wall.
    whole = np.zeros((120, 160), dtype=bool)
    whole[40:90, 60:100] = True
    larger = project(Detection("chair", 0.9, box.box, whole), _room(), K)
    assert isinstance(larger, Observation) and larger.position[2] > 3.9


def test_the_floor_is_removed_before_the_nearest_surface() -> None:
    # A level camera 0.5 m up (the floor plane y = 0.5 in its frame), the chair of _room
    # standing on the floor 2 m away (its legs' feet on row 85), the floor seen between and
    # below them. Without the floor removed, the floor at the chair's feet joins its surface.
    tall = Intrinsics(160, 160, 100.0, 100.0, 80.0, 60.0)
    depth = np.full((160, 160), 4.0, dtype=np.float32)
    depth[:120] = _room()
    rows = np.arange(160, dtype=np.float32)[:, None].repeat(160, axis=1)
    ground = (rows > 60) & (depth >= 4.0) | (rows >= 90)
    depth[ground] = np.minimum(4.0, 0.5 * tall.fy / np.maximum(rows[ground] - tall.ppy, 1e-3))
    box = Detection("chair", 0.9, (60.0, 40.0, 100.0, 86.0))
    floor = floor_from_mount(0.5, 0.0)
    seen = project(box, depth, tall, floor=floor)
    without = project(box, depth, tall)
    assert isinstance(seen, Observation) and isinstance(without, Observation)
    assert seen.position[2] == pytest.approx(2.0 + 0.6 * 0.36, abs=0.05)
    # The floor's rows at the chair's depth add to its visible height (0.88 against 0.72 m
    # here; 0.1 m: well above a lattice row's 2 cm).
    assert without.height_m > seen.height_m + 0.1
    fitted = estimate_floor(depth, tall)
    assert fitted is not None and fitted.height_m == pytest.approx(0.5, abs=0.03)
    assert estimate_floor(np.full((120, 160), 3.0, dtype=np.float32), K) is None  # a wall


def test_bad_depth_is_a_counted_drop_or_a_clear_error() -> None:
    box = Detection("chair", 0.9, (60.0, 40.0, 100.0, 90.0))
    assert project(box, np.zeros((120, 160), dtype=np.float32), K) is DropReason.TOO_FEW_DEPTH
    assert project(box, np.full((120, 160), np.nan, dtype=np.float32), K) \
        is DropReason.TOO_FEW_DEPTH
    on_floor = FloorPlane((0.0, 0.0, -1.0), 2.5)   # everything within 6 cm of "the floor"
    assert project(box, np.full((120, 160), 2.5, dtype=np.float32), K, floor=on_floor) \
        is DropReason.ON_FLOOR
    masked = Detection("chair", 0.9, box.box, np.ones((120, 160), dtype=bool))
    with pytest.raises(SemanticsError, match="must be registered"):
        project_all([masked], np.ones((60, 80), dtype=np.float32), K)


class _SlowDetector:
    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.seen: list[int] = []
        self.thread: str | None = None

    def detect(self, image: np.ndarray) -> list[Detection]:
        self.thread = threading.current_thread().name
        time.sleep(self.seconds)
        self.seen.append(int(image[0, 0, 0]))
        return [Detection("chair", 0.9, (0.0, 0.0, 1.0, 1.0))]


def _frame(index: int) -> np.ndarray:
    return np.full((2, 2, 3), index, dtype=np.uint8)


def test_the_worker_never_keeps_the_loop_waiting() -> None:
    detector = _SlowDetector(0.05)
    with DetectionWorker(detector) as worker:
        start = time.perf_counter()
        for index in range(30):
            worker.submit(DetectionJob(index, index / 30, _frame(index), context=index))
        handed = time.perf_counter() - start
        done = worker.drain()
    # 30 frames handed over while the detector takes 50 ms a frame: far less than one
    # detection's time (generous: a loaded CI machine).
    assert handed < 0.05
    assert detector.thread == "detection"
    # The newest frame is always detected; the waiting ones were replaced.
    assert done[-1].job.index == 29 and done[-1].job.context == 29
    # Every frame handed over was detected or replaced by a newer one, none queued: with
    # 50 ms a detection, two or three of the 30 were (the first, perhaps one mid-way, the
    # last), never most of them.
    assert worker.stats.replaced + worker.stats.detected == 30
    assert worker.stats.detected <= 5


def test_the_worker_keeps_its_rate_and_reports_a_failure() -> None:
    detector = _SlowDetector(0.0)
    with DetectionWorker(detector, max_rate_hz=20.0) as worker:
        start = time.perf_counter()
        while time.perf_counter() - start < 0.5:
            worker.submit(DetectionJob(0, 0.0, _frame(1)))
            time.sleep(0.005)
        worker.drain()
    # 20 a second for 0.5 s: about 10 (the first at once; ±3 for the scheduler).
    assert 8 <= worker.stats.detected <= 13

    class _Broken:
        def detect(self, image: np.ndarray) -> list[Detection]:
            raise RuntimeError("model crashed")

    broken = DetectionWorker(_Broken())
    broken.submit(DetectionJob(0, 0.0, _frame(0)))
    with pytest.raises(SemanticsError, match="model crashed"):
        broken.drain()
    broken.close()
    with pytest.raises(SemanticsError, match="positive"):
        DetectionWorker(detector, max_rate_hz=0.0)


def test_closing_the_worker_drops_the_waiting_frame_and_drain_returns() -> None:
    detector = _SlowDetector(0.2)
    worker = DetectionWorker(detector)
    worker.submit(DetectionJob(0, 0.0, _frame(0)))
    time.sleep(0.05)                       # frame 0 in the detector
    worker.submit(DetectionJob(1, 0.0, _frame(1)))   # frame 1 waiting
    start = time.perf_counter()
    worker.close()
    done = worker.drain(timeout_s=5.0)
    # close waits for the detection under way (≤ 0.2 s), not for the waiting frame, and
    # drain then returns at once (1 s: generous for a loaded machine).
    assert time.perf_counter() - start < 1.0
    assert [r.job.index for r in done] == [0] and worker.stats.replaced == 1
    with pytest.raises(SemanticsError, match="closed"):
        worker.submit(DetectionJob(2, 0.0, _frame(2)))


def test_projection_settings_are_typed() -> None:
    from semantics.config import FloorFitConfig

    with pytest.raises(ValueError):
        ProjectionConfig(box_min_coverage=2.0)
    with pytest.raises(ValueError, match="must be below"):
        FloorFitConfig(min_height_m=3.0)
    with pytest.raises(ValueError, match="no floor could ever be found"):
        FloorFitConfig(max_points=100)


def test_the_worker_thread_runs_below_the_loops_priority() -> None:
    import os

    base = os.getpriority(os.PRIO_PROCESS, 0)
    with DetectionWorker(_SlowDetector(0.0), nice=3) as worker:
        worker.submit(DetectionJob(0, 0.0, _frame(0)))
        worker.drain()    # the thread has run its start by now
        thread = worker._thread.native_id
        assert thread is not None
        assert os.getpriority(os.PRIO_PROCESS, thread) == min(19, base + 3)
    assert os.getpriority(os.PRIO_PROCESS, 0) == base   # the loop's own is as it was


class _AffinityDetector:
    def __init__(self) -> None:
        self.cores: set[int] | None = None

    def detect(self, image: np.ndarray) -> list[Detection]:
        import os

        self.cores = set(os.sched_getaffinity(0))
        return []


def test_the_worker_thread_runs_on_its_cores_and_leaves_the_loops_alone() -> None:
    import os

    loop_cores = set(os.sched_getaffinity(0))
    one = {min(loop_cores)}     # a core this process may use, on any machine
    detector = _AffinityDetector()
    with DetectionWorker(detector, cores=frozenset(one)) as worker:
        worker.submit(DetectionJob(0, 0.0, _frame(0)))
        worker.drain()
    assert detector.cores == one
    assert set(os.sched_getaffinity(0)) == loop_cores
