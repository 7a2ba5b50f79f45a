"""``seatcane run --source SPEC``: the session on any source, and the report of the run.

Every source gives the same report in ``--out``: ``run.json`` (the source and its frames used
and dropped, how the first frame was placed, the final state, the goal, the seat ranking with
every score term and the reason for the choice, timing; against ground truth where the source
has it, the ATE of the camera's trajectory and of Open3D's full-resolution RGB-D odometry
alone beside it), ``landmarks.json``, the grid as a ROS map (``map.pgm`` + ``map.yaml``),
``map.png`` (titled, with a legend), ``trajectory.tum`` (the camera, 6-DoF, TUM format) and
``config.yaml`` (the resolved configuration: given back with ``--config``, it runs the same).

A source that cannot walk (a recording) runs scan → select → plan → announce from where its
frames end; ``run.json`` says so (``walked: false``, ``concluded_at_t``). ``run.json`` is
written last, in one rename, and an older one is removed first: a folder without it is no
finished report, whatever else it holds.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from seatcane.config import PoseMode, SeatcaneConfig, write_config
from seatcane.run import Progress, reproducible_config, run_session, session_report
from seatcane.sources import SourceError, open_source, parse_spec
from seatcane_common.errors import SeatcaneError

if TYPE_CHECKING:
    from seatcane.session import Session
    from seatcane.speech import Speaker
    from seatcane.viewer import Viewer

log = logging.getLogger(__name__)

# Sources that give a camera's frames (the shared pipeline of ``sources.camera``).
CAMERA_SOURCES = ("tum", "bag", "realsense")


@dataclass(frozen=True)
class RunOptions:
    """What ``seatcane run`` is told besides the source and the configuration."""

    out: Path
    poses: PoseMode | None = None                    # None: the configuration's
    intrinsics: tuple[float, float, float, float] | None = None
    realtime: bool | None = None
    camera_height_m: float | None = None
    record: Path | None = None                       # realsense: a .db3 to record to
    speech: bool = True
    # Against ground truth, Open3D's full-resolution odometry alone is run for the report's
    # comparison (about 0.3 s a frame: it is the slow baseline the tracker replaces).
    baseline_odometry: bool = True


@dataclass
class SourceStats:
    """What the source says of its frames."""

    kind: str
    frames: int = 0
    dropped: int = 0
    detections: int = 0
    odometry_failures: int = 0
    start: dict[str, Any] | None = None
    trajectory: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    truth: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    recorded_stamps: list[float] = field(default_factory=list)   # every frame the source has


@dataclass
class SourceRun:
    report: dict[str, Any]
    session: Session
    source_stats: SourceStats
    config: SeatcaneConfig
    files: list[Path] = field(default_factory=list)


class RunError(SeatcaneError):
    """A run that cannot be reported (an output folder that cannot be written)."""


def configured(config: SeatcaneConfig, spec: str, options: RunOptions) -> SeatcaneConfig:
    """The configuration with the run's options in ``source`` (saved with the run)."""
    name, _ = parse_spec(spec)
    changes: dict[str, Any] = {}
    if options.poses is not None:
        changes["poses"] = options.poses
    if options.intrinsics is not None:
        changes["intrinsics"] = options.intrinsics
    if options.realtime is not None:
        changes["realtime"] = options.realtime
    if name == "realsense":
        changes["realtime"] = True     # a camera is live: nothing waits for the loop
    if options.camera_height_m is not None:
        changes["camera_height_m"] = options.camera_height_m
    if options.record is not None:
        if name != "realsense":
            raise SourceError("--record FILE records a RealSense camera's streams (.db3); for "
                              f"{name}: use seatcane demo --record DIR")
        if options.record.suffix != ".db3":
            raise SourceError(f"{options.record}: librealsense records to .db3 (rosbag2)")
        changes["record_file"] = str(options.record)
    session = config.session.model_copy(update={
        "speech": config.session.speech and options.speech})
    try:
        source = config.source.updated(**changes)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}"
                             for e in exc.errors())
        raise SourceError(f"bad source options: {problems}") from None
    return config.model_copy(update={"source": source, "session": session})


