"""``seatcane study pilot|association|venues``: the studies of ``experiments/studies`` on Dask,
with a progress bar over trials, the table printed and the files listed."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from experiments.studies import association, pilot, venues
from seatcane.cli_errors import fail as _fail
from seatcane_common.errors import SeatcaneError

if TYPE_CHECKING:
    from experiments.studies.drive import StudyOutput
    from experiments.studies.runner import RunOptions, StudyProgress

study_app = typer.Typer(no_args_is_help=True, help=(
    "Studies on Dask: the paper's pilot study, association accuracy, large venues."))

Workers = Annotated[int | None, typer.Option(
    help="Local Dask workers (default: one per core).", min=1)]
Scheduler = Annotated[str | None, typer.Option(
    help="Address of an existing Dask scheduler (tcp://host:8786) to run the trials on.")]
Resume = Annotated[bool, typer.Option("--resume",
                                      help="Skip the trials already in the results file.")]
RetryFailed = Annotated[bool, typer.Option("--retry-failed",
                                           help="With --resume: run failed trials again.")]
Force = Annotated[bool, typer.Option("--force", help="Overwrite an existing results file.")]
JsonOut = Annotated[Path | None, typer.Option("--json", help="Write the study's JSON here "
                                              "(default: OUT/<study>.json).")]
Seed = Annotated[int, typer.Option(help="The study's seed (every trial's derives from it).")]


def _options(workers: int | None, scheduler: str | None, resume: bool, retry_failed: bool,
             force: bool) -> RunOptions:
    from experiments.studies.runner import RunOptions

    if retry_failed and not resume:
        raise typer.BadParameter("--retry-failed goes with --resume")
    if resume and force:
        raise typer.BadParameter("--resume keeps the results file, --force overwrites it")
    return RunOptions(scheduler=scheduler, workers=workers, resume=resume,
                      retry_failed=retry_failed, overwrite=force)


def _quiet_dask() -> None:
    """Dask's INFO lines (workers starting, closing) unless -v asked for INFO."""
    import logging

    try:
        import distributed  # noqa: F401  (its import sets its loggers' levels: after it)
    except ImportError:
        return  # the study says what to install when it starts
    if not logging.getLogger().isEnabledFor(logging.INFO):
        logging.getLogger("distributed").setLevel(logging.WARNING)


@contextmanager
def _progress_bar(label: str) -> Iterator[Callable[[StudyProgress], None]]:
    _quiet_dask()
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(),
                  TimeRemainingColumn(), transient=False) as bar:
        task = bar.add_task(label, total=None, failed=0)

        def update(progress: StudyProgress) -> None:
            bar.update(task, completed=progress.done, total=progress.total,
                       failed=progress.failed)

        yield update


def _finish(output: StudyOutput) -> None:
    typer.echo(output.table)
    for path in output.files:
        typer.echo(f"wrote {path}")
    failed = sum(1 for r in output.rows if r["status"] == "failed")
    if failed:
        typer.echo(f"{failed} trial(s) failed: their errors and seeds are in the results; "
                   "--resume --retry-failed runs them again", err=True)


