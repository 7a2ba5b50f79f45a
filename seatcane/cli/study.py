"""``seatcane study pilot|association|venues|design``: the studies of ``experiments/studies``
on Dask, with a progress bar over trials, the table printed and the files listed.

The experiments are imported inside the commands (``experiments`` builds on ``seatcane``, and
``seatcane --help`` needs none of it); an option left out takes the study design's value
(``seatcane study design`` prints them, ``--design FILE`` reads them)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from seatcane.cli.base import App, ConfigOption

if TYPE_CHECKING:
    from experiments.studies.config import StudyConfig
    from experiments.studies.drive import StudyOutput
    from experiments.studies.runner import RunOptions, StudyProgress

app = App(help="Studies on Dask: the paper's pilot study, association accuracy, large venues.")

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
Seed = Annotated[int | None, typer.Option(
    help="The study's seed (every trial's derives from it; default: the design's).")]
Seeds = Annotated[int | None, typer.Option(
    help="Repeats (layouts, or other noise) per design point (default: the design's).", min=1)]
Design = Annotated[Path | None, typer.Option(
    "--design", help="A study design (YAML; see seatcane study design).")]


class VerbalConditions(StrEnum):
    """The pilot's verbal-overview conditions to run."""

    BOTH = "both"
    ON = "on"
    OFF = "off"


def _design(path: Path | None, seed: int | None, study: str,
            values: dict[str, Any]) -> StudyConfig:
    from experiments.studies.config import load_study_config

    overrides: dict[str, Any] = {study: {k: v for k, v in values.items() if v is not None}}
    if seed is not None:
        overrides["seed"] = seed
    return load_study_config(path, overrides)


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


@app.command("design")
def study_design() -> None:
    """Print the default study design (YAML), to edit and give back with --design."""
    import yaml

    from experiments.studies.config import StudyConfig

    typer.echo(yaml.safe_dump(StudyConfig().model_dump(mode="json"), sort_keys=False), nl=False)


