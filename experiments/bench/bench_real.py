"""Benchmark: the cane's own poses on the real TUM scan, and the session at camera rate.

``odometry``: the tracker the real sources use (``slam.odometry.tracker``: frame-to-keyframe
RGB-D odometry on images decimated by 4, levelled by the accelerometer) against Open3D's
RGB-D odometry alone at full resolution, frame to frame, its defaults (the baseline) — the
time per frame on one core (median, p95) and the ATE of each against the motion capture
(evo, both aligned the same way: SE(3) Umeyama, no scale), with their ratio.

``realtime``: ``seatcane run --source tum:… --realtime`` on this machine — frames arrive at
30 Hz whether the loop is ready or not, the detector on its worker — and the figures a live
cane needs: frames processed and detections per second, frame → motor command latency
p50/p99 (budget p99 ≤ 50 ms), the worst stall between processed frames, frames dropped.

    .venv/bin/python -m experiments.bench.bench_real [odometry] [realtime] [--frames N]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

TAIL = Path(__file__).resolve().parents[3] / "shared" / "data" / "rgbd" / "tum_fr1_rpy_tail"
TUM_INTRINSICS = (517.3, 516.5, 318.6, 255.3)


def _stats(times: list[float]) -> str:
    return f"median {np.median(times):6.1f} ms, p95 {np.percentile(times, 95):6.1f} ms"


def bench_odometry(frames: int | None) -> None:
    from experiments.bench.pinning import pin_to_one_core

    cores = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    pin_to_one_core()
    try:
        _odometry(frames)
    finally:   # the realtime part needs both cores: the loop's and the detector's
        if cores is not None:
            os.sched_setaffinity(0, cores)


def _odometry(frames: int | None) -> None:
    from seatcane.sources.tum import TUM_DEPTH_UNITS_PER_M, load_tum_folder
    from seatcane_common.pinhole import Intrinsics
    from slam.eval.trajectory import ate_se3
    from slam.odometry.config import TrackingConfig
    from slam.odometry.rgbd_odometry import RgbdOdometry, chained
    from slam.odometry.tracker import CameraTracker, level_pose

    folder = load_tum_folder(TAIL)
    tum = [f for f in folder.frames if f.T_world_camera is not None][:frames]
    images = [f.read() for f in tum]
    stamps = [f.t for f in tum]
    truth = [f.T_world_camera for f in tum if f.T_world_camera is not None]
    intrinsics = Intrinsics(640, 480, *TUM_INTRINSICS)

    # Ours, as the real sources run it.
    tracker = CameraTracker(intrinsics, TUM_DEPTH_UNITS_PER_M, TrackingConfig())
    up = folder.up_at(stamps[0])
    assert up is not None
    tracker.start(level_pose(up, 1.4))
    ours, ours_ms = [], []
    for (rgb, raw), t in zip(images, stamps, strict=True):
        begin = time.perf_counter()
        ours.append(tracker.step(rgb, raw, folder.up_at(t)))
        ours_ms.append((time.perf_counter() - begin) * 1e3)

    # Open3D alone: full resolution, its default options, frame to frame.
    baseline = RgbdOdometry(intrinsics, depth_scale=TUM_DEPTH_UNITS_PER_M)
    theirs_ms: list[float] = []

    def timed(frames: list[tuple[np.ndarray, np.ndarray]]
              ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """The frames, timing what the odometry does with each (from its hand-over to the
        request for the next)."""
        for frame in frames:
            begin = time.perf_counter()
            yield frame
            theirs_ms.append((time.perf_counter() - begin) * 1e3)

    theirs = chained(baseline, timed(images))
    theirs_ms = theirs_ms[1:]   # the first frame has no motion to compute

    ours_ate = ate_se3(stamps, ours, truth)
    theirs_ate = ate_se3(stamps, theirs, truth)
    print(f"TUM fr1_rpy tail, {len(tum)} frames, one core ({os.cpu_count()} on the machine)")
    print(f"  tracker (decimated ×4, keyframes):   {_stats(ours_ms)}, ATE {ours_ate:.4f} m "
          f"({tracker.keyframes} keyframes, {tracker.failures} failures)")
    print(f"  Open3D RGB-D odometry, full res:     {_stats(theirs_ms)}, ATE {theirs_ate:.4f} m")
    print(f"  ratio: ATE {ours_ate / theirs_ate:.2f}× the baseline's (budget ≤ 1.5×), time "
          f"{np.percentile(ours_ms, 95) / np.percentile(theirs_ms, 95):.3f}× "
          f"(p95; budget ≤ 20 ms)")


def bench_realtime(frames: int | None, repeats: int) -> None:
    from seatcane.run_source import RunOptions, realtime_figures, run_source

    del frames
    runs = []
    for repeat in range(repeats):
        result = run_source(f"tum:{TAIL}", RunOptions(
            out=Path("runs/bench_realtime") / str(repeat), realtime=True,
            intrinsics=TUM_INTRINSICS, speech=False, baseline_odometry=False))
        runs.append(realtime_figures(result.session, result.source_stats))
    print(f"--realtime on the TUM tail ({os.cpu_count()} cores; the loop and the detector "
          f"each on its own core), {repeats} runs:")
    keys = [k for k in runs[0] if k != "frames_processed"]
    print(f"  {'':<20}" + "".join(f"{'run ' + str(i + 1):>10}" for i in range(repeats))
          + f"{'median':>10}")
    for key in ["frames_processed", *keys]:
        values = [run[key] for run in runs]
        numeric = [v for v in values if v is not None]
        median = float(np.median(numeric)) if numeric else float("nan")
        print(f"  {key:<20}" + "".join(f"{v:>10}" for v in values) + f"{median:>10.1f}")
    print("  budgets (DESIGN.md): the camera's rate kept (drops, never queues), detections "
          "≥ 5 Hz, latency p99 ≤ 50 ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("parts", nargs="*", help="odometry, realtime (default: both)")
    parser.add_argument("--frames", type=int, default=None, help="the first N frames only")
    parser.add_argument("--repeats", type=int, default=3, help="realtime runs")
    args = parser.parse_args()
    args.parts = args.parts or ["odometry", "realtime"]
    unknown = set(args.parts) - {"odometry", "realtime"}
    if unknown:
        parser.error(f"unknown parts {sorted(unknown)}: choose odometry, realtime")
    if "odometry" in args.parts:
        bench_odometry(args.frames)
    if "realtime" in args.parts:
        bench_realtime(args.frames, args.repeats)


if __name__ == "__main__":
    main()
