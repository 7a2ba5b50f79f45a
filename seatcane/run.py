"""The session on any frame source: the loop that ``seatcane demo`` and ``live`` run.

Each frame: the source gives it, the session steps, its sentences go to the speaker, its
motor output to the haptic device (when one is attached) and back to the source (a
simulated user walks by it). Observers see every step (a simulated run keeps its user's
goal in step with the session's). The run ends when the session does (arrived, no seat,
tracking lost), when the source has no more frames, or at the paper's cut-offs.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from haptics.driver import HapticOutput
from seatcane.config import SeatcaneConfig
from seatcane.session import Session, SessionFrame, SessionOutput, SessionState
from seatcane.sources import FrameSource
from seatcane.sources.recording import RecordingWriter
from seatcane.speech import Speaker, make_speaker
from seatcane_common.affinity import pinned
from semantics.roles import ClassRole
from social.scoring import explain_choice, ranking_rows

if TYPE_CHECKING:
    from seatcane.viewer import Viewer

log = logging.getLogger(__name__)

# Past the scan time-out and the navigation cut-off, a run stops whatever the state (a
# margin for the start and stop sequences).
RUN_MARGIN_S = 10.0
# The viewer is redrawn this often (in the session's time): drawing takes tens of ms.
VIEWER_PERIOD_S = 1.0

Observer = Callable[[Session, SessionFrame, SessionOutput], None]


@dataclass
class Progress:
    t: float
    state: SessionState
    seats_seen: int
    coverage: float


def reproducible_config(config: SeatcaneConfig) -> SeatcaneConfig:
    """The configuration with planning bounded by iterations, not time, so that the run
    plans the same on any machine and under any load: what a recorded run (for its replay)
    and a simulated one (for its saved configuration) use."""
    if config.navigation.max_iterations is not None:
        return config
    return config.model_copy(update={"navigation": config.navigation.model_copy(
        update={"max_iterations": config.session.reproducible_plan_iterations})})


def run_session(config: SeatcaneConfig, source: FrameSource, *, source_name: str,
                speaker: Speaker | None = None, haptics: HapticOutput | None = None,
                progress: Callable[[Progress], None] | None = None,
                record_dir: Path | None = None, viewer: Viewer | None = None,
                observers: Sequence[Observer] = (), settle: bool = False,
                conclude: bool = False) -> Session:
    """The session on ``source`` until it is done; with ``record_dir``, every frame and
    output is recorded there (give a :func:`reproducible_config`). With ``settle``, the map
    is settled at the end (``ObjectSlam.finish``): for a report against the truth; the user
    has no use for it once the walk is over. With ``conclude``, a source whose frames end
    while the session scans (a recording: it cannot walk) has the seat chosen, the path
    planned and announced from its last pose (``Session.conclude``)."""
    session = Session(config, source.intrinsics)
    limit = config.social.scan_timeout_s + config.session.navigation_timeout_s + RUN_MARGIN_S
    speaker = speaker or make_speaker(config.session.speech)
    recorder: RecordingWriter | None = None
    try:
        if record_dir is not None:
            recorder = RecordingWriter(record_dir, config, source.intrinsics, source_name)
        # A camera source with a detection worker gives the loop a core of its own (an
        # optional attribute: the simulated and recorded sources detect inline).
        loop_cores: frozenset[int] | None = getattr(source, "loop_cores", None)
        with blas_threads(config.session.blas_threads), pinned(loop_cores):
            last_t = _loop(source, session, speaker, haptics, recorder,
                           _with_viewer(progress, viewer, session), limit, observers)
            if conclude and not session.done and last_t is not None:
                for sentence in session.conclude(last_t).say:
                    speaker.say(sentence)
    finally:
        speaker.close()
        if recorder is not None:
            recorder.close()
    if settle:
        session.slam.finish()
    if viewer is not None:
        viewer.draw(session)
    return session


def blas_threads(limit: int | None) -> contextlib.AbstractContextManager[object]:
    """BLAS limited to ``limit`` threads while the block runs (process-wide; restored after);
    no change for None."""
    if limit is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=limit, user_api="blas")


def _loop(source: FrameSource, session: Session, speaker: Speaker,
          haptics: HapticOutput | None, recorder: RecordingWriter | None,
          progress: Callable[[Progress], None] | None, limit_s: float,
          observers: Sequence[Observer]) -> float | None:
    """Frames in, outputs out, until the session is done, the source ends or ``limit_s``;
    the last frame's time."""
    last_t = None
    while not session.done:
        frame = source.frame()
        if frame is None or frame.t > limit_s:
            break
        last_t = frame.t
        if haptics is not None and not haptics.connected:
            frame = replace(frame, haptics_connected=False)
        output = session.step(frame)
        for observer in observers:
            observer(session, frame, output)
        for sentence in output.say:
            speaker.say(sentence)
        if haptics is not None:
            _play(haptics, output)
        out_s = time.perf_counter()
        session.log.output_wall_s.append(out_s)
        if frame.received_s is not None:
            session.log.latency_ms.append((out_s - frame.received_s) * 1e3)
        if recorder is not None:
            recorder.write(frame, output)
        source.apply(output, haptics is None or haptics.connected)
        if progress is not None:
            progress(Progress(frame.t, session.state, session.seats_seen(),
                              session.log.scan_coverage))
    return last_t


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