@app.command("pilot")
def study_pilot(
    users: Annotated[int | None, typer.Option(
        help="Simulated participants (default: the design's, the paper's 6).", min=1)] = None,
    seeds: Seeds = None,
    rooms: Annotated[str | None, typer.Option(
        help="Comma-separated rooms of the study (default: room1,room2,room3).")] = None,
    verbal: Annotated[VerbalConditions | None, typer.Option(
        help="The verbal-overview conditions run: both (the paper's), on, or off (the "
             "simulated participant does not listen: one measures the walk at half the "
             "cost).")] = None,
    seed: Seed = None,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/pilot"),
    json_out: JsonOut = None,
    config: ConfigOption = None,
    design: Design = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """The paper's pilot study: each participant × rooms 1–3 × verbal overview on/off, in a
    random order; the paper's figures beside ours, Fig. 7 and the navigation times as PNG."""
    from experiments.studies.drive import run_pilot_study
    from seatcane.config import load_config

    options = _options(workers, scheduler, resume, retry_failed, force)
    chosen = [r.strip() for r in rooms.split(",") if r.strip()] if rooms is not None else None
    conditions = None if verbal is None else {VerbalConditions.BOTH: (True, False),
                                              VerbalConditions.ON: (True,),
                                              VerbalConditions.OFF: (False,)}[verbal]
    study = _design(design, seed, "pilot", {"users": users, "seeds": seeds, "rooms": chosen,
                                            "verbal": conditions})
    settings = load_config(config, simulated=True)
    with _progress_bar("pilot trials") as progress:
        output = run_pilot_study(settings, out, study.pilot, seed=study.seed,
                                 json_path=json_out, options=options, progress=progress)
    _finish(output)


@app.command("association")
def study_association(
    seeds: Seeds = None,
    tables: Annotated[int | None, typer.Option(
        help="Tables of each café (default: the design's).", min=1)] = None,
    knob: Annotated[list[str] | None, typer.Option(
        help="Sweep only this knob, optionally with its values: 'miss_rate' or "
             "'miss_rate=0,0.2,0.4' (repeatable; knobs: miss_rate, false_positive_rate, "
             "cell, drift).")] = None,
    walk: Annotated[bool | None, typer.Option(
        "--walk/--no-walk", help="Walk around the café after the scan (default: walk).")]
    = None,
    seed: Seed = None,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/association"),
    json_out: JsonOut = None,
    design: Design = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """Association accuracy against detector misses, false positives, chair density and
    odometry drift: our factor graph and the paper's EKF on the same observations."""
    from experiments.studies.drive import run_association_study

    options = _options(workers, scheduler, resume, retry_failed, force)
    study = _design(design, seed, "association",
                    {"seeds": seeds, "tables": tables, "walk": walk})
    if knob:
        study = study.model_copy(update={"association": study.association.model_copy(
            update={"knobs": _knobs(knob, study.association.knobs)})})
    with _progress_bar("association trials") as progress:
        output = run_association_study(out, study.association, seed=study.seed,
                                       json_path=json_out, options=options,
                                       progress=progress)
    _finish(output)


def _knobs(specs: list[str], designed: dict[str, tuple[float, ...]]
           ) -> dict[str, tuple[float, ...]]:
    from experiments.studies.association import Knob

    knobs: dict[str, tuple[float, ...]] = {}
    for spec in specs:
        name, _, values = spec.partition("=")
        try:
            chosen = Knob(name.strip())
        except ValueError:
            raise typer.BadParameter(f"unknown knob {name!r} (knobs: "
                                     f"{', '.join(k.value for k in Knob)})") from None
        try:
            knobs[chosen.value] = tuple(float(v) for v in values.split(",")) if values \
                else designed[chosen.value]
        except ValueError:
            raise typer.BadParameter(f"{spec}: values must be numbers, e.g. "
                                     f"{chosen.value}=0,0.2") from None
        except KeyError:
            raise typer.BadParameter(f"{spec}: the design has no values for {chosen.value}; "
                                     "give them") from None
    return knobs


@app.command("venues")
def study_venues(
    venue: Annotated[list[str] | None, typer.Option(
        help="A venue family without its seed, e.g. 'floor:size=3' or 'cafe:size=16,loop=1' "
             "(repeatable; default: floors of 2–4 rooms a side, cafés of 8 and 16 tables).")]
    = None,
    seeds: Seeds = None,
    yaw_bias_deg_s: Annotated[float | None, typer.Option(
        help="σ of the odometry's yaw-rate bias (°/s; default: the design's).", min=0)] = None,
    scale_sigma: Annotated[float | None, typer.Option(
        help="σ of the odometry's scale error (default: the design's).", min=0)] = None,
    seed: Seed = None,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/venues"),
    json_out: JsonOut = None,
    design: Design = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """Large generated venues walked once around their loop, with and without loop closure:
    ATE, landmark RMSE and the step time against the number of keyframes."""
    from experiments.studies.drive import run_venue_study

    options = _options(workers, scheduler, resume, retry_failed, force)
    study = _design(design, seed, "venues", {"venues": venue or None, "seeds": seeds})
    odometry = {k: v for k, v in {"yaw_bias_deg_s": yaw_bias_deg_s,
                                  "scale_sigma": scale_sigma}.items() if v is not None}
    if odometry:
        profile = study.venues.odometry.model_copy(update=odometry)
        study = study.model_copy(update={"venues": study.venues.model_copy(
            update={"odometry": profile})})
    with _progress_bar("venue trials") as progress:
        output = run_venue_study(out, study.venues, seed=study.seed, json_path=json_out,
                                 options=options, progress=progress)
    _finish(output)


@app.command("choice")
def study_choice(
    venues: Annotated[int | None, typer.Option(
        help="Trials: venues (and starts), the families in turn (default: the design's).",
        min=1)] = None,
    family: Annotated[list[str] | None, typer.Option(
        help="A venue family: room1…room3, or a generator without its seed, e.g. "
             "'row:size=8' (repeatable; default: the rooms, a café, a row, a lounge, a "
             "classroom).")] = None,
    seed: Seed = None,
    out: Annotated[Path, typer.Option(help="Folder for the study's files.")]
    = Path("studies/choice"),
    json_out: JsonOut = None,
    design: Design = None,
    workers: Workers = None, scheduler: Scheduler = None, resume: Resume = False,
    retry_failed: RetryFailed = False, force: Force = False,
) -> None:
    """The session's seat against the one the ground truth's scorer picks, over generated
    venues and the paper's rooms: agreement, regret, time to the seat, strangers mapped."""
    from experiments.studies.drive import run_choice_study

    options = _options(workers, scheduler, resume, retry_failed, force)
    study = _design(design, seed, "choice", {"venues": venues, "families": family or None})
    with _progress_bar("choice trials") as progress:
        output = run_choice_study(out, study.choice, seed=study.seed, json_path=json_out,
                                  options=options, progress=progress)
    _finish(output)

