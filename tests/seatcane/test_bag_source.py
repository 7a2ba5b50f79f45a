"""RealSense recordings through librealsense's own playback (``bag:FILE``): a ``.db3`` made
from the real TUM frames with the software device and recorder plays back as the same
frames and maps the same landmarks as the folder; a broken recording is a clear error; the
depth → colour mapping of an unregistered camera."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seatcane.config import load_config
from seatcane.run import run_session
from seatcane.sources import SourceError, open_source
from seatcane.sources.bag_writer import MOTION_LEAD_S, tum_to_db3
from seatcane.sources.tum import load_tum_folder
from seatcane.speech import TextSpeaker
from tests.seatcane.tum_folders import tum_subset

FRAMES = 12


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("bag")
    folder = tum_subset(base / "tum", FRAMES)
    path = base / "tum.db3"
    assert tum_to_db3(folder, path) == FRAMES
    return folder, path


def _config() -> object:
    config = load_config()
    # The same camera height for both (a RealSense source would fit the floor or take the
    # cane's mount): the frames' world is then the same.
    return config.model_copy(update={"source": config.source.updated(camera_height_m=1.4)})


def test_a_db3_of_real_frames_plays_back_as_the_folder_reads(recorded: tuple[Path, Path]
                                                              ) -> None:
    folder, path = recorded
    config = _config()
    bag = open_source(f"bag:{path}", config)      # type: ignore[arg-type]
    try:
        assert (bag.intrinsics.fx, bag.intrinsics.ppy) == pytest.approx((517.3, 255.3))
        played = []
        while (frame := bag.frame()) is not None:
            played.append(frame)
        stamps = [t for t, _ in bag.camera.trajectory]   # type: ignore[attr-defined]
        assert bag.start is not None and bag.start.up_from == "accelerometer"  # type: ignore[attr-defined]
        bag._drain_motion()   # type: ignore[attr-defined]
        played_accel = [stamp for stamp, _ in bag._accel]   # type: ignore[attr-defined]
    finally:
        bag.close()
    # Every accelerometer reading the recording holds, once each and in order, the ones
    # before the first frame too (a playback started sensor by sensor lost 0 to all 250 of
    # those, as the starts' timing fell).
    tum = load_tum_folder(folder)
    assert tum.accelerometer is not None
    first_t, last_t = tum.frames[0].t, tum.frames[-1].t
    stored = tum.accelerometer[(tum.accelerometer[:, 0] > first_t - MOTION_LEAD_S)
                               & (tum.accelerometer[:, 0] <= last_t), 0]
    # Stamps go through librealsense in milliseconds as a double: equal to a microsecond.
    np.testing.assert_allclose(played_accel, stored, rtol=0, atol=1e-6)
    # Every frame, the first too (librealsense's syncer lost it; the source reads the
    # sensors' callbacks instead).
    assert len(played) == FRAMES
    by_stamp = {round(f.t, 6): f for f in load_tum_folder(folder).frames}
    for frame, stamp in zip(played, stamps, strict=True):
        _, raw = by_stamp[round(stamp, 6)].read()
        # Recorded losslessly, and not re-aligned: the frames are registered already.
        assert np.array_equal(frame.depth, raw / np.float32(5000.0))


def test_the_recording_maps_the_same_landmarks_as_the_folder(recorded: tuple[Path, Path]
                                                             ) -> None:
    folder, path = recorded
    config = _config()
    landmarks = {}
    for spec in (f"tum:{folder}", f"bag:{path}"):
        source = open_source(spec, config)    # type: ignore[arg-type]
        try:
            session = run_session(config, source, source_name=spec,  # type: ignore[arg-type]
                                  speaker=TextSpeaker())
        finally:
            source.close()
        landmarks[spec[:3]] = sorted(((lm.cls, lm.mean[:2].copy())
                                      for lm in session.slam.live_landmarks()),
                                     key=lambda item: (item[0], float(item[1][0])))
    tum, bag = landmarks["tum"], landmarks["bag"]
    assert [cls for cls, _ in tum] == [cls for cls, _ in bag] and len(tum) >= 3
    # The same frames and readings give the same map: the recording stores the accelerometer
    # in float32, which moves nothing by a millimetre. (The issue allowed 5 cm; a playback
    # that levelled its first frame by readings 0.2 s after it, and read frames before
    # their readings had come through the motion thread, was 8–26 cm off.)
    gaps = [float(np.linalg.norm(a - b)) for (_, a), (_, b) in zip(tum, bag, strict=True)]
    assert max(gaps) < 0.001, gaps


def test_broken_recordings_are_clear_errors(recorded: tuple[Path, Path], tmp_path: Path
                                            ) -> None:
    _, path = recorded
    config = load_config()
    truncated = tmp_path / "truncated.db3"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
    for broken in (truncated, junk):
        with pytest.raises(SourceError, match=broken.name):
            source = open_source(f"bag:{broken}", config)
            while source.frame() is not None:
                pass
    with pytest.raises(SourceError, match="no such recording"):
        open_source(f"bag:{tmp_path / 'absent.db3'}", config)
    other = tmp_path / "frames.mp4"
    other.write_bytes(b"")
    with pytest.raises(SourceError, match=r"\.db3 \(rosbag2\) or a \.bag"):
        open_source(f"bag:{other}", config)
    with pytest.raises(SourceError, match="bag: needs the file"):
        open_source("bag", config)


def test_a_recording_without_depth_is_refused(tmp_path: Path) -> None:
    import pyrealsense2 as rs

    path = tmp_path / "colour_only.db3"
    device = rs.software_device()
    sensor = device.add_sensor("Color")
    k = rs.intrinsics()
    k.width, k.height, k.fx, k.fy, k.ppx, k.ppy = 64, 48, 50.0, 50.0, 32.0, 24.0
    k.model, k.coeffs = rs.distortion.none, [0.0] * 5
    stream = rs.video_stream()
    stream.type, stream.index, stream.uid, stream.width, stream.height = \
        rs.stream.color, 0, 0, 64, 48
    stream.fps, stream.bpp, stream.fmt, stream.intrinsics = 30, 3, rs.format.rgb8, k
    profile = sensor.add_video_stream(stream)
    recorder = rs.recorder(str(path), device)
    sensor.open(profile)
    sensor.start(lambda frame: None)
    for number in range(5):
        frame = rs.software_video_frame()
        frame.pixels = np.zeros((48, 64, 3), np.uint8)
        frame.bpp, frame.stride, frame.timestamp, frame.frame_number = 3, 64 * 3, \
            1000.0 + 33.3 * number, number
        frame.domain = rs.timestamp_domain.hardware_clock
        frame.profile = profile.as_video_stream_profile()
        sensor.on_video_frame(frame)
    sensor.stop()
    sensor.close()
    del recorder
    with pytest.raises(SourceError, match=rf"{path.name}: has no depth stream"):
        open_source(f"bag:{path}", load_config())


def test_depth_is_mapped_into_the_colour_camera() -> None:
    from seatcane.sources.realsense import align_depth_to_color
    from seatcane_common.pinhole import Intrinsics

    depth_k = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    color_k = Intrinsics(80, 60, 60.0, 60.0, 39.5, 29.5)
    depth = np.zeros((48, 64), np.uint16)
    depth[20:28, 30:34] = 2000            # a patch 2 m off (1 mm units)
    depth[22, 31] = 1000                  # and a nearer point in front of it
    offset = np.array([0.05, 0.0, 0.0])   # the colour camera 5 cm to the depth camera's left
    mapped = align_depth_to_color(depth, 0.001, depth_k, color_k, np.eye(3), -offset)
    assert mapped.shape == (60, 80)
    # The patch's centre pixel (31.5, 23.5) deprojects to (0, 0, 2 m); seen from a camera 5 cm
    # to the left it lies at x = −5 cm: u = 60 · (−0.05 / 2) + 39.5 = 38.
    rows, cols = np.nonzero(mapped == 2000)
    assert 37 <= cols.mean() <= 39 and 28 <= rows.mean() <= 31
    assert (mapped == 1000).sum() == 1 and set(np.unique(mapped)) == {0, 1000, 2000}
    # Registered already: each pixel maps to itself.
    same = align_depth_to_color(depth, 0.001, depth_k, depth_k, np.eye(3), np.zeros(3))
    assert np.array_equal(same, depth)


def test_a_longer_recording_plays_every_frame(tmp_path: Path) -> None:
    """Two seconds: about a thousand accelerometer readings, far more than librealsense's
    frame pools hold (a source that kept the readings stalled the playback after a frame)."""
    frames = 60
    folder = tum_subset(tmp_path / "tum", frames)
    path = tmp_path / "long.db3"
    tum_to_db3(folder, path)
    source = open_source(f"bag:{path}", load_config())
    source.detector.detect = lambda image: []   # type: ignore[attr-defined]  # counting only
    try:
        played = 0
        while source.frame() is not None:
            played += 1
    finally:
        source.close()
    assert played == frames
