"""``seatcane demo``: the session on the simulated source, and its report against the truth.

The loop is the one every source runs (``seatcane.run``); this adds what only a simulation
knows: which venue object the chosen seat is (joined through the goal landmark's
observations, ``slam.eval.truth.landmark_owner``), so that the simulated user stops when the
cane touches it; whether the user got there, what they touched, and the map's accuracy.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from shapely.geometry import Point

from haptics.driver import HapticOutput
from seatcane.config import SeatcaneConfig, resolve_simulation, write_config
from seatcane.report import save_run_png
from seatcane.run import Progress, reproducible_config, run_session, session_report
from seatcane.runners.evaluation import at_times
from seatcane.session import Goal, Session, SessionFrame, SessionOutput, SessionState
from seatcane.sources.sim import SimEvents, SimSource
from seatcane.speech import Speaker
from sim.groundtruth import object_positions
from sim.user import obstacles_by_phase
from sim.venues import Venue, load_venue
from slam.eval.metrics import ate_rmse
from slam.eval.truth import landmark_owner, score_slam
from slam.landmarks.map_output import write_tum

if TYPE_CHECKING:
    from seatcane.viewer import Viewer


@dataclass
class SessionRun:
    report: dict[str, Any]
    session: Session
    source: SimSource
    config: SeatcaneConfig
    files: list[Path] = field(default_factory=list)


class GoalFollower:
    """Keeps the simulated user's goal the venue object the session's goal landmark is (its
    observations' majority truth when the goal was set)."""

    def __init__(self, source: SimSource) -> None:
        self.source = source
        self.goal: Goal | None = None
        self.owner: str | None = None

    def __call__(self, session: Session, frame: SessionFrame, output: SessionOutput) -> None:
        del frame, output
        if session.goal is not None and session.goal is not self.goal:
            self.goal = session.goal
            self.owner = landmark_owner(session.slam, self.source.truth,
                                        session.goal.landmark_id)
        if self.goal is not None and self.source.goal_id != self.owner:
            self.source.set_goal(self.owner)


def run_simulated_session(config: SeatcaneConfig, *, venue: Venue | None = None,
                          out_dir: Path | None = None, events: SimEvents | None = None,
                          speaker: Speaker | None = None, haptics: HapticOutput | None = None,
                          progress: Callable[[Progress], None] | None = None,
                          record_dir: Path | None = None,
                          viewer: Viewer | None = None) -> SessionRun:
    """The session on the simulated source; with ``record_dir``, every frame and output is
    recorded there. Planning is bounded by iterations (``reproducible_config``): the saved
    ``config.yaml`` given back, or the recording replayed, decides the same."""
    config = reproducible_config(resolve_simulation(config))
    venue = venue or load_venue(config.venue)
    source = SimSource(venue, config, events)
    follower = GoalFollower(source)
    session = run_session(config, source, source_name=f"sim:{venue.name}", speaker=speaker,
                          haptics=haptics, progress=progress, record_dir=record_dir,
                          viewer=viewer, observers=[follower], settle=True)
    run = SessionRun(simulated_report(config, venue, session, source, follower.owner),
                     session, source, config)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "run.json").write_text(json.dumps(run.report, indent=2))
        write_config(config, out_dir / "config.yaml")
        run.files += [out_dir / "run.json", out_dir / "config.yaml",
                      write_tum(session.slam.trajectory(), out_dir / "trajectory.tum"),
                      save_run_png(session, source, out_dir / "map.png")]
    return run


def _reached_at(session: Session, source: SimSource, venue: Venue, owner: str | None
                ) -> float | None:
    """When the user got to the seat: the cane touched it, or guidance ended with the seat
    within the cane's reach of the user (who then finds it with the cane)."""
    user = source.user
    if user is None or session.goal is None:
        return None
    if user.reached:
        return user.reached_t
    if session.state is not SessionState.ARRIVED or owner is None:
        return None
    seat = venue.object(owner)
    gap = seat.footprint().distance(Point(user.pose[0], user.pose[1]))
    return session.log.end_t if gap <= session.config.cane.tip_reach_m else None


def simulated_report(config: SeatcaneConfig, venue: Venue, session: Session, source: SimSource,
                     owner: str | None) -> dict[str, Any]:
    """``run.json``: the session's own report, and what the truth says of it."""
    report = session_report(config, session)
    user = source.user
    start_t = session.log.start_t
    reached_t = _reached_at(session, source, venue, owner)
    # The venue as it was (a person who sat down during the walk is not a mapped object's).
    truth_xy, seats = object_positions(venue, source.T_world_venue)
    score = score_slam(session.slam, source.truth, truth_xy, seats)
    keyframe_truth = at_times([(t, true) for t, true, _ in source.walk_poses],
                              session.slam.keyframe_times)
    contacts = user.contacts if user is not None else []
    if report["goal"] is not None:
        report["goal"]["matched_object_id"] = owner
    return {
        "venue": venue.name,
        **report,
        "expected_preferred": list(venue.expected_preferred),
        "socially_preferred": bool(owner is not None and owner in venue.expected_preferred),
        "reached": reached_t is not None,
        "navigation_time_s": reached_t - start_t if reached_t is not None and
        start_t is not None else None,
        "collisions": user.collisions if user is not None else 0,
        # Fig. 7 counts the obstacles a user touched, not the touches: both are kept.
        "obstacles_touched": len({c.object_id for c in contacts}),
        # Apart: what the cane found, what the body ran into, and people touched at all.
        "cane_contacts": sum(1 for c in contacts if c.part == "cane"),
        "body_contacts": sum(1 for c in contacts if c.part == "body"),
        "people_contacts": sum(1 for c in contacts if _is_person(venue, c.object_id)),
        "contacts": [{"t": round(c.t, 3), "object_id": c.object_id, "part": c.part,
                      "activity": str(c.activity), "walked_m": c.walked_m}
                     for c in contacts],
        # Each obstacle touched counted once, where it was first touched: the turn in place
        # before the first step, a turn in place later, walking, or standing.
        "obstacles_touched_by_phase": obstacles_by_phase(contacts),
        "world_in_venue": list(source.start),
        "slam": {"ate_rmse_m": ate_rmse(session.slam.trajectory(), keyframe_truth),
                 "landmark_rmse_m": score.landmark_rmse_m,
                 "association_precision": score.precision,
                 "association_recall": score.recall,
                 "duplicate_landmarks": score.duplicates},
    }


def _is_person(venue: Venue, object_id: str) -> bool:
    """Whether a contact's object is a person (walls and drop-offs are not objects)."""
    return any(obj.id == object_id and obj.cls == "person" for obj in venue.objects)
