"""Seat choice in unlike venues: for each generated venue (and the paper's rooms), the seat
the session chose on the map it built, against the seat ``social score`` picks on the full
ground truth — agreement, the score regret when they differ, time to the seat, and the
strangers in the final map.

A trial is one venue and one start (the session's seed draws the start in the venue's start
area); the generated layouts take the trial's repeat as their seed. The ground-truth seat is
the venue's ``expected.preferred`` (the paper's rooms: the paper's; generated venues: the
scorer's from the start pose, ``with_expected_seat``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from experiments.studies import output
from experiments.studies.config import PAPER_ROOMS, ChoiceDesign
from experiments.studies.runner import Row, StudyError, Trial, trial_seed

STUDY = "choice"
CSV_COLUMNS = ("key", "family", "repeat", "seed", "status", "agrees", "chosen", "expected",
               "regret", "scan_time_s", "time_to_seat_s", "final_state", "people_in_reach",
               "people_mapped", "false_people", "trips", "explored_m", "error")
PEOPLE_REACH_M = 5.0   # the camera's useful range from where the user scanned


def choice_trials(design: ChoiceDesign | None = None, seed: int = 0) -> list[Trial]:
    """``design.venues`` trials, the families in turn (a family's n-th trial: repeat n)."""
    design = design or ChoiceDesign()
    trials = []
    for index in range(design.venues):
        family = design.families[index % len(design.families)]
        repeat = index // len(design.families)
        key = f"{family}/r{repeat}"
        trials.append(Trial(STUDY, key, trial_seed(seed, key),
                            {"family": family, "repeat": repeat, "sim": design.sim}))
    return trials


def trial_venue(family: str, repeat: int) -> Any:
    """The trial's venue, its expected seat set."""
    from seatcane.runners.social_venue import with_expected_seat
    from sim.venues import load_venue
    from sim.venues.generate import GENERATOR_PARAMETERS, GENERATORS
    from sim.venues.loader import venue_from_dict

    if family in PAPER_ROOMS:
        return load_venue(family)
    name, _, args = family.partition(":")
    if name not in GENERATORS:
        raise StudyError(f"{family}: not a venue family (the rooms {', '.join(PAPER_ROOMS)}, "
                         f"or a generator: {', '.join(GENERATORS)})")
    params: dict[str, Any] = {"seed": repeat}
    for part in filter(None, args.split(",")):
        key, _, value = part.partition("=")
        kind = GENERATOR_PARAMETERS[name].get(key)
        if kind is None or key == "seed":
            raise StudyError(f"{family}: the {name} generator takes "
                             f"{', '.join(k for k in GENERATOR_PARAMETERS[name] if k != 'seed')}"
                             " (the study sets the seed)")
        try:
            params[key] = kind(float(value))
        except ValueError:
            raise StudyError(f"{family}: {key} must be a number, got {value!r}") from None
    return venue_from_dict(with_expected_seat(GENERATORS[name](**params)))


def run_choice_trial(trial: Trial) -> dict[str, Any]:
    """One venue, one start, on a worker."""
    from seatcane.config import SeatcaneConfig, with_simulation
    from seatcane.runners.sim_session import run_simulated_session
    from seatcane.runners.social_venue import score_venue
    from seatcane.speech import TextSpeaker
    from seatcane_common.transforms import pose2_to_transform
    from sim.config import SimConfig
    from slam.eval.truth import landmark_sources

    p = trial.params
    venue = trial_venue(str(p["family"]), int(p["repeat"]))
    config = with_simulation(SeatcaneConfig(seed=trial.seed),
                             SimConfig.model_validate(p.get("sim") or {}))
    config = config.updated(session={**config.session.model_dump(), "speech": False})
    run = run_simulated_session(config, venue=venue, speaker=TextSpeaker())
    report = run.report
    chosen = (report.get("goal") or {}).get("matched_object_id")
    expected = list(venue.expected_preferred)
    truth = {s.id: s.score for s in score_venue(venue).ranking}
    best = max((truth.get(e) or 0.0) for e in expected) if expected else None
    regret = None
    if chosen is not None and best is not None and chosen not in expected:
        regret = best - (truth.get(chosen) or 0.0)
    # People: those within reach of where the user stood to scan (the start, and each look
    # round at a frontier), and whether a person landmark of the final map is theirs; a
    # person landmark of nobody (or of a chair) is a false one.
    T_venue_world = pose2_to_transform(*run.source.start)  # noqa: N806
    scanned_from = [run.source.start[:2]] + [
        tuple((T_venue_world @ np.array([*trip["looked_from"], 0.0, 1.0]))[:2])
        for trip in report["explorations"] if trip["looked_from"] is not None]
    people = {o.id for o in venue.objects if o.cls == "person"
              and any(math.hypot(o.x - x, o.y - y) <= PEOPLE_REACH_M for x, y in scanned_from)}
    owners = []
    for landmark_id, sources in landmark_sources(run.session.slam, run.source.truth).items():
        if run.session.slam.landmarks[landmark_id].role == "human" and sources:
            owners.append(sources.most_common(1)[0][0])
    persons = {o.id for o in venue.objects if o.cls == "person"}
    mapped = {o for o in owners if o in people}
    return {"venue": venue.name, "agrees": chosen in expected if chosen else False,
            "chosen": chosen, "expected": expected, "regret": regret,
            "scan_time_s": report["scan_time_s"],
            "time_to_seat_s": (report["scan_time_s"] or 0.0) + report["navigation_time_s"]
            if report["navigation_time_s"] is not None else None,
            "final_state": report["final_state"], "explanation": report["explanation"],
            "trips": len(report["explorations"]), "explored_m": report["explored_m"],
            "people_in_reach": len(people), "people_mapped": len(mapped),
            "false_people": sum(1 for o in owners if o not in persons)}


def summarise(rows: list[Row]) -> dict[str, Any]:
    """Per family and overall: agreement, mean regret when they differ, mean time to the
    seat, the share of people in reach mapped and false people per venue."""
    out: dict[str, Any] = {}
    families = list(dict.fromkeys(r["params"]["family"] for r in rows))
    for family in [*families, "all"]:
        group = [r for r in rows if family == "all" or r["params"]["family"] == family]
        ok = [r["result"] for r in group if r["status"] == "ok"]
        in_reach = sum(r["people_in_reach"] for r in ok)
        out[family] = {
            "trials": len(group), "failed": len(group) - len(ok),
            "agreement": output.finite_mean([1.0 if r["agrees"] else 0.0 for r in ok]),
            "regret": output.finite_mean([r["regret"] for r in ok if r["regret"] is not None]),
            "time_to_seat_s": output.finite_mean([r["time_to_seat_s"] for r in ok]),
            "people_mapped": sum(r["people_mapped"] for r in ok) / in_reach if in_reach
            else None,
            "false_people_per_venue": output.finite_mean([r["false_people"] for r in ok]),
            "explored_m": output.finite_mean([r.get("explored_m") for r in ok]),
            "exploring_share": output.finite_mean([1.0 if r.get("trips") else 0.0
                                                   for r in ok])}
    return out


def report(rows: list[Row]) -> dict[str, Any]:
    return {"study": STUDY, "summary": summarise(rows), "trials": flat_rows(rows),
            "failed": output.failures(rows)}


def flat_rows(rows: list[Row]) -> list[dict[str, Any]]:
    flat = []
    for row in rows:
        p, r = row["params"], row["result"] or {}
        flat.append({"key": row["key"], "family": p["family"], "repeat": p["repeat"],
                     "seed": row["seed"], "status": row["status"],
                     **{c: r.get(c) for c in CSV_COLUMNS[5:-1]},
                     "error": output.error_text(row)})
    return flat


def write_csv(data: dict[str, Any], path: Path) -> Path:
    return output.write_csv(data["trials"], CSV_COLUMNS, path)


def table(data: dict[str, Any]) -> str:
    n = output.number
    rows = [("family", "trials", "agreement", "regret when not", "time to seat",
             "people mapped", "false people / venue", "explored", "m walked exploring")]
    for family, e in data["summary"].items():
        agreement = e["agreement"]
        rows.append((family, str(e["trials"]),
                     "-" if agreement is None else f"{agreement:.0%}",
                     n(e["regret"], 2), n(e["time_to_seat_s"], 1, " s"),
                     "-" if e["people_mapped"] is None else f"{e['people_mapped']:.0%}",
                     n(e["false_people_per_venue"], 2),
                     "-" if e.get("exploring_share") is None else f"{e['exploring_share']:.0%}",
                     n(e.get("explored_m"), 1, " m")))
    lines = output.text_table(rows)
    lines.append("(the paper's pilot: 45 s to the seat on average)")
    return "\n".join([*lines, *output.failure_lines(data["failed"])])


def plot(data: dict[str, Any], out_dir: Path) -> list[Path]:
    from experiments.studies.plots import grouped_bars

    families = [f for f in data["summary"] if f != "all"]
    agreement = {f: [data["summary"][f]["agreement"] or 0.0] for f in families}
    return [grouped_bars({"agreement": agreement}, families, out_dir / "choice_agreement.png",
                         title="The session's seat against the ground truth's",
                         ylabel="share of venues")]
