"""Benchmark: the session's whole loop per frame — projection, SLAM, grid, seat choice,
planning, guidance — without the simulator's own rendering (budget: p95 ≤ 33 ms, i.e.
30 Hz on one core, with the simulated detector).

The demo on room1–room3 (seed 0) is run; each ``Session.step`` is timed by the session
itself (``log.frame_ms``), the source's rendering and the simulated user are outside it.
Figures per state, and the SLAM step alone (association + iSAM2) as the baseline of the
same run.

    .venv/bin/python experiments/bench/bench_session.py [--rooms room1,room2,room3]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

import slam.landmarks.object_slam as object_slam
from experiments.bench.pinning import pin_to_one_core
from seatcane.config import load_config
from seatcane.runners.sim_session import run_simulated_session
from seatcane.session import Session
from seatcane.speech import TextSpeaker
from slam.landmarks.planar import PlanarFrame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", default="room1,room2,room3")
    args = parser.parse_args()
    pin_to_one_core()
    by_state: dict[str, list[float]] = defaultdict(list)
    slam_ms: list[float] = []
    every: list[float] = []
    original_step = Session.step

    def timed_step(self: Session, frame):  # type: ignore[no-untyped-def]
        state = self.state.value
        before = len(self.log.frame_ms)
        output = original_step(self, frame)
        if len(self.log.frame_ms) > before:
            by_state[state].append(self.log.frame_ms[-1])
            every.append(self.log.frame_ms[-1])
        return output

    original_slam = object_slam.ObjectSlam.step

    def slam_step(self: object_slam.ObjectSlam, frame: PlanarFrame) -> None:
        begin = time.perf_counter()
        original_slam(self, frame)
        slam_ms.append((time.perf_counter() - begin) * 1e3)

    Session.step = timed_step  # type: ignore[method-assign]
    object_slam.ObjectSlam.step = slam_step  # type: ignore[method-assign]
    try:
        for room in args.rooms.split(","):
            config = load_config(overrides={"venue": room, "seed": 0})
            config = config.model_copy(update={"session": config.session.model_copy(
                update={"speech": False})})
            run = run_simulated_session(config, speaker=TextSpeaker())
            print(f"{room}: {run.report['final_state']}, {len(run.session.log.frame_ms)} "
                  f"frames, plan median {run.report['timing_ms']['plan']:.0f} ms")
    finally:
        Session.step = original_step  # type: ignore[method-assign]
        object_slam.ObjectSlam.step = original_slam  # type: ignore[method-assign]
    frames = np.array(every)
    slam = np.array(slam_ms)
    for state, values in sorted(by_state.items(), key=lambda kv: -len(kv[1])):
        v = np.array(values)
        print(f"  {state:<15} {len(v):5d} frames: p50 {np.median(v):6.1f} ms, p95 "
              f"{np.percentile(v, 95):6.1f} ms, max {v.max():7.1f} ms")
    print(f"whole loop: p50 {np.median(frames):.1f} ms, p95 {np.percentile(frames, 95):.1f} ms "
          f"(budget p95 ≤ 33 ms); SLAM step alone p50 {np.median(slam):.1f} ms, p95 "
          f"{np.percentile(slam, 95):.1f} ms (ratio of the p50s "
          f"{np.median(frames) / np.median(slam):.1f})")


if __name__ == "__main__":
    main()
