"""Each study from its design to its files: trials on Dask, then the JSON, CSV, plots and the
table. ``seatcane study ...`` is a thin layer over these.

Every study writes into its folder: ``results.jsonl`` (one row per trial, as trials finish —
what ``--resume`` reads), ``<study>.json`` (the summary and every trial), ``<study>.csv``,
the PNG plots, and ``study.yaml`` (the design's settings, with the configuration for the
pilot; written once the trials have run — the rows themselves carry each trial's settings).
"""

from __future__ import annotations

import functools
import json
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from experiments.studies import association, choice, pilot, venues
from experiments.studies.config import AssociationDesign, ChoiceDesign, PilotDesign, VenueDesign
from experiments.studies.runner import (
    Row,
    RunOptions,
    StudyError,
    StudyProgress,
    run_trials,
)
from seatcane.config import SeatcaneConfig, resolve_simulation

log = logging.getLogger(__name__)

RESULTS_FILE = "results.jsonl"


@dataclass
class StudyOutput:
    data: dict[str, Any]
    table: str
    rows: list[Row]
    files: list[Path] = field(default_factory=list)


def _write_json(data: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2))
    return path


def _write_design(settings: Mapping[str, Any], out_dir: Path) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "study.yaml"
    path.write_text(yaml.safe_dump(json.loads(json.dumps(settings)), sort_keys=False))
    return path


def run_pilot_study(config: SeatcaneConfig, out_dir: Path,
                    design: PilotDesign | None = None, *, seed: int = 0,
                    json_path: Path | None = None, options: RunOptions | None = None,
                    progress: Callable[[StudyProgress], None] | None = None) -> StudyOutput:
    design = design or PilotDesign()
    config = resolve_simulation(config)
    trials = pilot.pilot_trials(config, design, seed)
    function = functools.partial(pilot.run_pilot_trial, config.model_dump(mode="json"))
    rows = run_trials(function, trials, out_dir / RESULTS_FILE, options, progress)
    files = [_write_design({"study": pilot.STUDY, "seed": seed, **design.model_dump(mode="json"),
                            "config": config.model_dump(mode="json")}, out_dir)]
    data = pilot.report(rows, pilot.participants_of(trials))
    files.append(out_dir / RESULTS_FILE)
    files.append(_write_json(data, json_path or out_dir / "pilot.json"))
    files.append(pilot.write_csv(data, out_dir / "pilot.csv"))
    files.extend(pilot.plot(data, out_dir))
    return StudyOutput(data, pilot.table(data), rows, files)


def run_association_study(out_dir: Path, design: AssociationDesign | None = None, *,
                          seed: int = 0, json_path: Path | None = None,
                          options: RunOptions | None = None,
                          progress: Callable[[StudyProgress], None] | None = None
                          ) -> StudyOutput:
    design = design or AssociationDesign()
    trials = association.association_trials(design, seed)
    rows = run_trials(association.run_association_trial, trials, out_dir / RESULTS_FILE,
                      options, progress)
    files = [_write_design({"study": association.STUDY, "seed": seed,
                            **design.model_dump(mode="json")}, out_dir)]
    data = association.report(rows)
    files.append(out_dir / RESULTS_FILE)
    files.append(_write_json(data, json_path or out_dir / "association.json"))
    files.append(association.write_csv(data, out_dir / "association.csv"))
    files.extend(association.plot(data, out_dir))
    return StudyOutput(data, association.table(data), rows, files)


def run_venue_study(out_dir: Path, design: VenueDesign | None = None, *, seed: int = 0,
                    json_path: Path | None = None, options: RunOptions | None = None,
                    progress: Callable[[StudyProgress], None] | None = None) -> StudyOutput:
    design = design or VenueDesign()
    for family in design.venues:   # a bad venue fails here, not in every trial
        _check_walkable(venues.venue_spec({"venue": family, "repeat": 0}))
    trials = venues.venue_trials(design, seed)
    rows = run_trials(venues.run_venue_trial, trials, out_dir / RESULTS_FILE, options,
                      progress)
    files = [_write_design({"study": venues.STUDY, "seed": seed,
                            **design.model_dump(mode="json")}, out_dir)]
    data = venues.report(rows)
    files.append(out_dir / RESULTS_FILE)
    files.append(_write_json(data, json_path or out_dir / "venues.json"))
    files.append(venues.write_csv(data, out_dir / "venues.csv"))
    files.extend(venues.plot(rows, data, out_dir))
    return StudyOutput(data, venues.table(data), rows, files)


def run_choice_study(out_dir: Path, design: ChoiceDesign | None = None, *, seed: int = 0,
                     json_path: Path | None = None, options: RunOptions | None = None,
                     progress: Callable[[StudyProgress], None] | None = None) -> StudyOutput:
    design = design or ChoiceDesign()
    for family in design.families:   # a bad family fails here, not in every trial
        choice.trial_venue(family, 0)
    trials = choice.choice_trials(design, seed)
    rows = run_trials(choice.run_choice_trial, trials, out_dir / RESULTS_FILE, options,
                      progress)
    files = [_write_design({"study": choice.STUDY, "seed": seed,
                            **design.model_dump(mode="json")}, out_dir)]
    data = choice.report(rows)
    files.append(out_dir / RESULTS_FILE)
    files.append(_write_json(data, json_path or out_dir / "choice.json"))
    files.append(choice.write_csv(data, out_dir / "choice.csv"))
    files.extend(choice.plot(data, out_dir))
    return StudyOutput(data, choice.table(data), rows, files)


def _check_walkable(spec: str) -> None:
    from sim.venues import load_venue

    venue = load_venue(spec)
    if not venue.route:
        raise StudyError(f"{spec}: no walking route to map the venue along (a café needs "
                         "loop=1)")