@study_app.command("pilot")
def study_pilot(
    users: Annotated[int, typer.Option(help="Simulated participants.", min=1)]
    = pilot.DEFAULT_USERS,
    seeds: Annotated[int, typer.Option(help="Repeats of each scenario (other noise).",
                                       min=1)] = pilot.DEFAULT_SEEDS,
    rooms: Annotated[str, typer.Option(help="Comma-separated rooms of the study.")]
    = ",".join(pilot.ROOMS),
    seed: Seed = 0,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/pilot"),
    json_out: JsonOut = None,
    config: Annotated[Path | None, typer.Option(help="A YAML configuration file.")] = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """The paper's pilot study: each participant × rooms 1–3 × verbal overview on/off, in a
    random order; the paper's figures beside ours, Fig. 7 and the navigation times as PNG."""
    from experiments.studies.drive import run_pilot_study
    from seatcane.config import load_config

    options = _options(workers, scheduler, resume, retry_failed, force)
    try:
        settings = load_config(config)
        with _progress_bar("pilot trials") as progress:
            output = run_pilot_study(settings, out, users=users, seeds=seeds, seed=seed,
                                     rooms=[r.strip() for r in rooms.split(",") if r.strip()],
                                     json_path=json_out, options=options, progress=progress)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    _finish(output)


@study_app.command("association")
def study_association(
    seeds: Annotated[int, typer.Option(help="Café layouts per knob value.", min=1)]
    = association.DEFAULT_SEEDS,
    tables: Annotated[int, typer.Option(help="Tables of each café.", min=1)]
    = association.DEFAULT_TABLES,
    knob: Annotated[list[str] | None, typer.Option(
        help="Sweep only this knob, optionally with its values: 'miss_rate' or "
             "'miss_rate=0,0.2,0.4' (repeatable; knobs: miss_rate, false_positive_rate, "
             "cell, drift).")] = None,
    walk: Annotated[bool, typer.Option(help="Walk around the café after the scan.")] = True,
    seed: Seed = 0,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/association"),
    json_out: JsonOut = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """Association accuracy against detector misses, false positives, chair density and
    odometry drift: our factor graph and the paper's EKF on the same observations."""
    from experiments.studies.drive import run_association_study

    options = _options(workers, scheduler, resume, retry_failed, force)
    try:
        knobs = _knobs(knob)
        with _progress_bar("association trials") as progress:
            output = run_association_study(out, knobs=knobs, seeds=seeds, tables=tables,
                                           walk=walk, seed=seed, json_path=json_out,
                                           options=options, progress=progress)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    _finish(output)


def _knobs(specs: list[str] | None) -> dict[association.Knob, tuple[float, ...]] | None:
    Knob = association.Knob  # noqa: N806
    if not specs:
        return None
    knobs: dict[association.Knob, tuple[float, ...]] = {}
    for spec in specs:
        name, _, values = spec.partition("=")
        try:
            knob = Knob(name.strip())
        except ValueError:
            raise typer.BadParameter(f"unknown knob {name!r} (knobs: "
                                     f"{', '.join(k.value for k in Knob)})") from None
        try:
            knobs[knob] = tuple(float(v) for v in values.split(",")) if values \
                else association.DEFAULT_VALUES[knob]
        except ValueError:
            raise typer.BadParameter(f"{spec}: values must be numbers, e.g. "
                                     f"{knob.value}=0,0.2") from None
    return knobs


@study_app.command("venues")
def study_venues(
    venue: Annotated[list[str] | None, typer.Option(
        help="A venue family without its seed, e.g. 'floor:size=3' or 'cafe:size=16,loop=1' "
             "(repeatable; default: floors of 2–4 rooms a side, cafés of 8 and 16 tables).")]
    = None,
    seeds: Annotated[int, typer.Option(help="Layouts per venue.", min=1)]
    = venues.DEFAULT_SEEDS,
    yaw_bias_deg_s: Annotated[float, typer.Option(
        help="σ of the odometry's yaw-rate bias (°/s).", min=0)] = venues.DEFAULT_YAW_BIAS_DEG_S,
    scale_sigma: Annotated[float, typer.Option(help="σ of the odometry's scale error.",
                                               min=0)] = venues.DEFAULT_SCALE_SIGMA,
    seed: Seed = 0,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/venues"),
    json_out: JsonOut = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """Large generated venues walked once around their loop, with and without loop closure:
    ATE, landmark RMSE and the step time against the number of keyframes."""
    from experiments.studies.drive import run_venue_study

    options = _options(workers, scheduler, resume, retry_failed, force)
    try:
        with _progress_bar("venue trials") as progress:
            output = run_venue_study(out, venue_families=venue or venues.DEFAULT_VENUES,
                                     seeds=seeds, seed=seed, yaw_bias_deg_s=yaw_bias_deg_s,
                                     scale_sigma=scale_sigma, json_path=json_out,
                                     options=options, progress=progress)
    except SeatcaneError as exc:
        raise _fail(exc) from exc
    _finish(output)
