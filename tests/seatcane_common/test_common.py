"""The base layer: Open3D loads on a bare machine; rigid-body helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seatcane_common.open3d_loader import load_open3d, preload_libusb
from seatcane_common.transforms import (
    between_pose2,
    compose_pose2,
    invert_transform,
    make_transform,
    rot_x,
    rot_y,
    rot_z,
    wrap_angle,
    wrap_angles,
)

angles = st.floats(-50.0, 50.0, allow_nan=False)
coords = st.floats(-100.0, 100.0, allow_nan=False)


def test_open3d_imports_with_a_libusb_loaded() -> None:
    assert preload_libusb() is not None  # the system's or libusb-package's copy
    o3d = load_open3d()
    assert o3d.__version__.startswith("0.20")
    scene = o3d.t.geometry.RaycastingScene()
    assert scene is not None


@given(angles)
def test_wrap_angle_range(angle: float) -> None:
    wrapped = wrap_angle(angle)
    assert -math.pi < wrapped <= math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)


def test_wrap_angle_boundaries() -> None:
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi
    assert list(wrap_angles(np.array([-math.pi, 0.0, 2 * math.pi]))) == [math.pi, 0.0, 0.0]


@given(coords, coords, angles, coords, coords, angles)
def test_pose2_compose_and_between_are_inverse(x: float, y: float, a: float, u: float,
                                               v: float, b: float) -> None:
    first = (x, y, wrap_angle(a))
    relative = (u, v, wrap_angle(b))
    second = compose_pose2(first, relative)
    back = between_pose2(first, second)
    assert np.allclose(back[:2], relative[:2], atol=1e-7)
    assert math.isclose(math.cos(back[2] - relative[2]), 1.0, abs_tol=1e-9)


@given(angles, angles, angles, coords, coords, coords)
def test_invert_transform(a: float, b: float, c: float, x: float, y: float, z: float) -> None:
    transform = make_transform(rot_z(a) @ rot_y(b) @ rot_x(c), np.array([x, y, z]))
    assert np.allclose(invert_transform(transform) @ transform, np.eye(4), atol=1e-9)


def test_the_core_split_gives_the_loop_one_core_and_the_detector_the_rest(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    from seatcane_common import affinity

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3, 1, 2, 0})
    split = affinity.core_split()
    assert split is not None
    assert split.loop == {0, 1, 2} and split.detector == {3}   # the detector has one thread
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {5})
    assert affinity.core_split() is None      # one core: nothing to split


def test_a_pinned_block_restores_the_threads_cores() -> None:
    import os

    from seatcane_common.affinity import pin_this_thread, pinned

    before = set(os.sched_getaffinity(0))
    one = frozenset({max(before)})
    with pinned(one):
        assert set(os.sched_getaffinity(0)) == one
    assert set(os.sched_getaffinity(0)) == before
    pin = pin_this_thread(one)
    assert pin is not None and pin.before == before
    pin.release()
    assert set(os.sched_getaffinity(0)) == before
    with pinned(None):
        assert set(os.sched_getaffinity(0)) == before


def test_a_core_the_process_may_not_use_is_refused_with_a_warning(
        caplog: pytest.LogCaptureFixture) -> None:
    import os

    from seatcane_common.affinity import pin_this_thread

    before = set(os.sched_getaffinity(0))
    with caplog.at_level("WARNING"):
        assert pin_this_thread(frozenset({10_000})) is None
    assert "could not pin" in caplog.text
    assert set(os.sched_getaffinity(0)) == before
