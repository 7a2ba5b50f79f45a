"""The session on the simulated source: the loop that ``seatcane demo`` runs, and its report.

Each frame: the source renders and tracks, the session steps, its sentences go to the
speaker, its motor output to the haptic device (when one is attached) and to the simulated
user, who walks by it. The run ends when the session does (arrived, no seat, tracking lost)
or at the paper's cut-offs.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from haptics.driver import HapticOutput
from seatcane.config import SeatcaneConfig, write_config
from seatcane.recording import RecordingWriter
from seatcane.report import save_run_png
from seatcane.session import Session, SessionFrame, SessionOutput, SessionState
from seatcane.sim_source import SimEvents, SimSource
from seatcane.slam_run import score_slam
from seatcane.speech import Speaker, make_speaker
from seatcane_common.pinhole import PinholeLike
from sim.venues import Venue, load_venue
from slam.map_output import write_tum
from slam.metrics import ate_rmse

if TYPE_CHECKING:
    from seatcane.viewer import Viewer

log = logging.getLogger(__name__)

# Past the scan time-out and the navigation cut-off, a run stops whatever the state (a
# margin for the start and stop sequences).
RUN_MARGIN_S = 10.0
# The viewer is redrawn this often (in the session's time): drawing takes tens of ms.
VIEWER_PERIOD_S = 1.0


@dataclass
class Progress:
    t: float
    state: SessionState
    seats_seen: int
    coverage: float


@dataclass
class SessionRun:
    report: dict[str, Any]
    session: Session
    source: SimSource
    files: list[Path] = field(default_factory=list)


def run_simulated_session(config: SeatcaneConfig, *, venue: Venue | None = None,
                          out_dir: Path | None = None, events: SimEvents | None = None,
                          speaker: Speaker | None = None, haptics: HapticOutput | None = None,
                          progress: Callable[[Progress], None] | None = None,
                          record_dir: Path | None = None,
                          viewer: Viewer | None = None) -> SessionRun:
    """The session on the simulated source; with ``record_dir``, every frame and output is
    recorded there (planning bounded by iterations, so a replay decides the same)."""
    venue = venue or load_venue(config.venue)
    if record_dir is not None and config.navigation.max_iterations is None:
        config = config.model_copy(update={"navigation": config.navigation.model_copy(
            update={"max_iterations": config.session.record_plan_iterations})})
    source = SimSource(venue, config, events)
    session = Session(config, source.intrinsics)
    speaker = speaker or make_speaker(config.session.speech)
    recorder = RecordingWriter(record_dir, config, source.intrinsics, f"sim:{venue.name}") \
        if record_dir is not None else None
    limit = config.social.scan_timeout_s + config.session.navigation_timeout_s + RUN_MARGIN_S
    try:
        _loop(source, session, speaker, haptics, recorder, _with_viewer(progress, viewer,
                                                                          session), limit)
    finally:
        speaker.close()
        if recorder is not None:
            recorder.close()
    session.slam.finish()
    if viewer is not None:
        viewer.draw(session)
    run = SessionRun(_report(config, venue, session, source), session, source)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        run.files.append(out_dir / "run.json")
        (out_dir / "run.json").write_text(json.dumps(run.report, indent=2))
        write_config(config, out_dir / "config.yaml")
        run.files.append(out_dir / "config.yaml")
        run.files.append(write_tum(session.slam.trajectory(), out_dir / "trajectory.tum"))
        run.files.append(save_run_png(session, source, out_dir / "map.png"))
    return run


class FrameSource(Protocol):
    """What the loop reads frames from and plays outputs to (simulated or live)."""

    def frame(self) -> SessionFrame: ...

    def apply(self, output: SessionOutput, handle_connected: bool = True) -> None: ...


def _loop(source: FrameSource, session: Session, speaker: Speaker,
          haptics: HapticOutput | None, recorder: RecordingWriter | None,
          progress: Callable[[Progress], None] | None, limit_s: float) -> None:
    """Frames in, outputs out, until the session is done or ``limit_s`` has passed."""
    while not session.done:
        frame = source.frame()
        if frame.t > limit_s:
            break
        if haptics is not None and not haptics.connected:
            frame = replace(frame, haptics_connected=False)
        output = session.step(frame)
        if isinstance(source, SimSource) and session.goal is not None and \
                source.goal_id != session.goal.true_object_id:
            source.set_goal(session.goal.true_object_id)
        for sentence in output.say:
            speaker.say(sentence)
        if haptics is not None:
            _play(haptics, output)
        if recorder is not None:
            recorder.write(frame, output)
        source.apply(output, haptics is None or haptics.connected)
        if progress is not None:
            progress(Progress(frame.t, session.state, _seats_seen(session),
                              session.log.scan_coverage))


def run_live_session(config: SeatcaneConfig, source: FrameSource, intrinsics: PinholeLike, *,
                     haptics: HapticOutput | None = None, speaker: Speaker | None = None,
                     record_dir: Path | None = None,
                     progress: Callable[[Progress], None] | None = None) -> Session:
    """The session on a live source (a RealSense on the cane), optionally recorded."""
    if record_dir is not None and config.navigation.max_iterations is None:
        config = config.model_copy(update={"navigation": config.navigation.model_copy(
            update={"max_iterations": config.session.record_plan_iterations})})
    session = Session(config, intrinsics)
    speaker = speaker or make_speaker(config.session.speech)
    recorder = RecordingWriter(record_dir, config, intrinsics, "realsense") \
        if record_dir is not None else None
    limit = config.social.scan_timeout_s + config.session.navigation_timeout_s + RUN_MARGIN_S
    try:
        _loop(source, session, speaker, haptics, recorder, progress, limit)
    finally:
        speaker.close()
        if recorder is not None:
            recorder.close()
    return session


def _with_viewer(progress: Callable[[Progress], None] | None, viewer: Viewer | None,
                 session: Session) -> Callable[[Progress], None] | None:
    """The progress callback, plus a redraw of the viewer every VIEWER_PERIOD_S."""
    if viewer is None:
        return progress
    last = [-float("inf")]

    def both(update: Progress) -> None:
        if progress is not None:
            progress(update)
        if update.t - last[0] >= VIEWER_PERIOD_S:
            last[0] = update.t
            viewer.draw(session)

    return both


def _play(haptics: HapticOutput, output: SessionOutput) -> None:
    if not haptics.connected:
        return
    if output.pattern is not None:
        haptics.play(output.pattern)
    elif output.code is not None:
        haptics.set_code(output.code)
    elif output.state not in (SessionState.START, SessionState.ARRIVED):
        haptics.stop()


def _reached_at(session: Session, source: SimSource, venue: Venue) -> float | None:
    """When the user got to the seat: the cane touched it, or guidance ended with the seat
    within the cane's reach of the user (who then finds it with the cane)."""
    user = source.user
    if user is None or session.goal is None:
        return None
    if user.reached:
        return user.reached_t
    if session.state is not SessionState.ARRIVED or session.goal.true_object_id is None:
        return None
    from shapely.geometry import Point

    seat = venue.object(session.goal.true_object_id)
    gap = seat.footprint().distance(Point(user.pose[0], user.pose[1]))
    return session.log.end_t if gap <= session.config.sim.cane.cane_reach_m else None


