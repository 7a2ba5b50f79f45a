"""The ``seatcane`` command line: a thin layer over the library.

Errors a user can cause (a bad venue file, a missing file, a bad option) print one clear
message and exit with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Annotated

import typer

from seatcane.cli_errors import fail as _fail
from seatcane.cli_study import study_app
from seatcane_common.errors import SeatcaneError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Perceptive robotic cane: find a socially preferred seat and get there.")
sim_app = typer.Typer(no_args_is_help=True, help="The simulator: venues, rendering.")
app.add_typer(sim_app, name="sim")
slam_app = typer.Typer(no_args_is_help=True,
                       help="Mapping: the landmark factor graph and the occupancy grid.")
app.add_typer(slam_app, name="slam")
nav_app = typer.Typer(no_args_is_help=True, help="Navigation: plan a path to a seat.")
app.add_typer(nav_app, name="nav")
social_app = typer.Typer(no_args_is_help=True, help="Seat choice: anchor and proximity scores.")
app.add_typer(social_app, name="social")
haptics_app = typer.Typer(no_args_is_help=True, help="The haptic device: ports, self-test.")
app.add_typer(haptics_app, name="haptics")
app.add_typer(study_app, name="study")


@app.callback()
def _main(verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log progress.")]
          = False) -> None:
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")


@app.command()
def demo(
    venue: Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")]
    = "room2",
    seed: Annotated[int, typer.Option(help="Random seed of the run.")] = 0,
    no_verbal: Annotated[bool, typer.Option("--no-verbal",
                                            help="No verbal overview of the seat.")] = False,
    no_speech: Annotated[bool, typer.Option("--no-speech",
                                            help="Print what would be said.")] = False,
    out: Annotated[Path, typer.Option(help="Folder for the run's files.")] = Path("runs/demo"),
    config: Annotated[Path | None, typer.Option(help="A YAML configuration file.")] = None,
    record: Annotated[Path | None, typer.Option(
        help="Record every frame and decision to this folder (for seatcane replay).")] = None,
    viewer: Annotated[bool, typer.Option("--viewer",
                                         help="Show the map live in meshcat (127.0.0.1).")]
    = False,
) -> None:
    """The main job on a simulated venue: scan, choose a seat, plan, announce, guide, arrive."""
    from seatcane.config import load_config
    from seatcane.session_run import Progress, run_simulated_session

    last: list[str] = []

    def show(progress: Progress) -> None:
        if not last or last[0] != progress.state.value:
            last[:] = [progress.state.value]
            typer.echo(f"  t={progress.t:5.1f} s  {progress.state.value:<15} seats seen "
                       f"{progress.seats_seen}, scan coverage {progress.coverage:.0%}")

    try:
        settings = load_config(config, {"venue": venue, "seed": seed})
        session_settings = settings.session.model_copy(update={
            "verbal_overview": settings.session.verbal_overview and not no_verbal,
            "speech": settings.session.speech and not no_speech})
        settings = settings.model_copy(update={"session": session_settings})
        live_view = None
        if viewer:
            from seatcane.viewer import Viewer

            live_view = Viewer()
            typer.echo(f"viewer: {live_view.web_url}")
        try:
            run = run_simulated_session(settings, out_dir=out, progress=show,
                                        record_dir=record, viewer=live_view)
        finally:
            if live_view is not None:
                live_view.close()
    except SeatcaneError as exc:
        raise _fail(exc) from exc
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


@app.command()
def live(
    port: Annotated[str | None, typer.Option(
        help="Serial port of the handle (default: the Trinket M0 found by its USB ids).")]
    = None,
    record: Annotated[Path | None, typer.Option(
        help="Record every frame and decision to this folder (for seatcane replay).")] = None,
    no_verbal: Annotated[bool, typer.Option("--no-verbal",
                                            help="No verbal overview of the seat.")] = False,
    config: Annotated[Path | None, typer.Option(help="A YAML configuration file.")] = None,
) -> None:
    """Guide a cane user live: a RealSense on the cane, the handle on a serial port."""
    from haptics.driver import make_haptics
    from seatcane.config import load_config
    from seatcane.realsense_source import RealSenseSource
    from seatcane.session_run import Progress, run_live_session

    def show(progress: Progress) -> None:
        typer.echo(f"  t={progress.t:5.1f} s  {progress.state.value:<15} seats seen "
                   f"{progress.seats_seen}")

    try:
        settings = load_config(config)
        settings = settings.model_copy(update={
            "haptics": settings.haptics.model_copy(update={"port": port or
                                                           settings.haptics.port}),
            "session": settings.session.model_copy(update={
                "verbal_overview": settings.session.verbal_overview and not no_verbal})})
        source = RealSenseSource(settings)
        haptics = make_haptics(settings.haptics)
        try:
            session = run_live_session(settings, source, source.intrinsics, haptics=haptics,
                                       record_dir=record, progress=show)
        finally:
            haptics.close()
            source.close()
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    typer.echo(f"ended: {session.state.value}")


@app.command()
def replay(
    folder: Annotated[Path, typer.Argument(help="A session recording (seatcane demo --record).")],
) -> None:
    """Play a recording back through the session and check it decides the same."""
    from seatcane.replay import replay as run_replay

    try:
        result = run_replay(folder)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    if result.same:
        typer.echo(f"same decisions: {result.frames} frames, ending {result.final_state}")
        return
    for index, recorded, now in result.differences:
        typer.echo(f"frame {index}: recorded {recorded}, now {now}")
    typer.echo(f"{len(result.differences)} or more frames decide differently")
    raise typer.Exit(1)


@sim_app.command("venues")
def sim_venues() -> None:
    """List the built-in venues."""
    from sim.venues import builtin_venue_names, load_venue

    for name in builtin_venue_names():
        venue = load_venue(name)
        seats = len(venue.seats())
        typer.echo(f"{name:<8} {len(venue.objects):>3} objects, {seats:>3} seats  "
                   f"{venue.description}")


@sim_app.command("render")
def sim_render(
    venue: Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")],
    out: Annotated[Path, typer.Option(help="Folder for the PNGs.")],
    seed: Annotated[int, typer.Option(help="Random seed (depth noise).")] = 0,
) -> None:
    """Render the view from the start pose: color.png, depth.png, instances.png, topdown.png."""
    from sim.render import render_venue
    from sim.venues import load_venue

    try:
        summary, _ = render_venue(load_venue(venue), out, seed=seed)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    visible = ", ".join(f"{k} ({v} px)" for k, v in summary.visible.items()) or "no object"
    typer.echo(f"{summary.venue}: {visible}; valid depth {summary.valid_depth_fraction:.1%}")
    for path in summary.files:
        typer.echo(f"  wrote {path}")


@sim_app.command("generate")
def sim_generate(
    kind: Annotated[str, typer.Argument(help="cafe or floor")],
    out: Annotated[Path, typer.Option(help="Venue YAML file to write.")],
    seed: Annotated[int, typer.Option(help="Random seed of the layout.")] = 0,
    size: Annotated[int | None, typer.Option(help="Tables (cafe) or rooms per side (floor).")]
    = None,
) -> None:
    """Write a generated venue (a café, or a floor with a corridor loop) as YAML."""
    from sim.venues.generate import GENERATORS, write_venue_yaml

    if kind not in GENERATORS:
        raise _fail(SeatcaneError(f"unknown generator {kind!r} (known: {', '.join(GENERATORS)})"))
    try:
        params: dict[str, int] = {"seed": seed}
        if size is not None:
            params["size"] = size
        data = GENERATORS[kind](**params)
        venue = write_venue_yaml(data, out)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    typer.echo(f"wrote {out}: {len(venue.objects)} objects, {len(venue.seats())} seats")


@slam_app.command("run")
def slam_run(
    venue: Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")],
    seed: Annotated[int, typer.Option(help="Random seed of the run.")] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the metrics here.")]
    = None,
    out: Annotated[Path | None, typer.Option(
        help="Write trajectory.tum, landmarks.json and graph.g2o here.")] = None,
) -> None:
    """Scan (and, for venues with a route, walk) a simulated venue; map its objects with the
    factor graph and with the paper's EKF on the same observations; print both side by side."""
    import json

    from seatcane.slam_run import run_slam
    from sim.venues import load_venue

    try:
        run = run_slam(load_venue(venue), seed=seed, out_dir=out)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    typer.echo(f"{run.venue} (seed {run.seed}): {run.frames} frames, "
               f"{run.ours['keyframes']} keyframes")
    typer.echo(f"  {'':24}{'ours':>10}{'EKF (paper)':>14}")
    for key in ("association_precision", "association_recall", "duplicate_landmarks",
                "missed_landmarks", "seat_rmse_m", "ate_rmse_m", "landmarks"):
        ours, base = run.ours[key], run.baseline_ekf[key]
        cell = (lambda v: f"{v:.3f}") if isinstance(ours, float) else str
        typer.echo(f"  {key:24}{cell(ours):>10}{cell(base):>14}")
    typer.echo(f"  step: p50 {run.step_ms['p50']:.2f} ms, p99 {run.step_ms['p99']:.2f} ms")
    for path in run.files:
        typer.echo(f"  wrote {path}")
    if json_out is not None:
        json_out.write_text(json.dumps(run.to_json(), indent=2))
        typer.echo(f"  wrote {json_out}")