def run_source(spec: str, options: RunOptions, config: SeatcaneConfig | None = None, *,
               speaker: Speaker | None = None, progress: Callable[[Progress], None] | None
               = None, viewer: Viewer | None = None) -> SourceRun:
    """The session on the source ``spec`` names, reported in ``options.out``."""
    from seatcane.config import load_config

    name, argument = parse_spec(spec)
    base = config or load_config(simulated=name == "sim")
    settings = configured(base, spec, options)
    run_json = options.out / "run.json"
    _prepare(options.out)
    if name == "sim":
        return _run_simulated(argument, settings, options, speaker, progress, viewer)
    if name == "recording":
        from seatcane.sources.recording import RecordingSource

        if argument is None:
            open_source(spec, settings)   # its clear error
        assert argument is not None
        source: Any = RecordingSource(argument)
        settings = source.config
    else:
        settings = reproducible_config(settings)
        source = open_source(spec, settings)
    try:
        session = run_session(settings, source, source_name=spec, speaker=speaker,
                              progress=progress, viewer=viewer, conclude=True)
        stats = _source_stats(name, source, session)
    finally:
        source.close()
    report = {"source": {"spec": spec, "kind": name, **_source_report(stats, settings)},
              **session_report(settings, session),
              **_walk_report(session)}
    if name in CAMERA_SOURCES:
        report["realtime"] = realtime_figures(session, stats) if settings.source.realtime \
            else None
        report["ground_truth"] = _truth_report(stats, settings, source, options)
    run = SourceRun(report, session, stats, settings)
    run.files = _write(run, options.out)
    log.info("wrote %s", run_json)
    return run


def _prepare(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "run.json").unlink(missing_ok=True)   # an older run's report: not this one's
    except OSError as exc:
        raise RunError(f"{out}: cannot write the report there: {exc}") from None


def _run_simulated(argument: str | None, settings: SeatcaneConfig, options: RunOptions,
                   speaker: Speaker | None, progress: Callable[[Progress], None] | None,
                   viewer: Viewer | None) -> SourceRun:
    from seatcane.runners.sim_session import run_simulated_session

    if argument is not None:
        settings = settings.model_copy(update={"venue": argument})
    run = run_simulated_session(settings, out_dir=None, speaker=speaker, progress=progress,
                                viewer=viewer)
    stats = SourceStats("sim", frames=run.session.frames)
    result = SourceRun({"source": {"spec": f"sim:{settings.venue}", "kind": "sim",
                                   "frames_used": run.session.frames, "frames_dropped": 0},
                        **run.report}, run.session, stats, run.config)
    result.files = _write(result, options.out, sim_source=run.source)
    return result


def _source_stats(name: str, source: Any, session: Session) -> SourceStats:
    stats = SourceStats(name, frames=session.frames)
    camera = getattr(source, "camera", None)
    if camera is not None:
        stats.dropped = int(getattr(source, "dropped", 0))
        stats.detections = camera.detections_done
        stats.odometry_failures = camera.odometry_failures
        stats.trajectory = camera.trajectory
        stats.truth = camera.truth
        recorded = getattr(source, "frames", None)   # a folder's list; a camera has none
        if isinstance(recorded, list):
            stats.recorded_stamps = [float(f.t) for f in recorded]
        if camera.start is not None:
            stats.start = {"up_from": camera.start.up_from,
                           "camera_height_m": round(camera.start.height_m, 3),
                           "height_from": camera.start.height_from}
    return stats


def _source_report(stats: SourceStats, config: SeatcaneConfig) -> dict[str, Any]:
    report: dict[str, Any] = {"frames_used": stats.frames, "frames_dropped": stats.dropped}
    if stats.kind in CAMERA_SOURCES:
        report.update({"poses": config.source.poses.value, "realtime": config.source.realtime,
                       "detections": stats.detections,
                       "odometry_failures": stats.odometry_failures,
                       "first_frame": stats.start})
    return report


def _walk_report(session: Session) -> dict[str, Any]:
    concluded = session.log.concluded_t
    return {"walked": session.log.start_t is not None and concluded is None,
            "concluded_at_t": concluded,
            "note": None if concluded is None else (
                f"the source's frames ended at t={concluded:.1f} s while scanning: the seat "
                "was chosen from the map then, the path planned and announced from the last "
                "pose; a recording cannot walk, so guidance did not run")}