def choice_report(session: Session) -> dict[str, Any]:
    """The seat ranking at the choice — every candidate with its terms, and where its
    landmark is — and one sentence on why (``ranking``, ``explanation``)."""
    selection = session.log.selection
    if selection is None:   # no choice made: the last scoring, if any, still says why
        selection = session.last_selection
    if selection is None:
        return {"ranking": [], "explanation": "No seat was scored: no seat was mapped."}
    landmarks = session.slam.landmarks
    rows = ranking_rows(selection)
    for row in rows:
        landmark_id = session.scored_landmark(str(row["id"]))
        landmark = None if landmark_id is None else landmarks.get(landmark_id)
        if landmark is not None:
            row["landmark_id"] = landmark.id
            row["class"] = landmark.cls
            row["position"] = [round(float(v), 3) for v in landmark.mean]
            row["observations"] = landmark.observations
    live = session.slam.live_landmarks()
    counts = {role: sum(1 for lm in live if lm.role == role.value)
              for role in (ClassRole.HUMAN, ClassRole.OCCUPIED, ClassRole.SUCCESS)}
    return {"ranking": rows,
            "explanation": explain_choice(selection, counts[ClassRole.HUMAN],
                                          counts[ClassRole.OCCUPIED],
                                          counts[ClassRole.SUCCESS])}


def session_report(config: SeatcaneConfig, session: Session) -> dict[str, Any]:
    """What the session decided and said, and how fast it ran: any source's run."""
    log_ = session.log
    goal = session.goal
    frame_ms = np.array(log_.frame_ms) if log_.frame_ms else np.array([np.nan])
    return {
        "seed": config.seed,
        "goal": None if goal is None else {
            "landmark_id": goal.landmark_id, "class": goal.cls,
            "position": list(goal.position)},
        "seat_found": goal is not None,
        "scan_time_s": log_.scan_end_t,
        "verbal_overview": config.session.verbal_overview,
        "states": [{"t": t, "state": state} for t, state in log_.states],
        "said": [{"t": t, "sentence": s} for t, s in log_.said],
        "final_state": session.state.value,
        **choice_report(session),
        # Why no path was found to the seats tried (landmark → reason): with no goal, what
        # the map said of each (the last try: through seen, then unseen space).
        # When the reactive stop held the user: something ahead that the map did not have.
        "reactive_stops": [round(t, 3) for t in log_.reactive_stops],
        "rechoices": [{"t": round(r.t, 3), "from_landmark": r.from_landmark,
                       "to_landmark": r.to_landmark, "from_score": round(r.from_score, 3),
                       "to_score": round(r.to_score, 3)} for r in log_.rechoices],
        "no_path": {f"L{k}": v for k, v in sorted(session.planner.failures.items())},
        "path_narrowest_clearance_m": log_.narrowest_m,
        # Walks further to look (no good seat in view): where to, what was expected there,
        # and the metres walked there and while looking round.
        "explorations": [{"t": trip.t, "goal": [round(v, 3) for v in trip.goal],
                          "gain_m2": round(trip.gain_m2, 2),
                          "distance_m": round(trip.distance_m, 2),
                          "looked_at_t": trip.looked_t,
                          "looked_from": None if trip.looked_from is None
                          else [round(v, 3) for v in trip.looked_from],
                          "walked_m": round(trip.walked_m, 2)}
                         for trip in log_.explorations],
        "explored_m": round(sum(trip.walked_m for trip in log_.explorations), 2),
        "timing_ms": {"frame_p50": float(np.median(frame_ms)),
                      "frame_p95": float(np.percentile(frame_ms, 95)),
                      "plan": float(np.median(log_.plan_ms)) if log_.plan_ms else None},
    }