@slam_app.command("dataset")
def slam_dataset(
    file: Annotated[Path, typer.Argument(help="A GTSAM/g2o 2-D dataset (ODOMETRY/LANDMARK, "
                                              "BR, or VERTEX_SE2/EDGE_SE2 lines).")],
    strip_associations: Annotated[bool, typer.Option(
        help="Ignore the file's landmark ids: our association must find them.")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the figures here.")]
    = None,
) -> None:
    """Run our backend on a dataset file and report against the file's own solution."""
    import json

    from slam.dataset_run import run_dataset

    try:
        report = run_dataset(file, strip_associations=strip_associations)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    for key, value in report.items():
        typer.echo(f"  {key}: {value:.4f}" if isinstance(value, float) else f"  {key}: {value}")
    if json_out is not None:
        json_out.write_text(json.dumps(report, indent=2))
        typer.echo(f"  wrote {json_out}")


@slam_app.command("grid")
def slam_grid(
    venue: Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")],
    seed: Annotated[int, typer.Option(help="Random seed of the run.")] = 0,
    poses: Annotated[str, typer.Option(help="Camera poses: truth or odometry.")] = "truth",
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the metrics here.")]
    = None,
    map_out: Annotated[Path | None, typer.Option(help="Write map.pgm, map.yaml, map.png here.")]
    = None,
) -> None:
    """Scan a simulated venue and build its occupancy grid; print the grid's accuracy."""
    import json

    from seatcane.grid_run import PoseSource, run_grid_scan
    from sim.venues import load_venue

    try:
        source = PoseSource(poses)
    except ValueError:
        raise _fail(SeatcaneError(f"--poses must be truth or odometry, not {poses!r}")) \
            from None
    try:
        run = run_grid_scan(load_venue(venue), seed=seed, poses=source, map_out=map_out)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    grid = run.grid
    typer.echo(f"{run.venue}: {run.frames} frames, poses from {run.poses.value}")
    typer.echo(f"  grid: occupied IoU {grid['occupied_iou']:.3f} (strict "
               f"{grid['occupied_iou_strict']:.3f}), free precision "
               f"{grid['free_precision']:.4f}, seen {grid['seen_fraction']:.1%}")
    typer.echo(f"  fusion per frame: p50 {run.step_ms['p50']:.1f} ms, "
               f"p99 {run.step_ms['p99']:.1f} ms")
    for path in run.files:
        typer.echo(f"  wrote {path}")
    if json_out is not None:
        json_out.write_text(json.dumps(run.to_json(), indent=2))
        typer.echo(f"  wrote {json_out}")


def _floats(text: str | None, count: int, option: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise _fail(SeatcaneError(f"{option} must be {count} numbers, like "
                                  f"{','.join(['1.0'] * count)}")) from None
    if len(values) != count:
        raise _fail(SeatcaneError(f"{option} must be {count} comma-separated numbers"))
    return values


@nav_app.command("plan")
def nav_plan(
    venue: Annotated[str | None, typer.Option(help="Plan on this venue's true map.")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="A ROS map_server YAML.")]
    = None,
    start: Annotated[str | None, typer.Option(help="x,y,yaw (default: the venue's start).")]
    = None,
    goal: Annotated[str | None, typer.Option(help="x,y to reach.")] = None,
    seat: Annotated[str | None, typer.Option(help="Venue object id of the seat to reach.")]
    = None,
    seed: Annotated[int, typer.Option(help="Planner seed.")] = 1,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the plan here.")]
    = None,
    png: Annotated[Path | None, typer.Option(help="Draw grid, tree, raw and pruned path.")]
    = None,
) -> None:
    """Plan with RRT* and the paper's pruning; print the path and the verbal overview."""
    import json

    from navigation.config import NavConfig
    from seatcane.nav_run import plan_in_venue, plan_on
    from sim.venues import load_venue
    from slam.map_io import load_ros_map

    if (venue is None) == (map_file is None):
        raise _fail(SeatcaneError("give exactly one of --venue and --map"))
    if (goal is None) == (seat is None):
        raise _fail(SeatcaneError("give exactly one of --goal and --seat"))
    start_pose = _floats(start, 3, "--start")
    goal_xy = _floats(goal, 2, "--goal")
    config = NavConfig(seed=seed)
    try:
        if venue is not None:
            run = plan_in_venue(load_venue(venue), start=start_pose,  # type: ignore[arg-type]
                                goal=goal_xy, seat_id=seat, config=config,  # type: ignore[arg-type]
                                png=png)
        else:
            if seat is not None:
                raise SeatcaneError("--seat needs --venue (a map file has no seats)")
            if start_pose is None:
                raise SeatcaneError("--start is needed with --map")
            assert map_file is not None
            run = plan_on(load_ros_map(map_file), start_pose,  # type: ignore[arg-type]
                          goal=goal_xy, config=config, png=png)  # type: ignore[arg-type]
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    plan = run.plan
    if not plan.found:
        typer.echo(f"no path: {plan.reason.value if plan.reason else 'unknown'}")
    else:
        points = " → ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in plan.waypoints)
        typer.echo(f"path: {points}")
        typer.echo(f"length {plan.length_m:.2f} m (shortest {run.shortest_m:.2f} m, ratio "
                   f"{plan.length_m / run.shortest_m:.3f}); planned in {plan.plan_ms:.0f} ms")
        typer.echo(f'overview: "{run.overview}"')
    if json_out is not None:
        json_out.write_text(json.dumps(run.to_json(), indent=2))
    if png is not None:
        typer.echo(f"wrote {png}")
    if not plan.found:
        raise typer.Exit(1)


@social_app.command("score")
def social_score(
    venue: Annotated[str, typer.Option(help="Built-in venue name or a venue YAML file.")],
    user: Annotated[str | None, typer.Option(help="x,y,yaw (default: the venue's start).")]
    = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the ranking here.")]
    = None,
) -> None:
    """Score the venue's seats from its true map and print the ranking and the choice."""
    import json

    from seatcane.social_run import score_venue, selection_json
    from sim.venues import load_venue

    pose = _floats(user, 3, "--user")
    try:
        selection = score_venue(load_venue(venue), pose)  # type: ignore[arg-type]
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    typer.echo(f"{'seat':<8} {'score':>6} {'anchor':>7} {'proximity':>9}  "
               f"{'conv.':>6} {'intim.':>7} {'occup.':>7} {'succ.':>6}  verdict")
    for s in selection.ranking:
        score = f"{s.score:6.3f}" if s.score is not None else "     -"
        share = f"{s.proximity:9.3f}" if s.proximity is not None else "        -"
        t = s.terms
        typer.echo(f"{s.id:<8} {score} {s.anchor:7.3f} {share}  {t.convenience:6.2f} "
                   f"{t.intimacy:7.2f} {t.occupied:7.2f} {t.success:6.2f}  {s.verdict.value}")
    typer.echo(f"chosen: {selection.chosen or 'none'} ({selection.reason})")
    if json_out is not None:
        json_out.write_text(json.dumps(selection_json(selection), indent=2))


@app.command()
def detect(
    images: Annotated[list[Path], typer.Argument(help="Image files (any format OpenCV reads).")],
    model: Annotated[Path | None, typer.Option(help="ONNX model (default: the configured one).")]
    = None,
    names: Annotated[Path | None, typer.Option(help="Class names, one a line.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the detections here.")]
    = None,
) -> None:
    """Run the OpenCV detector on images; print each detection's class, score and box."""
    import json

    import cv2
    import numpy as np

    from semantics.config import DetectorSettings
    from semantics.opencv_backend import OpenCvYoloxDetector

    settings = DetectorSettings()
    try:
        detector = OpenCvYoloxDetector(model or settings.model_path,
                                       names or settings.class_names_path,
                                       settings.input_size, settings.score_threshold,
                                       settings.nms_threshold)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    results: list[list[dict[str, object]]] = []
    for path in images:
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise _fail(SeatcaneError(f"{path}: cannot read the image"))
        detections = detector.detect(np.asarray(image, dtype=np.uint8))
        typer.echo(f"{path}: {len(detections)} detections")
        rows = []
        for d in detections:
            box = [round(v, 1) for v in d.box]
            typer.echo(f"  {d.cls:<14} {d.score:.2f}  {box}")
            rows.append({"class": d.cls, "score": round(d.score, 4), "box": box})
        results.append(rows)
    if json_out is not None:
        json_out.write_text(json.dumps(results, indent=2))


@haptics_app.command("ports")
def haptics_ports() -> None:
    """List serial ports; the cane's Trinket M0 (Adafruit's USB vendor id) is marked."""
    from haptics.driver import list_serial_ports

    ports = list_serial_ports()
    if not ports:
        typer.echo("no serial ports found")
    for port in ports:
        ids = f"{port.vid:04X}:{port.pid:04X}" if port.vid is not None and port.pid is not None \
            else "-"
        mark = "  <- cane haptics (Adafruit)" if port.is_cane else ""
        typer.echo(f"{port.device:<24} {ids:<10} {port.description}{mark}")


@haptics_app.command("test")
def haptics_test(
    port: Annotated[str | None, typer.Option(
        help="Serial port of the device, or 'sim' for the simulated device; default: find "
             "the Trinket M0 by its USB ids.")] = None,
    hold: Annotated[float, typer.Option(help="Seconds each code is held.")] = 1.5,
) -> None:
    """Play each turn code and the start/stop sequence, announcing each in text."""
    from haptics.config import HapticsConfig
    from haptics.driver import HapticDriver
    from haptics.selftest import run_self_test
    from haptics.simdevice import PtyHapticDevice

    simulated = PtyHapticDevice() if port == "sim" else None
    config = HapticsConfig(port=simulated.port if simulated is not None else port)

    def report(step: str) -> None:
        if simulated is not None:
            motors = simulated.motors
            typer.echo(f"    simulated motors after {step}: left {motors.left:>3}, "
                       f"right {motors.right:>3}")

    try:
        with HapticDriver(config) as driver:
            typer.echo(f"haptic device on {driver.port}, firmware "
                       f"{'.'.join(map(str, driver.device_version or ()))}")
            run_self_test(driver, lambda text: typer.echo(f"  {text}"), hold, report)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    finally:
        if simulated is not None:
            simulated.close()
    typer.echo("done: motors stopped")


def silence_exit_noise() -> None:
    """Send standard error to /dev/null for the interpreter's teardown: OMPL's nanobind
    bindings print "leaked instances" reports there at exit, harmless and alarming."""
    import os

    sys.stdout.flush()
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    os.close(devnull)


def main() -> None:
    """Console entry point."""
    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover - interactive
        sys.exit(130)
    except SystemExit:
        raise
    except BaseException:
        # A bug: its traceback is printed now, as standard error closes below.
        sys.excepthook(*sys.exc_info())
        sys.exit(1)
    finally:
        silence_exit_noise()


if __name__ == "__main__":
    main()