def realtime_figures(session: Session, stats: SourceStats) -> dict[str, Any]:
    """Frames and detections per second, frame → motor command latency, the worst stall."""
    wall = np.asarray(session.log.output_wall_s)
    latency = np.asarray(session.log.latency_ms)
    span = float(wall[-1] - wall[0]) if len(wall) >= 2 else math.nan
    # A stall: how much longer the loop took between two outputs than the recording's own
    # spacing before the later frame (the recording has gaps of its own: a frame with no
    # depth); frames dropped meanwhile do not excuse it.
    processed = np.asarray([t for t, _ in stats.trajectory][:len(wall)])
    recorded = np.asarray(sorted(stats.recorded_stamps))
    if len(wall) >= 2 and len(processed) == len(wall) and len(recorded) >= 2:
        at = np.searchsorted(recorded, processed[1:])
        spacing = processed[1:] - recorded[np.clip(at - 1, 0, len(recorded) - 1)]
        stall = np.diff(wall) - np.clip(spacing, 0.0, None)
    else:
        stall = np.diff(wall) - (1.0 / 30.0)
    return {
        "frames_processed": len(wall),
        "frames_dropped": stats.dropped,
        "frames_per_s": round((len(wall) - 1) / span, 2) if span > 0 else None,
        "detections_per_s": round(stats.detections / span, 2) if span > 0 else None,
        "latency_p50_ms": round(float(np.percentile(latency, 50)), 1) if len(latency) else None,
        "latency_p99_ms": round(float(np.percentile(latency, 99)), 1) if len(latency) else None,
        "latency_max_ms": round(float(latency.max()), 1) if len(latency) else None,
        "worst_stall_ms": round(max(0.0, float(stall.max())) * 1e3, 1) if len(wall) >= 2
        else None,
    }


def _truth_report(stats: SourceStats, config: SeatcaneConfig, source: Any,
                  options: RunOptions) -> dict[str, Any] | None:
    """ATE of the camera's trajectory, and of Open3D's full-resolution odometry alone."""
    if len(stats.truth) < 3:
        return None
    from slam.eval.trajectory import ate_se3

    by_t = dict(stats.trajectory)
    stamps = [t for t, _ in stats.truth if t in by_t]
    truth = [pose for t, pose in stats.truth if t in by_t]
    estimate = [by_t[t] for t in stamps]
    report: dict[str, Any] = {
        "frames": len(stamps), "alignment": "SE(3) Umeyama, no scale (evo)",
        "ate_m": round(ate_se3(stamps, estimate, truth), 4)
        if config.source.poses is PoseMode.ODOMETRY else 0.0}
    if options.baseline_odometry and hasattr(source, "baseline_trajectory"):
        base_stamps, base = source.baseline_trajectory(stamps)
        truth_at = dict(stats.truth)
        report["open3d_full_resolution_ate_m"] = round(
            ate_se3(base_stamps, base, [truth_at[t] for t in base_stamps]), 4)
    return report


def _write(run: SourceRun, out: Path, sim_source: Any = None) -> list[Path]:
    from seatcane.report import save_run_png
    from slam.grid.map_io import save_ros_map
    from slam.landmarks.map_output import write_camera_tum, write_landmarks_json

    session = run.session
    try:
        files = [write_landmarks_json(session.slam, out / "landmarks.json"),
                 *save_ros_map(session.grid(), out, "map"),
                 save_run_png(session, sim_source, out / "map.png"),
                 write_camera_tum(run.source_stats.trajectory, out / "trajectory.tum")
                 if run.source_stats.trajectory else _planar_tum(session, out),
                 out / "config.yaml"]
        write_config(run.config, out / "config.yaml")
        partial = out / "run.json.partial"
        partial.write_text(json.dumps(run.report, indent=2, default=_jsonable))
        os.replace(partial, out / "run.json")
    except OSError as exc:
        raise RunError(f"{out}: cannot write the report: {exc}") from None
    return [*files, out / "run.json"]


def _planar_tum(session: Session, out: Path) -> Path:
    from slam.landmarks.map_output import write_tum

    return write_tum(session.slam.trajectory(), out / "trajectory.tum")


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