def _seats_seen(session: Session) -> int:
    return sum(1 for lm in session.slam.live_landmarks()
               if lm.role == "seat" and lm.observations >= session.config.session.min_observations)


def _report(config: SeatcaneConfig, venue: Venue, session: Session, source: SimSource
            ) -> dict[str, Any]:
    log_ = session.log
    goal = session.goal
    user = source.user
    start_t = log_.start_t
    reached_t = _reached_at(session, source, venue)
    reached = reached_t is not None
    navigation_time = reached_t - start_t if reached_t is not None and start_t is not None \
        else None
    score = score_slam(session.slam, venue, source.T_world_venue)
    truth = dict(source.truth)
    keyframe_truth = [(t, truth[t]) for t in session.slam.keyframe_times if t in truth]
    frame_ms = np.array(log_.frame_ms) if log_.frame_ms else np.array([np.nan])
    matched = goal.true_object_id if goal is not None else None
    contacts = user.contacts if user is not None else []
    return {
        "venue": venue.name,
        "seed": config.seed,
        "goal": None if goal is None else {
            "landmark_id": goal.landmark_id, "class": goal.cls,
            "position": list(goal.position), "matched_object_id": matched},
        "expected_preferred": list(venue.expected_preferred),
        "socially_preferred": bool(matched is not None and matched in venue.expected_preferred),
        "seat_found": goal is not None,
        "reached": reached,
        "navigation_time_s": navigation_time,
        "scan_time_s": log_.scan_end_t,
        "collisions": user.collisions if user is not None else 0,
        # Fig. 7 counts the obstacles a user touched, not the touches: both are kept.
        "obstacles_touched": len({c.object_id for c in contacts}),
        "contacts": [{"t": round(c.t, 3), "object_id": c.object_id, "part": c.part}
                     for c in contacts],
        "verbal_overview": config.session.verbal_overview,
        "states": [{"t": t, "state": state} for t, state in log_.states],
        "said": [{"t": t, "sentence": s} for t, s in log_.said],
        "final_state": session.state.value,
        "world_in_venue": list(source.start),
        "slam": {"ate_rmse_m": ate_rmse(session.slam.trajectory(), keyframe_truth),
                 "landmark_rmse_m": score.landmark_rmse_m,
                 "association_precision": score.precision,
                 "association_recall": score.recall,
                 "duplicate_landmarks": score.duplicates},
        "timing_ms": {"frame_p50": float(np.median(frame_ms)),
                      "frame_p95": float(np.percentile(frame_ms, 95)),
                      "plan": float(np.median(log_.plan_ms)) if log_.plan_ms else None},
    }
