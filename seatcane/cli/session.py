"""``seatcane demo``, ``live`` and ``replay``: the session on a simulated venue, on a camera,
and from a recording."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from seatcane.cli.base import ConfigOption, SeedOption

if TYPE_CHECKING:
    from seatcane.config import SeatcaneConfig
    from seatcane.run import Progress


def _settings(config: Path | None, overrides: dict[str, Any], *, verbal: bool,
              speech: bool, simulated: bool) -> SeatcaneConfig:
    from seatcane.config import load_config

    settings = load_config(config, {k: v for k, v in overrides.items() if v is not None},
                           simulated=simulated)
    session = settings.session.model_copy(update={
        "verbal_overview": settings.session.verbal_overview and verbal,
        "speech": settings.session.speech and speech})
    return settings.model_copy(update={"session": session})


def demo(
    venue: Annotated[str | None, typer.Option(
        help="Built-in venue name or a venue YAML file (default: the configuration's).")]
    = None,
    seed: SeedOption = None,
    no_verbal: Annotated[bool, typer.Option("--no-verbal",
                                            help="No verbal overview of the seat.")] = False,
    no_speech: Annotated[bool, typer.Option("--no-speech",
                                            help="Print what would be said.")] = False,
    out: Annotated[Path, typer.Option(help="Folder for the run's files.")] = Path("runs/demo"),
    config: ConfigOption = None,
    record: Annotated[Path | None, typer.Option(
        help="Record every frame and decision to this folder (for seatcane replay).")] = None,
    viewer: Annotated[bool, typer.Option("--viewer",
                                         help="Show the map live in meshcat (127.0.0.1).")]
    = False,
) -> None:
    """The main job on a simulated venue: scan, choose a seat, plan, announce, guide, arrive."""
    from seatcane.runners.sim_session import run_simulated_session

    show = _progress_printer(coverage=True)

    settings = _settings(config, {"venue": venue, "seed": seed}, verbal=not no_verbal,
                         speech=not no_speech, simulated=True)
    live_view = None
    if viewer:
        from seatcane.viewer import Viewer

        live_view = Viewer()
        typer.echo(f"viewer: {live_view.web_url}")
    try:
        run = run_simulated_session(settings, out_dir=out, progress=show, record_dir=record,
                                    viewer=live_view)
    finally:
        if live_view is not None:
            live_view.close()
    report = run.report
    for said in report["said"]:
        typer.echo(f"  said at {said['t']:.1f} s: \"{said['sentence']}\"")
    goal = report["goal"]
    if goal is None:
        typer.echo(f"{report['venue']}: no seat ({report['final_state']}).")
    else:
        preferred = "the socially preferred seat" if report["socially_preferred"] else \
            f"not the preferred one ({', '.join(report['expected_preferred']) or 'none'})"
        walk = (f"reached in {report['navigation_time_s']:.1f} s" if report["reached"]
                else "not reached")
        typer.echo(f"{report['venue']}: {goal['class']} {goal['matched_object_id']} chosen, "
                   f"{preferred}; {walk}, {report['collisions']} collisions; scan "
                   f"{report['scan_time_s']:.1f} s; frames p50 "
                   f"{report['timing_ms']['frame_p50']:.1f} ms, p95 "
                   f"{report['timing_ms']['frame_p95']:.1f} ms.")
    typer.echo(f"Wrote {out}/ ({', '.join(p.name for p in run.files)})")


def run(
    source: Annotated[str, typer.Option(
        "--source", help="sim:VENUE | tum:DIR | bag:FILE (.db3/.bag) | recording:DIR | "
        "realsense[:SERIAL].")],
    poses: Annotated[str | None, typer.Option(
        help="odometry (the camera's own, the default) or groundtruth (the source's motion "
        "capture).")] = None,
    intrinsics: Annotated[str | None, typer.Option(
        help="fx,fy,cx,cy or a file holding 'fx fy cx cy' (a TUM folder without its "
        "intrinsics.txt).")] = None,
    camera_height: Annotated[float | None, typer.Option(
        help="The camera's height above the floor at the first frame, m (default: the floor "
        "seen, else the source's).")] = None,
    realtime: Annotated[bool, typer.Option(
        "--realtime", help="Frames at the recording's rate, dropped when the loop is late, "
        "as a live camera's (always on for realsense).")] = False,
    out: Annotated[Path, typer.Option(help="Folder for the run's report.")] = Path("runs/run"),
    config: ConfigOption = None,
    record: Annotated[Path | None, typer.Option(
        help="realsense: record the camera's streams to this .db3 (play it with bag:FILE).")]
    = None,
    no_speech: Annotated[bool, typer.Option("--no-speech",
                                            help="Print what would be said.")] = False,
    no_baseline: Annotated[bool, typer.Option(
        "--no-baseline", help="Against ground truth, skip Open3D's full-resolution odometry "
        "(about 0.3 s a frame) beside the trajectory's ATE.")] = False,
    viewer: Annotated[bool, typer.Option("--viewer",
                                         help="Show the map live in meshcat (127.0.0.1).")]
    = False,
) -> None:
    """The session on any source, and its report (run.json, landmarks.json, map.pgm/yaml,
    map.png, trajectory.tum, config.yaml) in --out."""
    from seatcane.config import PoseMode, load_config
    from seatcane.run_source import RunOptions, run_source
    from seatcane.sources import parse_spec
    from seatcane.sources.tum import intrinsics_option
    from seatcane_common.errors import SeatcaneError

    name, _ = parse_spec(source)
    if poses is not None and poses not in PoseMode._value2member_map_:
        raise SeatcaneError(f"--poses must be odometry or groundtruth, got {poses!r}")
    settings = load_config(config, simulated=name == "sim")
    options = RunOptions(
        out=out, poses=None if poses is None else PoseMode(poses),
        intrinsics=None if intrinsics is None else intrinsics_option(intrinsics),
        realtime=True if realtime else None, camera_height_m=camera_height, record=record,
        speech=not no_speech, baseline_odometry=not no_baseline)
    live_view = None
    if viewer:
        from seatcane.viewer import Viewer

        live_view = Viewer()
        typer.echo(f"viewer: {live_view.web_url}")
    try:
        result = run_source(source, options, settings, viewer=live_view,
                            progress=_progress_printer())
    finally:
        if live_view is not None:
            live_view.close()
    _print_summary(result.report)
    typer.echo(f"Wrote {out}/ ({', '.join(p.name for p in result.files)})")


def _progress_printer(coverage: bool = False) -> Callable[[Progress], None]:
    """A line at each change of state (with the scan's coverage, for a simulated run)."""
    last: list[str] = []

    def show(progress: Progress) -> None:
        if not last or last[0] != progress.state.value:
            last[:] = [progress.state.value]
            typer.echo(f"  t={progress.t:5.1f} s  {progress.state.value:<15} seats seen "
                       f"{progress.seats_seen}"
                       + (f", scan coverage {progress.coverage:.0%}" if coverage else ""))

    return show


def _print_summary(report: dict[str, Any]) -> None:
    for said in report["said"]:
        typer.echo(f"  said at {said['t']:.1f} s: \"{said['sentence']}\"")
    typer.echo(f"  {report['explanation']}")
    if report.get("note"):
        typer.echo(f"  ({report['note']})")
    truth = report.get("ground_truth")
    if truth:
        baseline = truth.get("open3d_full_resolution_ate_m")
        typer.echo(f"  ATE {truth['ate_m']:.3f} m over {truth['frames']} frames" + (
            f" (Open3D's full-resolution odometry alone: {baseline:.3f} m)"
            if baseline is not None else ""))
    realtime = report.get("realtime")
    if realtime:
        typer.echo(f"  realtime: {realtime['frames_per_s']} frames/s, "
                   f"{realtime['detections_per_s']} detections/s, latency p50 "
                   f"{realtime['latency_p50_ms']} ms, p99 {realtime['latency_p99_ms']} ms, "
                   f"worst stall {realtime['worst_stall_ms']} ms, "
                   f"{realtime['frames_dropped']} frames dropped")
    goal = report["goal"]
    typer.echo(f"ended: {report['final_state']}" + (
        "" if goal is None else f", goal L{goal['landmark_id']} ({goal['class']}) at "
        f"({goal['position'][0]:.2f}, {goal['position'][1]:.2f})"))


def live(
    port: Annotated[str | None, typer.Option(
        help="Serial port of the handle (default: the Trinket M0 found by its USB ids).")]
    = None,
    camera: Annotated[str | None, typer.Option(
        help="Serial number of the RealSense (default: the only one connected).")] = None,
    record: Annotated[Path | None, typer.Option(
        help="Record every frame and decision to this folder (for seatcane replay).")] = None,
    record_camera: Annotated[Path | None, typer.Option(
        help="Record the camera's streams to this .db3 (for run --source bag:FILE).")] = None,
    no_verbal: Annotated[bool, typer.Option("--no-verbal",
                                            help="No verbal overview of the seat.")] = False,
    config: ConfigOption = None,
) -> None:
    """Guide a cane user live: a RealSense on the cane, the handle on a serial port (run
    --source realsense, with the handle)."""
    from haptics.driver import make_haptics
    from seatcane.run import reproducible_config, run_session
    from seatcane.run_source import RunOptions, configured
    from seatcane.sources import open_source

    settings = _settings(config, {}, verbal=not no_verbal, speech=True, simulated=False)
    settings = settings.model_copy(update={"haptics": settings.haptics.model_copy(
        update={"port": port or settings.haptics.port})})
    spec = "realsense" if camera is None else f"realsense:{camera}"
    settings = configured(settings, spec, RunOptions(out=Path("."), record=record_camera))
    if record is not None:
        settings = reproducible_config(settings)
    source = open_source(spec, settings)
    try:
        haptics = make_haptics(settings.haptics)
        try:
            session = run_session(settings, source, source_name=spec, haptics=haptics,
                                  record_dir=record, progress=_progress_printer())
        finally:
            haptics.close()
    finally:
        source.close()
    typer.echo(f"ended: {session.state.value}")


def replay(
    folder: Annotated[Path, typer.Argument(help="A session recording (seatcane demo --record).")],
) -> None:
    """Play a recording back through the session and check it decides the same."""
    from seatcane.replay import replay as run_replay

    result = run_replay(folder)
    if result.same:
        typer.echo(f"same decisions: {result.frames} frames, ending {result.final_state}")
        return
    for index, recorded, now in result.differences:
        typer.echo(f"frame {index}: recorded {recorded}, now {now}")
    typer.echo(f"{len(result.differences)} or more frames decide differently")
    raise typer.Exit(1)
