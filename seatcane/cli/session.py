"""``seatcane demo``, ``live`` and ``replay``: the session on a simulated venue, on a camera,
and from a recording."""

from __future__ import annotations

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

    last: list[str] = []

    def show(progress: Progress) -> None:
        if not last or last[0] != progress.state.value:
            last[:] = [progress.state.value]
            typer.echo(f"  t={progress.t:5.1f} s  {progress.state.value:<15} seats seen "
                       f"{progress.seats_seen}, scan coverage {progress.coverage:.0%}")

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


def live(
    port: Annotated[str | None, typer.Option(
        help="Serial port of the handle (default: the Trinket M0 found by its USB ids).")]
    = None,
    camera: Annotated[str | None, typer.Option(
        help="Serial number of the RealSense (default: the only one connected).")] = None,
    record: Annotated[Path | None, typer.Option(
        help="Record every frame and decision to this folder (for seatcane replay).")] = None,
    no_verbal: Annotated[bool, typer.Option("--no-verbal",
                                            help="No verbal overview of the seat.")] = False,
    config: ConfigOption = None,
) -> None:
    """Guide a cane user live: a RealSense on the cane, the handle on a serial port."""
    from haptics.driver import make_haptics
    from seatcane.run import reproducible_config, run_session
    from seatcane.sources import open_source

    def show(progress: Progress) -> None:
        typer.echo(f"  t={progress.t:5.1f} s  {progress.state.value:<15} seats seen "
                   f"{progress.seats_seen}")

    settings = _settings(config, {}, verbal=not no_verbal, speech=True, simulated=False)
    settings = settings.model_copy(update={"haptics": settings.haptics.model_copy(
        update={"port": port or settings.haptics.port})})
    if record is not None:
        settings = reproducible_config(settings)
    spec = "realsense" if camera is None else f"realsense:{camera}"
    source = open_source(spec, settings)
    try:
        haptics = make_haptics(settings.haptics)
        try:
            session = run_session(settings, source, source_name=spec, haptics=haptics,
                                  record_dir=record, progress=show)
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
