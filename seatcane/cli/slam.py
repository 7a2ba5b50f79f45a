"""``seatcane slam``: the landmark factor graph and the occupancy grid on simulated venues,
and our backend on public datasets."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from seatcane.cli.base import App, ConfigOption, JsonOption, SeedOption, VenueOption
from seatcane_common.errors import SeatcaneError

app = App(help="Mapping: the landmark factor graph and the occupancy grid.")


@app.command("run")
def slam_run(
    venue: VenueOption,
    seed: SeedOption = None,
    json_out: JsonOption = None,
    out: Annotated[Path | None, typer.Option(
        help="Write trajectory.tum, landmarks.json and graph.g2o here.")] = None,
    config: ConfigOption = None,
) -> None:
    """Scan (and, for venues with a route, walk) a simulated venue; map its objects with the
    factor graph and with the paper's EKF on the same observations; print both side by side."""
    from seatcane.config import load_config
    from seatcane.runners.slam_walk import run_slam
    from sim.venues import load_venue

    settings = load_config(config, {} if seed is None else {"seed": seed}, simulated=True)
    run = run_slam(load_venue(venue), settings, out_dir=out)
    typer.echo(f"{run.venue} (seed {run.seed}): {run.frames} frames, "
               f"{run.ours['keyframes']} keyframes")
    typer.echo(f"  {'':24}{'ours':>10}{'EKF (paper)':>14}")
    for key in ("association_precision", "association_recall", "duplicate_landmarks",
                "missed_landmarks", "seat_rmse_m", "ate_rmse_m", "landmarks"):
        ours, base = run.ours[key], run.baseline_ekf[key]
        cell = (lambda v: f"{v:.3f}") if isinstance(ours, float) else str
        label = "ate_rmse_m (EKF: odometry)" if key == "ate_rmse_m" else key
        typer.echo(f"  {label:24}{cell(ours):>10}{cell(base):>14}")
    typer.echo(f"  step: p50 {run.step_ms['p50']:.2f} ms, p99 {run.step_ms['p99']:.2f} ms")
    for path in run.files:
        typer.echo(f"  wrote {path}")
    if json_out is not None:
        json_out.write_text(json.dumps(run.to_json(), indent=2))
        typer.echo(f"  wrote {json_out}")


@app.command("dataset")
def slam_dataset(
    file: Annotated[Path, typer.Argument(help="A GTSAM/g2o 2-D dataset (ODOMETRY/LANDMARK, "
                                              "BR, or VERTEX_SE2/EDGE_SE2 lines).")],
    strip_associations: Annotated[bool, typer.Option(
        help="Ignore the file's landmark ids: our association must find them.")] = False,
    json_out: JsonOption = None,
    config: ConfigOption = None,
) -> None:
    """Run our backend on a dataset file and report against the file's own solution. The
    backend's settings are the dataset's own (keyframes by motion, every sighting a real
    object) unless a configuration's ``slam`` section is given."""
    from seatcane.config import load_config
    from slam.datasets.run import run_dataset

    backend = load_config(config).slam if config is not None else None
    report = run_dataset(file, strip_associations=strip_associations, config=backend)
    for key, value in report.items():
        typer.echo(f"  {key}: {value:.4f}" if isinstance(value, float) else f"  {key}: {value}")
    if json_out is not None:
        json_out.write_text(json.dumps(report, indent=2))
        typer.echo(f"  wrote {json_out}")


@app.command("grid")
def slam_grid(
    venue: VenueOption,
    seed: SeedOption = None,
    poses: Annotated[str, typer.Option(help="Camera poses: truth or odometry.")] = "truth",
    json_out: JsonOption = None,
    map_out: Annotated[Path | None, typer.Option(help="Write map.pgm, map.yaml, map.png here.")]
    = None,
    config: ConfigOption = None,
) -> None:
    """Scan a simulated venue and build its occupancy grid; print the grid's accuracy."""
    from seatcane.config import load_config
    from seatcane.runners.grid_scan import PoseSource, run_grid_scan
    from sim.venues import load_venue

    try:
        source = PoseSource(poses)
    except ValueError:
        raise SeatcaneError(f"--poses must be truth or odometry, not {poses!r}") from None
    settings = load_config(config, {} if seed is None else {"seed": seed}, simulated=True)
    run = run_grid_scan(load_venue(venue), settings, poses=source, map_out=map_out)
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
